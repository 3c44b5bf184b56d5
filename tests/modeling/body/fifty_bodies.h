#pragma once
/// \file The 50 synthetic bodies the body tests check: 25 women and 25 men drawn
/// from the committed ANSUR II summary, each sex with arm abduction spread evenly
/// from 15 to 45 degrees. Tests take a shard of them (so ctest -j runs shards in
/// parallel) and synthesise only those.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "modeling/synth/population.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::test {

struct BodyCase {
  modeling::Person person;
  double arm_abduction_deg = 30;
  std::string label;  ///< "female 3 (synth-female-000003, 18.8 deg)"
};

inline constexpr int kBodiesPerSex = 25;
inline constexpr int kBodyCount = 2 * kBodiesPerSex;

/// All 50 cases, women first; deterministic (fixed seeds).
inline const std::vector<BodyCase>& fifty_body_cases() {
  static const std::vector<BodyCase> cases = [] {
    std::vector<BodyCase> out;
    const auto& pop = modeling::builtin_population();
    for (auto sex : {modeling::Sex::female, modeling::Sex::male}) {
      const auto people = modeling::sample_people(pop, sex, kBodiesPerSex,
                                                  sex == modeling::Sex::female ? 20241 : 20242);
      for (int i = 0; i < kBodiesPerSex; ++i) {
        BodyCase c;
        c.person = people.at(i);
        c.arm_abduction_deg = 15.0 + 30.0 * i / (kBodiesPerSex - 1);
        c.label = fmt::format("{} {} ({}, {:.1f} deg)", modeling::to_string(sex), i, c.person.id,
                              c.arm_abduction_deg);
        out.push_back(std::move(c));
      }
    }
    return out;
  }();
  return cases;
}

/// Indices [first, last) of shard `shard` of `shards`.
inline std::pair<int, int> shard_range(int shard, int shards) {
  return {kBodyCount * shard / shards, kBodyCount * (shard + 1) / shards};
}

/// Every how many bodies of a shard are checked: 1, or SARTOR_TEST_BODY_STRIDE
/// when set (scripts/test.sh sets 3 for the sanitizer stage, where a body costs
/// twenty times as much and the 50 only repeat the same code paths).
inline int body_stride() {
  const char* s = std::getenv("SARTOR_TEST_BODY_STRIDE");
  const int stride = s ? std::atoi(s) : 1;
  return stride >= 1 ? stride : 1;
}

/// The indices of shard `shard` of `shards` that are checked (see body_stride).
inline std::vector<int> shard_indices(int shard, int shards) {
  const auto [first, last] = shard_range(shard, shards);
  std::vector<int> out;
  for (int i = first; i < last; i += body_stride()) out.push_back(i);
  return out;
}

inline modeling::SynthesisResult synthesize_case(const BodyCase& c) {
  return modeling::synthesize_body(c.person, {.arm_abduction_deg = c.arm_abduction_deg});
}

/// Synthesises each checked body of shard `shard` of `shards` and calls fn(result)
/// under a SCOPED_TRACE of its label. Stops at the first fatal failure, as an
/// ASSERT in a loop written out in the test would.
template <typename Fn>
void for_each_shard_body(int shard, int shards, Fn&& fn) {
  const auto& cases = fifty_body_cases();
  for (const int i : shard_indices(shard, shards)) {
    const auto& c = cases[i];
    SCOPED_TRACE(c.label);
    fn(synthesize_case(c));
    if (::testing::Test::HasFatalFailure()) return;
  }
}

}  // namespace sartor::test
