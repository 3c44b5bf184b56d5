#pragma once
/// \file The people of bench_scan's accuracy table and sweeps, drawn the same way
/// anywhere: a test can take one of the bench's bodies (its person, arm abduction
/// and scan seed, and the sweeps' holes) to hold a fix the bench found.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"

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

/// Removes round patches of the scan (radius 80 mm about random vertices of the
/// body, posed as the scanner posed it) until `fraction` of its body points are
/// gone. Returns the share of body points removed.
inline double cut_holes(modeling::Points& pts, const modeling::ScanSimResult& scan,
                        const modeling::TriMesh& mesh, double fraction, std::uint64_t seed) {
  if (fraction <= 0) return 0;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, mesh.vertices.rows() - 1);
  const double r2 = 80.0 * 80.0;
  const double yaw = scan.yaw_deg * M_PI / 180;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, modeling::Vec3::UnitZ()).toRotationMatrix();
  std::vector<char> gone(static_cast<std::size_t>(pts.rows()), 0);
  std::size_t removed = 0;
  const auto target = static_cast<std::size_t>(fraction * double(scan.body_points));
  for (int guard = 0; removed < target && guard < 10'000; ++guard) {
    const modeling::Vec3 c = turn * modeling::Vec3(mesh.vertices.row(pick(rng)).transpose()) + scan.offset;
    for (Eigen::Index i = 0; i < pts.rows(); ++i) {
      if (gone[std::size_t(i)]) continue;
      if ((pts.row(i).transpose() - c).squaredNorm() < r2) gone[std::size_t(i)] = 1, ++removed;
    }
  }
  modeling::Points kept(pts.rows() - Eigen::Index(removed), 3);
  Eigen::Index at = 0;
  for (Eigen::Index i = 0; i < pts.rows(); ++i)
    if (!gone[std::size_t(i)]) kept.row(at++) = pts.row(i);
  pts = std::move(kept);
  return double(removed) / double(std::max<std::size_t>(1, scan.body_points));
}

}  // namespace sartor::bench
