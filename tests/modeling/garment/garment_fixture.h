#pragma once
// One synthesised body shared by the garment tests (made once per process).
#include "modeling/synth/population.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::test {

inline const modeling::FeatureModel& garment_test_body(modeling::Sex sex = modeling::Sex::female) {
  using namespace sartor::modeling;
  static const FeatureModel female =
      synthesize_body(sample_people(builtin_population(), Sex::female, 1, 5).front()).model;
  static const FeatureModel male =
      synthesize_body(sample_people(builtin_population(), Sex::male, 1, 5).front()).model;
  return sex == Sex::female ? female : male;
}

}  // namespace sartor::test
