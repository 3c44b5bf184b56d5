#pragma once
// Shared by the db suites: one synthesised body (made once per process) and
// bodies built from it with chosen measurement values, so tests can store many
// bodies quickly and know every value independently of the database.
#include <cmath>
#include <map>
#include <string>

#include "db/store.h"
#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/synth/population.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::db::test_fixtures {

// One body, synthesised from the first sampled woman (about 0.1 s, once).
inline const modeling::SynthesisResult& base_body() {
  static const modeling::SynthesisResult r = [] {
    auto people = modeling::sample_people(modeling::builtin_population(), modeling::Sex::female, 1, 5);
    return modeling::synthesize_body(people.front());
  }();
  return r;
}

inline const modeling::Points& base_vertices() {
  static const modeling::Points v = modeling::build_mesh(base_body().model).vertices;
  return v;
}

// A body with the base model and mesh whose measurements are the base ones with
// `values` overriding (NaN removes a value).
inline NewBody body_with(const std::string& id, const std::string& sex, std::optional<double> age,
                         const std::map<std::string, double>& values) {
  NewBody b;
  b.subject = {.external_id = id, .sex = sex, .age = age, .source = "test"};
  b.scan = {.content_hash = "hash-" + id, .file_name = id + ".ply", .point_count = 1000,
            .units = "mm", .pipeline_version = "test"};
  b.model = base_body().model;
  b.measurements = base_body().measured.values;
  const auto& cat = modeling::builtin_catalogue();
  for (const auto& [name, v] : values) b.measurements.values[std::size_t(cat.index(name))] = v;
  b.vertices = base_vertices();
  return b;
}

}  // namespace sartor::db::test_fixtures
