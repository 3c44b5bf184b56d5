// Timing of the first scan stages (normalize_frame, filter_noise, orient) on a
// simulated 400,000-point scan (with and without a floor patch) and on the
// makehuman scans of ../shared/data: the median of 5 runs of each stage after a
// warm-up run, wall and CPU time, one thread; with the share of points kept and
// the error of the recovered facing against the scan's known yaw.
//
//     build/tests/bench_scan_prep [runs]

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/filter_noise.h"
#include "modeling/scan/normalize_frame.h"
#include "modeling/scan/orient.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"

namespace {

using namespace sartor::modeling;

struct Timing {
  double wall_ms = 0, cpu_ms = 0;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Median wall and CPU time of `runs` calls of f, after one untimed call (the
// allocator's first growth of the heap faults in fresh pages, which on some
// virtual machines costs more than the work).
template <class F>
Timing time_median(int runs, F&& f) {
  f();
  std::vector<double> wall, cpu;
  for (int r = 0; r < runs; ++r) {
    const std::clock_t c0 = std::clock();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    const std::clock_t c1 = std::clock();
    wall.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    cpu.push_back(1000.0 * static_cast<double>(c1 - c0) / CLOCKS_PER_SEC);
  }
  return {median(wall), median(cpu)};
}

double angle_between(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d >= 180) d -= 360;
  if (d < -180) d += 360;
  return d;
}

void bench(const std::string& name, const Points& raw, double true_yaw_deg, int runs) {
  FrameResult frame;
  FilterNoiseResult clean;
  OrientResult turned;
  const Timing tn = time_median(runs, [&] { frame = normalize_frame(raw); });
  const Timing tf = time_median(runs, [&] { clean = filter_noise(frame.points); });
  const Timing to = time_median(runs, [&] { turned = orient(clean.points); });
  const double kept = 100.0 * static_cast<double>(clean.kept) / static_cast<double>(clean.input_points);
  fmt::print("{:<22} {:>8} | {:>6.1f} {:>6.1f} | {:>6.1f} {:>6.1f} | {:>6.1f} {:>6.1f} | {:>6.1f} {:>6.1f} | {:>6.2f}% {:>+6.2f}\n",
             name, raw.rows(), tn.wall_ms, tn.cpu_ms, tf.wall_ms, tf.cpu_ms, to.wall_ms, to.cpu_ms,
             tn.wall_ms + tf.wall_ms + to.wall_ms, tn.cpu_ms + tf.cpu_ms + to.cpu_ms, kept,
             angle_between(turned.facing_deg, true_yaw_deg));
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  fmt::print("scan preparation, median of {} runs, milliseconds (wall, cpu)\n", runs);
  fmt::print("{:<22} {:>8} | {:>13} | {:>13} | {:>13} | {:>13} | {:>7} {:>6}\n", "scan", "points", "normalize",
             "filter_noise", "orient", "total", "kept", "yaw err");
  fmt::print("{}\n", std::string(118, '-'));

  const auto people = sample_people(builtin_population(), Sex::female, 1, 42);
  const TriMesh mesh = build_mesh(synthesize_body(people[0]).model);
  for (const bool floor : {false, true}) {
    const ScanSimResult scan = simulate_scan(mesh, {.target_points = 400'000, .floor_patch = floor}, 42);
    bench(floor ? "synthetic 400k + floor" : "synthetic 400k", scan.points, scan.yaw_deg, runs);
  }

  const std::filesystem::path dir = std::filesystem::path(SARTOR_SHARED_DATA) / "makehuman";
  if (!std::filesystem::exists(dir)) {
    fmt::print("({} is absent: makehuman scans skipped)\n", dir.string());
    return 0;
  }
  for (const char* name : {"mh_dev00_female", "mh_dev01_male", "mh_dev02_female", "mh_dev03_male"}) {
    const auto ply = dir / (std::string(name) + ".scan.ply");
    if (!std::filesystem::exists(ply)) continue;
    std::ifstream in(dir / (std::string(name) + ".json"));
    const double yaw = nlohmann::json::parse(in)["scan"]["yaw_deg"].get<double>();
    bench(name, read_scan(ply).points, yaw, runs);
  }
  return 0;
}
