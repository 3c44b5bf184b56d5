#pragma once
/// \file The people of bench_scan's accuracy table, drawn the same way anywhere:
/// a test can take one of the bench's bodies (its person, arm abduction and scan
/// seed) to hold a fix the bench found.

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "modeling/synth/population.h"

namespace sartor::bench {

/// SplitMix64's finaliser: the bench's seeds, each from the run's seed and an index.
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline std::uint64_t derive(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0) {
  return mix(mix(mix(seed) ^ a) ^ b);
}
inline double uniform01(std::uint64_t bits) { return double(bits >> 11) * 0x1.0p-53; }

/// Draws `count` people of alternating sex (women first) from the summary, named
/// "TAG-SEX-NNNN".
inline std::vector<modeling::Person> draw_people(int count, std::uint64_t seed,
                                                 const std::string& tag) {
  const modeling::PopulationModel& pop = modeling::builtin_population();
  const auto women =
      modeling::sample_people(pop, modeling::Sex::female, (count + 1) / 2, derive(seed, 1));
  const auto men = modeling::sample_people(pop, modeling::Sex::male, count / 2, derive(seed, 2));
  std::vector<modeling::Person> people;
  for (int i = 0; i < count; ++i) {
    modeling::Person p = i % 2 == 0 ? women[std::size_t(i / 2)] : men[std::size_t(i / 2)];
    p.id = fmt::format("{}-{}-{:04d}", tag, modeling::to_string(p.sex), i);
    people.push_back(std::move(p));
  }
  return people;
}

/// Body `i` of the accuracy table: its arm abduction (degrees) and scan seed.
inline double accuracy_abduction(std::uint64_t seed, int i) {
  return 15 + 30 * uniform01(derive(seed, std::uint64_t(i), 3));
}
inline std::uint64_t accuracy_scan_seed(std::uint64_t seed, int i) {
  return derive(seed, std::uint64_t(i), 4);
}

}  // namespace sartor::bench
