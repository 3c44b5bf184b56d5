// The scan pipeline's benchmark: accuracy, speed and robustness of process_scan.
//
//   (a) accuracy on synthetic people: N bodies drawn from the ANSUR II summary
//       (women and men alternating), synthesised, scanned with the simulated
//       scanner's defaults (~400,000 points, or --points, random yaw and
//       offset) and run through process_scan; per catalogue measurement the
//       mean error, MAE and the 95% confidence interval of the mean error
//       against the synthesis truth (measure() of the synthesised model).
//       ISO 20685-1 asks that the interval lie inside the measurement's
//       allowance; the table says which do.
//   (b) the MakeHuman scans of ../shared/data (another scanner, realistic bodies)
//       against their files' truth_mm, body by body, with the MAE.
//   (c) timing: median and p95 wall time of process_scan on 400,000-point scans
//       (each run several times after a warm-up), pinned to one core, and the peak
//       memory (ru_maxrss) of a fresh process that reads the scans and runs the
//       pipeline; beside it, with --open3d, the Open3D baseline (statistical
//       outlier removal + Poisson reconstruction, tests/bench/open3d_baseline.py)
//       on the first scan's PLY, and the ratio.
//   (d) robustness sweeps (--sweeps): yaw 0-350 in 10 degree steps, arm
//       abduction 15-50 degrees, statures 1.45-2.05 m, slimmest to heaviest people
//       of the population, range noise 0-2 mm, stray points up to 1%, holes up to
//       10% of the surface (and a floor patch), scans of 400,000 down to 25,000
//       points (the floor is 20,000 after filtering); per condition the
//       failures and the worst errors.
//
// While process_scan cannot finish, every run counts as a failure and the bench
// prints why; the timing then is the time to that failure, marked as such.
//
//   build/tests/bench_scan [--bodies 100] [--seed 1] [--points 400000] [--jobs 1] [--out out/bench_scan]
//                          [--sweeps all|yaw,abduction,stature,build,noise,strays,holes,density]
//                          [--sweep-bodies 3] [--timing-scans 3] [--timing-runs 5] [--open3d]
//                          [--open3d-runs 3] [--python /usr/bin/python3]
//                          [--skip-accuracy] [--skip-makehuman] [--skip-timing]
//                          [--per-body stature,crotch_height,...]
//
// --per-body lists, for the accuracy bodies, each named measurement's truth, the
// pipeline's error and (for a level the cloud detector reports as a landmark)
// the cloud's own error, body by body: the errors behind a mean.
//
// Results go to stdout as tables and to OUT/bench_scan.json; the timing scans are
// OUT/timing_scan_400k_N.ply.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/process_scan.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"
#include "tests/bench/bench_people.h"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace sartor::modeling;
using sartor::bench::cut_holes;

// ---- options -------------------------------------------------------------------

struct Args {
  int bodies = 100;              // (a) synthetic bodies
  std::uint64_t seed = 1;        // seeds every draw
  unsigned jobs = 1;             // bodies processed at once in (a) and (d)
  fs::path out = "out/bench_scan";
  std::set<std::string> sweeps;  // (d) conditions to run
  int sweep_bodies = 3;          // people per sweep condition
  std::size_t points = ScanSimOptions{}.target_points;  // (a) points per scan
  int timing_runs = 5;           // (c) timed runs of each scan after a warm-up
  int timing_scans = 3;          // (c) 400,000-point scans (women and men alternating)
  bool open3d = false;           // (c) run the Open3D baseline
  int open3d_runs = 3;
  std::string python = "/usr/bin/python3";  // Debian's, where python3-open3d installs
  bool accuracy = true, makehuman = true, timing = true;
  fs::path makehuman_dir = fs::path(SARTOR_SHARED_DATA) / "makehuman";
  std::vector<std::string> per_body;  // (a) measurements listed body by body
};

const std::vector<std::string> kSweeps{"yaw", "abduction", "stature", "build", "noise", "strays", "holes", "density"};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "bench_scan: %s\n(see the comment at the top of tests/bench/bench_scan.cpp)\n",
               why.c_str());
  std::exit(2);
}

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--bodies") a.bodies = std::stoi(value());
    else if (k == "--seed") a.seed = std::stoull(value());
    else if (k == "--points") a.points = std::max<std::size_t>(1, std::stoull(value()));
    else if (k == "--jobs") a.jobs = static_cast<unsigned>(std::max(1, std::stoi(value())));
    else if (k == "--out") a.out = value();
    else if (k == "--sweep-bodies") a.sweep_bodies = std::max(1, std::stoi(value()));
    else if (k == "--timing-runs") a.timing_runs = std::max(1, std::stoi(value()));
    else if (k == "--timing-scans") a.timing_scans = std::max(1, std::stoi(value()));
    else if (k == "--open3d") a.open3d = true;
    else if (k == "--open3d-runs") a.open3d_runs = std::max(1, std::stoi(value()));
    else if (k == "--python") a.python = value();
    else if (k == "--makehuman") a.makehuman_dir = value();
    else if (k == "--skip-accuracy") a.accuracy = false;
    else if (k == "--skip-makehuman") a.makehuman = false;
    else if (k == "--skip-timing") a.timing = false;
    else if (k == "--per-body") {
      std::stringstream list(value());
      for (std::string s; std::getline(list, s, ',');) {
        if (builtin_catalogue().find(s) < 0) usage("unknown measurement '" + s + "'");
        a.per_body.push_back(s);
      }
    }
    else if (k == "--sweeps") {
      std::stringstream list(value());
      for (std::string s; std::getline(list, s, ',');) {
        if (s == "all") a.sweeps.insert(kSweeps.begin(), kSweeps.end());
        else if (std::find(kSweeps.begin(), kSweeps.end(), s) != kSweeps.end()) a.sweeps.insert(s);
        else usage("unknown sweep '" + s + "'");
      }
    } else {
      usage("unknown option " + k);
    }
  }
  if (a.bodies < 0) usage("--bodies must be >= 0");
  return a;
}

// ---- small statistics ----------------------------------------------------------

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double at = q * double(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (at - double(lo)) * (v[hi] - v[lo]);
}

// Student's t, 97.5% quantile, by the Cornish-Fisher expansion about the normal
// quantile (within 0.5% of the table for 3 or more degrees of freedom).
double t975(int dof) {
  if (dof < 1) return NAN;
  if (dof == 1) return 12.706;
  if (dof == 2) return 4.303;
  const double z = 1.959964, v = dof;
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * v * v * v);
}

struct ErrorStats {
  int n = 0;
  double mean = NAN, sd = NAN, mae = NAN, max_abs = NAN, ci_lo = NAN, ci_hi = NAN;
  bool inside = false;      // the 95% CI of the mean error lies inside +-allowance
  bool mae_inside = false;  // MAE <= allowance
};

ErrorStats error_stats(const std::vector<double>& e, double allowance) {
  ErrorStats s;
  s.n = static_cast<int>(e.size());
  if (e.empty()) return s;
  double sum = 0, abs_sum = 0, max_abs = 0;
  for (double x : e) sum += x, abs_sum += std::abs(x), max_abs = std::max(max_abs, std::abs(x));
  s.mean = sum / s.n;
  s.mae = abs_sum / s.n;
  s.max_abs = max_abs;
  if (s.n >= 2) {
    double ss = 0;
    for (double x : e) ss += (x - s.mean) * (x - s.mean);
    s.sd = std::sqrt(ss / (s.n - 1));
    const double half = t975(s.n - 1) * s.sd / std::sqrt(double(s.n));
    s.ci_lo = s.mean - half;
    s.ci_hi = s.mean + half;
  } else {
    s.ci_lo = s.ci_hi = s.mean;
  }
  if (allowance > 0) {
    s.inside = s.ci_lo >= -allowance && s.ci_hi <= allowance;
    s.mae_inside = s.mae <= allowance;
  }
  return s;
}

json stats_json(const ErrorStats& s) {
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"n", s.n},          {"mean_mm", num(s.mean)}, {"sd_mm", num(s.sd)},
          {"mae_mm", num(s.mae)}, {"max_abs_mm", num(s.max_abs)},
          {"ci95_mm", {num(s.ci_lo), num(s.ci_hi)}}, {"ci_inside_allowance", s.inside},
          {"mae_inside_allowance", s.mae_inside}};
}

// A number for a table, "-" when there is none.
std::string num(double v) { return std::isfinite(v) ? fmt::format("{:.2f}", v) : "-"; }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ---- bodies, scans and runs ----------------------------------------------------------

using sartor::bench::derive;
using sartor::bench::draw_people;
using sartor::bench::uniform01;

// A synthesised person and the truth to judge a scan of it by.
struct Body {
  std::string id;
  Person person;
  double abduction_deg = 30;
  TriMesh mesh;
  Measurements truth;  // measure(model) of the synthesised model
  SurfaceDimple navel; // the synthesised navel, which the scanner sees
  std::string error;   // synthesis failed: why
};

Body make_body(const Person& person, double abduction_deg) {
  Body b;
  b.id = person.id;
  b.person = person;
  b.abduction_deg = abduction_deg;
  try {
    const SynthesisResult res = synthesize_body(person, {.arm_abduction_deg = abduction_deg});
    b.truth = measure(res.model).values;
    b.mesh = build_mesh(res.model);
    b.navel = res.navel;
  } catch (const std::exception& e) {
    b.error = e.what();
  }
  return b;
}

// One scan of one body, with what to do to it.
struct Case {
  std::string condition;
  const Body* body = nullptr;
  ScanSimOptions scan;
  std::uint64_t scan_seed = 1;
  double hole_fraction = 0;  // share of the body's points cut away in round patches
};

struct Outcome {
  bool ok = false;
  std::string error;          // why process_scan (or the set-up) failed
  std::vector<double> errors; // measured - truth, per catalogue entry (NaN where either is missing)
  double seconds = 0;         // process_scan's wall time
  double missed_area = 0;     // scanner's missed share of the surface
  double holes_cut = 0;       // share of body points cut away
  std::vector<LandmarkReport> landmarks;  // what the cloud detector found
};

// process_scan's message starts with the source; group failures without it.
std::string reason(const std::string& msg, const std::string& source) {
  const std::string prefix = source + ": ";
  return msg.rfind(prefix, 0) == 0 ? msg.substr(prefix.size()) : msg;
}

Outcome run_case(const Case& c) {
  Outcome o;
  const Catalogue& cat = builtin_catalogue();
  o.errors.assign(cat.size(), NAN);
  if (!c.body->error.empty()) {
    o.error = "synthesis failed: " + c.body->error;
    return o;
  }
  try {
    ScanSimOptions scanner = c.scan;
    scanner.dimples.push_back(c.body->navel);
    ScanSimResult scan = simulate_scan(c.body->mesh, scanner, c.scan_seed);
    o.missed_area = scan.missed_area_fraction;
    o.holes_cut = cut_holes(scan.points, scan, c.body->mesh, c.hole_fraction,
                            derive(c.scan_seed, 77));
    const auto t0 = std::chrono::steady_clock::now();
    try {
      const ScanResult r = process_scan(scan.points, {}, c.body->id);
      o.seconds = seconds_since(t0);
      o.landmarks = r.report.landmarks;
      for (std::size_t k = 0; k < cat.size(); ++k) {
        const double m = k < r.measured.values.values.size() ? r.measured.values.values[k] : NAN;
        const double t = c.body->truth.values[k];
        if (std::isfinite(m) && std::isfinite(t)) o.errors[k] = m - t;
      }
      o.ok = true;
    } catch (const std::exception& e) {
      o.seconds = seconds_since(t0);
      o.error = reason(e.what(), c.body->id);
    }
  } catch (const std::exception& e) {
    o.error = std::string("scan simulation failed: ") + e.what();
  }
  return o;
}

// Runs fn(i) for i in [0, n) on `jobs` threads, with a progress line on stderr.
template <class F>
void parallel_for(std::size_t n, unsigned jobs, const std::string& label, F&& fn) {
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print;
  const bool tty = ::isatty(2);  // a progress line only for a person watching
  auto worker = [&] {
    for (std::size_t i; (i = next++) < n;) {
      fn(i);
      const std::size_t d = ++done;
      if (!tty) continue;
      std::lock_guard lock(print);
      std::fprintf(stderr, "\r%s %zu/%zu", label.c_str(), d, n);
      std::fflush(stderr);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < std::min<unsigned>(jobs, unsigned(std::max<std::size_t>(1, n))); ++t)
    pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (tty) std::fprintf(stderr, "\n");
}

// Failure reasons with their counts, most frequent first.
std::vector<std::pair<std::string, int>> failure_reasons(const std::vector<Outcome>& outs) {
  std::map<std::string, int> count;
  for (const Outcome& o : outs)
    if (!o.ok) ++count[o.error];
  std::vector<std::pair<std::string, int>> v(count.begin(), count.end());
  std::sort(v.begin(), v.end(), [](auto& a, auto& b) { return a.second > b.second; });
  return v;
}

json failures_json(const std::vector<Outcome>& outs) {
  json j = json::array();
  for (const auto& [why, n] : failure_reasons(outs)) j.push_back({{"reason", why}, {"count", n}});
  return j;
}

void print_failures(const std::vector<Outcome>& outs, std::size_t max_lines = 5) {
  const auto reasons = failure_reasons(outs);
  std::size_t shown = 0;
  for (const auto& [why, n] : reasons) {
    if (shown++ == max_lines) {
      fmt::print("  ... and {} other reasons\n", reasons.size() - max_lines);
      break;
    }
    fmt::print("  failed {}x: {}\n", n, why);
  }
}


// ---- (a) accuracy on synthetic people -----------------------------------------------------

// The cloud detector's own value of a level, from its landmarks (NaN when it
// reports none): the model's value is synthesis and the section fit on top of it.
double cloud_level(const std::vector<LandmarkReport>& lms, const std::string& measurement) {
  static const std::map<std::string, std::vector<std::string>> kLandmarks = {
      {"stature", {"vertex"}},         {"crotch_height", {"crotch"}},
      {"hip_height", {"hip"}},         {"waist_height", {"waist"}},
      {"omphalion_height", {"omphalion"}}, {"bust_height", {"bust"}},
      {"knee_height", {"knee"}},       {"axilla_height", {"armpit_left", "armpit_right"}},
      {"front_neck_height", {"suprasternale"}}, {"cervicale_height", {"cervicale"}},
      {"acromion_height", {"acromion_left", "acromion_right"}}};
  const auto it = kLandmarks.find(measurement);
  if (it == kLandmarks.end()) return NAN;
  double sum = 0;
  int n = 0;
  for (const std::string& name : it->second)
    for (const LandmarkReport& l : lms)
      if (l.name == name) sum += l.value_mm, ++n;
  return n == int(it->second.size()) ? sum / n : NAN;
}

// --per-body: each body's truth, model error and cloud error of the named measurements.
void print_per_body(const Args& args, const std::vector<Person>& people, const std::vector<Outcome>& outs,
                    const std::vector<Measurements>& truths) {
  const Catalogue& cat = builtin_catalogue();
  fmt::print("\nper body: truth / error of the model / error of the cloud's level (mm)\n{:<20} {:>5}", "body", "BMI");
  for (const std::string& n : args.per_body) fmt::print(" {:>26}", n);
  fmt::print("\n");
  for (std::size_t i = 0; i < outs.size(); ++i) {
    const Person& p = people[i];
    const double h = p.values.at("stature") / 1000.0;
    fmt::print("{:<20} {:>5.1f}", p.id, p.values.at("weightkg") / (h * h));
    for (const std::string& n : args.per_body) {
      const std::size_t k = std::size_t(cat.index(n));
      const double t = k < truths[i].values.size() ? truths[i].values[k] : NAN;
      const double c = cloud_level(outs[i].landmarks, n) - t;
      fmt::print(" {:>26}", outs[i].ok ? fmt::format("{:.0f} {:+.1f} {}", t, outs[i].errors[k],
                                                     std::isfinite(c) ? fmt::format("{:+.1f}", c) : "-")
                                       : "failed");
    }
    fmt::print("\n");
  }
}

json accuracy(const Args& args) {
  const Catalogue& cat = builtin_catalogue();
  if (args.points == ScanSimOptions{}.target_points)
    fmt::print("\n== (a) accuracy: {} synthetic bodies, scanner defaults (~400,000 points) ==\n", args.bodies);
  else
    fmt::print("\n== (a) accuracy: {} synthetic bodies, scans of ~{} points ==\n", args.bodies,
               fmt::group_digits(args.points));
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Person> people = draw_people(args.bodies, args.seed, "bench");
  std::vector<Outcome> outs(people.size());
  std::vector<Measurements> truths(people.size());
  parallel_for(people.size(), args.jobs, "accuracy", [&](std::size_t i) {
    const Body body = make_body(people[i], sartor::bench::accuracy_abduction(args.seed, int(i)));
    truths[i] = body.truth;
    outs[i] = run_case({.condition = "default", .body = &body, .scan = {.target_points = args.points},
                        .scan_seed = sartor::bench::accuracy_scan_seed(args.seed, int(i))});
  });
  int ok = 0;
  for (const Outcome& o : outs) ok += o.ok;
  fmt::print("{} of {} bodies measured ({:.0f} s)\n", ok, outs.size(), seconds_since(t0));
  print_failures(outs);
  if (!args.per_body.empty()) print_per_body(args, people, outs, truths);

  json per = json::object();
  int judged = 0, inside = 0, mae_inside = 0;
  fmt::print("{:<30} {:>4} {:>8} {:>8} {:>8} {:>19} {:>6}  {}\n", "measurement", "n", "mean", "MAE", "max",
             "95% CI of mean", "allow", "CI inside");
  for (std::size_t k = 0; k < cat.size(); ++k) {
    const MeasurementSpec& spec = cat.measurements[k];
    std::vector<double> e;
    for (const Outcome& o : outs)
      if (o.ok && std::isfinite(o.errors[k])) e.push_back(o.errors[k]);
    const ErrorStats s = error_stats(e, spec.iso_allowance);
    if (spec.iso_allowance > 0 && s.n > 0) {
      ++judged;
      inside += s.inside;
      mae_inside += s.mae_inside;
    }
    fmt::print("{:<30} {:>4} {:>8} {:>8} {:>8} {:>19} {:>6}  {}\n", spec.name, s.n, num(s.mean), num(s.mae),
               num(s.max_abs), s.n ? fmt::format("[{:>7.2f}, {:>7.2f}]", s.ci_lo, s.ci_hi) : "-", spec.iso_allowance > 0 ? fmt::format("{:g}", spec.iso_allowance) : "-",
               s.n == 0 || spec.iso_allowance <= 0 ? "-" : s.inside ? "yes" : "NO");
    json js = stats_json(s);
    js["unit"] = spec.unit;
    js["iso_allowance_mm"] = spec.iso_allowance;
    per[spec.name] = js;
  }
  int with_allowance = 0;
  for (const MeasurementSpec& spec : cat.measurements) with_allowance += spec.iso_allowance > 0;
  fmt::print("inside the ISO 20685-1 allowance (95% CI of the mean error): {} of {} measurements "
             "({} judged; MAE inside: {})\n",
             inside, with_allowance, judged, mae_inside);
  return {{"bodies", outs.size()},        {"measured", ok},
          {"failures", failures_json(outs)}, {"measurements", per},
          {"with_allowance", with_allowance}, {"judged", judged},
          {"ci_inside", inside},          {"mae_inside", mae_inside},
          {"share_inside", with_allowance ? double(inside) / with_allowance : 0.0}};
}

// ---- (b) the MakeHuman scans ------------------------------------------------------------

// The reference's definition of each compared measurement (data README): the
// extremal girths of the scan report where it takes a girth at an extreme, the
// catalogue's measurement otherwise. The catalogue's own girths (ANSUR's,
// at landmarks) are printed beside them for information.
double reference_value(const ScanResult& r, const std::string& name) {
  static const std::map<std::string, std::string> extremal{{"bust_girth", "bust_girth_max"},
                                                           {"waist_girth", "waist_girth_min"},
                                                           {"hip_girth", "hip_girth_max"},
                                                           {"thigh_girth", "thigh_girth_max"},
                                                           {"calf_girth", "calf_girth_max"}};
  const auto it = extremal.find(name);
  if (it == extremal.end()) return r.measured.values[name];
  for (const ExtremalGirth& g : r.report.extremal_girths)
    if (g.name == it->second) return g.value_mm;
  return NAN;
}

json makehuman(const Args& args) {
  const std::vector<std::string> names{"stature", "crotch_height", "bust_girth", "waist_girth",
                                       "hip_girth", "thigh_girth", "calf_girth"};
  fmt::print("\n== (b) MakeHuman scans against truth_mm ==\n");
  if (!fs::is_directory(args.makehuman_dir)) {
    fmt::print("({} is absent: skipped)\n", args.makehuman_dir.string());
    return {{"skipped", "data absent"}};
  }
  std::vector<fs::path> scans;
  for (const auto& entry : fs::directory_iterator(args.makehuman_dir)) {
    const std::string f = entry.path().filename().string();
    if (f.size() > 9 && f.compare(f.size() - 9, 9, ".scan.ply") == 0) scans.push_back(entry.path());
  }
  std::sort(scans.begin(), scans.end());
  const Catalogue& cat = builtin_catalogue();
  // [0] the reference's definitions (judged), [1] the catalogue's.
  std::map<std::string, std::vector<double>> errs[2];
  json bodies = json::array();
  std::string table[2];
  for (auto& t : table) {
    t = fmt::format("{:<18}", "scan");
    for (const auto& n : names) t += fmt::format(" {:>14}", n);
    t += "\n";
  }
  for (const fs::path& scan : scans) {
    const std::string stem = scan.filename().string().substr(0, scan.filename().string().size() - 9);
    json truth;
    {
      std::ifstream in(scan.parent_path() / (stem + ".json"));
      truth = json::parse(in)["truth_mm"];
    }
    json entry = {{"scan", stem}};
    for (auto& t : table) t += fmt::format("{:<18}", stem);
    try {
      const ScanResult r = process_scan(read_scan(scan).points, {}, scan.filename().string());
      for (const auto& n : names) {
        const double t = truth.value(n, NAN);
        const double ours[2] = {reference_value(r, n), r.measured.values[n]};
        for (int d = 0; d < 2; ++d) {
          const double e = ours[d] - t;
          if (std::isfinite(e)) errs[d][n].push_back(e);
          const char* key[2] = {"reference_definition", "catalogue_definition"};
          entry[key[d]]["measured_mm"][n] = std::isfinite(ours[d]) ? json(ours[d]) : json(nullptr);
          entry[key[d]]["error_mm"][n] = std::isfinite(e) ? json(e) : json(nullptr);
          table[d] += fmt::format(" {:>14}", std::isfinite(e) ? fmt::format("{:+.1f}", e) : "-");
        }
      }
      for (auto& t : table) t += "\n";
    } catch (const std::exception& e) {
      entry["error"] = e.what();
      for (auto& t : table) t += fmt::format(" failed: {}\n", reason(e.what(), scan.filename().string()));
    }
    bodies.push_back(entry);
  }
  json mae[2] = {json::object(), json::object()};
  for (int d = 0; d < 2; ++d) {
    table[d] += fmt::format("{:<18}", "MAE (allowance)");
    for (const auto& n : names) {
      const double allowance = cat.measurements[std::size_t(cat.index(n))].iso_allowance;
      const ErrorStats s = error_stats(errs[d][n], allowance);
      mae[d][n] = {{"n", s.n}, {"mae_mm", std::isfinite(s.mae) ? json(s.mae) : json(nullptr)},
                   {"iso_allowance_mm", allowance}, {"inside", s.n > 0 && s.mae_inside}};
      table[d] += fmt::format(" {:>14}", s.n ? fmt::format("{:.1f} ({:g}){}", s.mae, allowance, s.mae_inside ? "" : "!") : "-");
    }
    table[d] += "\n";
  }
  fmt::print("errors against the reference, in its definitions (girths at their extremes, the scan "
             "report's extremal girths):\n{}", table[0]);
  fmt::print("\nfor information, the catalogue's girths (ANSUR's definitions, at landmarks: the hip at "
             "the buttocks, the calf above the knee):\n{}", table[1]);
  return {{"scans", bodies}, {"mae", mae[0]}, {"mae_catalogue_definitions", mae[1]}};
}

// ---- (c) timing ----------------------------------------------------------------------

// Pins the process to the first core it may run on: "one core of this machine".
bool pin_to_one_core() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) != 0) return false;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(c, &one);
    return sched_setaffinity(0, sizeof one, &one) == 0;
  }
  return false;
}

// The child process of the timing: a fresh process whose peak memory is the
// pipeline's (plus the scan's reading). Prints one JSON line.
int time_child(const std::vector<fs::path>& scan_paths, int runs) {
  const bool pinned = pin_to_one_core();
  std::vector<double> wall, cpu;
  std::string error;
  Eigen::Index points = 0;
  for (const fs::path& scan_path : scan_paths) {
    const Points pts = read_scan(scan_path).points;
    points = std::max(points, pts.rows());
    for (int r = 0; r <= runs; ++r) {  // run 0 warms up
      const std::clock_t c0 = std::clock();
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const ScanResult res = process_scan(pts, {}, scan_path.filename().string());
        (void)res;
      } catch (const std::exception& e) {
        error = e.what();
      }
      if (r > 0) {
        wall.push_back(seconds_since(t0));
        cpu.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
      }
    }
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const json out = {{"max_points", points},
                    {"pinned_to_one_core", pinned},
                    {"scans", scan_paths.size()},
                    {"runs", wall.size()},
                    {"median_s", quantile(wall, 0.5)},
                    {"p95_s", quantile(wall, 0.95)},
                    {"median_cpu_s", quantile(cpu, 0.5)},
                    {"peak_rss_mb", double(ru.ru_maxrss) / 1024.0},
                    {"completed", error.empty()},
                    {"error", error}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

std::string run_capture(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) {
    *status = -1;
    return out;
  }
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  *status = pclose(p);
  return out;
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

json timing(const Args& args) {
  fmt::print("\n== (c) timing: process_scan on {} 400,000-point scans, one core ==\n", args.timing_scans);
  const auto people = draw_people(args.timing_scans, derive(args.seed, 99), "timing");
  fs::create_directories(args.out);
  std::vector<fs::path> plys;
  std::string files;
  for (std::size_t i = 0; i < people.size(); ++i) {
    const Body body = make_body(people[i], 30);
    if (!body.error.empty()) {
      fmt::print("synthesis failed: {}\n", body.error);
      return {{"error", body.error}};
    }
    const ScanSimResult scan =
        simulate_scan(body.mesh, {.target_points = 400'000, .dimples = {body.navel}}, derive(args.seed, 98, i));
    plys.push_back(args.out / fmt::format("timing_scan_400k_{}.ply", i));
    write_points_ply(plys.back(), scan.points, "bench_scan timing scan");
    fmt::print("scan {}: {} points ({} on the body), written to {}\n", i, scan.points.rows(), scan.body_points,
               plys.back().string());
    files += " " + quote(plys.back().string());
  }
  const fs::path& ply = plys.front();

  const fs::path self = fs::read_symlink("/proc/self/exe");
  int status = 0;
  const std::string out = run_capture(
      quote(self.string()) + " --time-child " + std::to_string(args.timing_runs) + files, &status);
  json t;
  try {
    t = json::parse(out.substr(out.find('{')));
  } catch (const std::exception&) {
    fmt::print("the timing process failed (status {}): {}\n", status, out);
    return {{"error", "timing process failed"}};
  }
  const bool done = t["completed"].get<bool>();
  fmt::print("{} runs{}: median {:.3f} s, p95 {:.3f} s wall (median {:.3f} s CPU); peak memory {:.0f} MB{}\n",
             t["runs"].get<int>(),
             t["pinned_to_one_core"].get<bool>() ? " pinned to one core" : " (could not pin to one core)",
             t["median_s"].get<double>(), t["p95_s"].get<double>(), t["median_cpu_s"].get<double>(),
             t["peak_rss_mb"].get<double>(),
             done ? "" : "\n  NOT COMPLETED: these are times to the failure: " + t["error"].get<std::string>());
  t["scan_files"] = json::array();
  for (const fs::path& p : plys) t["scan_files"].push_back(p.string());

  if (args.open3d) {
    const fs::path script = fs::path(SARTOR_BENCH_SOURCE_DIR) / "open3d_baseline.py";
    // One OpenMP thread and one core, as for sartor.
    const std::string cmd = "OMP_NUM_THREADS=1 taskset -c 0 " + quote(args.python) + " " +
                            quote(script.string()) + " " + quote(ply.string()) + " --runs " +
                            std::to_string(args.open3d_runs);
    const std::string o3 = run_capture(cmd, &status);
    json o;
    try {
      if (status != 0) throw std::runtime_error("exit status");
      o = json::parse(o3.substr(o3.find('{')));
    } catch (const std::exception&) {
      fmt::print("Open3D baseline failed (status {}; its messages are on stderr): {}\n", status, o3);
      t["open3d"] = {{"error", o3}};
      return t;
    }
    const double ratio = o["median_total_s"].get<double>() / t["median_s"].get<double>();
    const double cpu_ratio = o["median_total_cpu_s"].get<double>() / t["median_cpu_s"].get<double>();
    fmt::print("Open3D {} (statistical outlier removal {:.2f} s + normals {:.2f} s + Poisson depth {} {:.2f} s): "
               "median {:.2f} s wall, {:.2f} s CPU, peak memory {:.0f} MB; Open3D / sartor = {:.1f} wall, "
               "{:.1f} CPU{}\n",
               o["open3d_version"].get<std::string>(), o["median_sor_s"].get<double>(),
               o["median_normals_s"].get<double>(), o["poisson_depth"].get<int>(), o["median_poisson_s"].get<double>(),
               o["median_total_s"].get<double>(), o["median_total_cpu_s"].get<double>(), o["peak_rss_mb"].get<double>(),
               ratio, cpu_ratio, done ? "" : " (sartor did not complete: not a fair ratio)");
    o["ratio_cpu_open3d_over_sartor"] = cpu_ratio;
    o["ratio_open3d_over_sartor"] = ratio;
    t["open3d"] = o;
  }
  return t;
}

// ---- (d) robustness sweeps --------------------------------------------------------------

struct Condition {
  std::string group, name;
  std::vector<Case> cases;
};

// The people of a sex nearest a target stature (scaled to it exactly: a person
// scaled as a whole keeps their proportions).
std::vector<Person> people_of_stature(const std::vector<Person>& pool, double stature_mm, int count) {
  std::vector<Person> v = pool;
  std::sort(v.begin(), v.end(), [&](const Person& a, const Person& b) {
    return std::abs(a.values.at("stature") - stature_mm) < std::abs(b.values.at("stature") - stature_mm);
  });
  v.resize(std::min<std::size_t>(v.size(), std::size_t(count)));
  for (Person& p : v) {
    const double f = stature_mm / p.values.at("stature");
    for (auto& [name, value] : p.values) {
      if (name == "age") continue;
      value *= name == "weightkg" ? f * f * f : f;
    }
  }
  return v;
}

double bmi(const Person& p) {
  const double h = p.values.at("stature") / 1000.0;
  return p.values.at("weightkg") / (h * h);
}

void sweeps(const Args& args, json& doc) {
  if (args.sweeps.empty()) return;
  const Catalogue& cat = builtin_catalogue();
  const int k = args.sweep_bodies;
  fmt::print("\n== (d) robustness sweeps, {} people per condition ==\n", k);
  std::vector<Condition> conds;
  // Bodies live in a list that never moves them (cases point at them).
  std::vector<std::unique_ptr<Body>> bodies;
  std::vector<std::pair<Person, double>> to_make;
  auto add_body = [&](const Person& p, double abduction) {
    to_make.push_back({p, abduction});
    bodies.push_back(std::make_unique<Body>());
    return bodies.back().get();
  };
  std::uint64_t case_no = 0;
  auto scan_seed = [&] { return derive(args.seed, 1000 + case_no++); };

  const std::vector<Person> base = draw_people(k, derive(args.seed, 500), "sweep");
  std::vector<Body*> base_bodies;
  for (const Person& p : base) base_bodies.push_back(add_body(p, 30));

  auto with_base = [&](const std::string& group, const std::string& name, ScanSimOptions opts, double holes = 0) {
    Condition c{group, name, {}};
    for (Body* b : base_bodies)
      c.cases.push_back({.condition = name, .body = b, .scan = opts, .scan_seed = scan_seed(), .hole_fraction = holes});
    conds.push_back(std::move(c));
  };
  if (args.sweeps.count("yaw"))
    for (int yaw = 0; yaw < 360; yaw += 10)
      with_base("yaw", fmt::format("yaw {} deg", yaw), {.random_pose = false, .yaw_deg = double(yaw)});
  if (args.sweeps.count("noise"))
    for (double noise : {0.0, 0.5, 1.0, 1.5, 2.0})
      with_base("noise", fmt::format("range noise {:g} mm", noise), {.range_noise_mm = noise});
  if (args.sweeps.count("strays"))
    for (double strays : {0.0, 0.004, 0.01})
      with_base("strays", fmt::format("strays {:g}%", 100 * strays), {.stray_fraction = strays});
  if (args.sweeps.count("strays")) with_base("strays", "floor patch", {.floor_patch = true});
  if (args.sweeps.count("holes"))
    for (double holes : {0.0, 0.025, 0.05, 0.10})
      with_base("holes", fmt::format("holes {:g}%", 100 * holes), {}, holes);
  if (args.sweeps.count("abduction"))
    for (int a = 15; a <= 50; a += 5) {
      Condition c{"abduction", fmt::format("arms {} deg", a), {}};
      for (const Person& p : base)
        c.cases.push_back({.condition = c.name, .body = add_body(p, a), .scan = {}, .scan_seed = scan_seed()});
      conds.push_back(std::move(c));
    }
  if (args.sweeps.count("stature") || args.sweeps.count("build")) {
    const PopulationModel& pop = builtin_population();
    const auto women = sample_people(pop, Sex::female, 4000, derive(args.seed, 600));
    const auto men = sample_people(pop, Sex::male, 4000, derive(args.seed, 601));
    if (args.sweeps.count("stature"))
      for (int s = 1450; s <= 2050; s += 100) {
        // The sex for whom the stature is commoner.
        const std::vector<Person>& pool = s < 1700 ? women : men;
        Condition c{"stature", fmt::format("stature {:.2f} m", s / 1000.0), {}};
        int i = 0;
        for (Person& p : people_of_stature(pool, s, k)) {
          p.id = fmt::format("stature-{}-{}", s, i++);
          c.cases.push_back({.condition = c.name, .body = add_body(p, 30), .scan = {}, .scan_seed = scan_seed()});
        }
        conds.push_back(std::move(c));
      }
    if (args.sweeps.count("build"))
      for (const auto* pool : {&women, &men}) {
        std::vector<Person> v = *pool;
        std::sort(v.begin(), v.end(), [](const Person& a, const Person& b) { return bmi(a) < bmi(b); });
        const std::size_t n = v.size(), kk = std::size_t(k);
        const std::pair<const char*, std::size_t> picks[] = {{"slimmest", 0}, {"median", n / 2 - kk / 2}, {"heaviest", n - kk}};
        for (const auto& [label, from] : picks) {
          Condition c{"build", "", {}};
          double lo = INFINITY, hi = 0;
          for (std::size_t j = from; j < from + kk; ++j) {
            Person p = v[j];
            p.id = fmt::format("build-{}-{}-{}", to_string(p.sex), label, j - from);
            lo = std::min(lo, bmi(p)), hi = std::max(hi, bmi(p));
            c.cases.push_back({.condition = "", .body = add_body(p, 30), .scan = {}, .scan_seed = scan_seed()});
          }
          c.name = fmt::format("{} {} (BMI {:.1f}-{:.1f})", to_string(v.front().sex), label, lo, hi);
          for (Case& cs : c.cases) cs.condition = c.name;
          conds.push_back(std::move(c));
        }
      }
  }
  // Last, so the other conditions keep the scan seeds they had before it.
  if (args.sweeps.count("density"))
    for (std::size_t n : {400'000, 200'000, 100'000, 60'000, 40'000, 25'000})
      with_base("density", fmt::format("{}k points", n / 1000), {.target_points = n});

  const auto t0 = std::chrono::steady_clock::now();
  parallel_for(to_make.size(), args.jobs, "sweep bodies", [&](std::size_t i) {
    *bodies[i] = make_body(to_make[i].first, to_make[i].second);
  });
  std::vector<const Case*> all;
  for (const Condition& c : conds)
    for (const Case& cs : c.cases) all.push_back(&cs);
  std::vector<Outcome> outs(all.size());
  parallel_for(all.size(), args.jobs, "sweep scans", [&](std::size_t i) { outs[i] = run_case(*all[i]); });
  fmt::print("{} scans in {:.0f} s\n", all.size(), seconds_since(t0));

  json jd = json::array();
  fmt::print("{:<34} {:>5} {:>7} {:>7} {:>6} {:>30} {:>24}  {}\n", "condition", "ok", "inside", "missed", "cut",
             "worst error (mm)", "worst key error (mm)", "first failure");
  std::size_t at = 0;
  std::string group;
  for (const Condition& c : conds) {
    if (c.group != group) fmt::print("-- {}\n", group = c.group);
    std::vector<Outcome> mine(outs.begin() + long(at), outs.begin() + long(at + c.cases.size()));
    at += c.cases.size();
    int ok = 0, judged = 0, within = 0;
    double worst = 0, worst_excess = -INFINITY, missed = 0, cut = 0;
    std::string worst_name;
    // The largest error among the key heights and girths (the worst overall is
    // mostly a surface length that synthesis takes from its priors).
    static const std::vector<std::string> kKey{"stature",    "crotch_height", "axilla_height", "hip_height",
                                               "bust_girth", "waist_girth",   "hip_girth",     "thigh_girth"};
    double key_worst = 0;
    std::string key_name;
    for (const Outcome& o : mine) {
      missed += o.missed_area / double(mine.size());
      cut += o.holes_cut / double(mine.size());
      if (!o.ok) continue;
      ++ok;
      for (std::size_t m = 0; m < cat.size(); ++m) {
        const double e = o.errors[m], allow = cat.measurements[m].iso_allowance;
        if (!std::isfinite(e) || allow <= 0) continue;
        ++judged;
        within += std::abs(e) <= allow;
        // The worst relative to its allowance.
        if (std::abs(e) - allow > worst_excess) worst_excess = std::abs(e) - allow, worst = e, worst_name = cat.measurements[m].name;
      }
      for (const std::string& name : kKey) {
        const double e = o.errors[std::size_t(cat.index(name))];
        if (std::isfinite(e) && std::abs(e) > std::abs(key_worst)) key_worst = e, key_name = name;
      }
    }
    const auto reasons = failure_reasons(mine);
    fmt::print("{:<34} {:>2}/{:<2} {:>7} {:>6.1f}% {:>5.1f}% {:>30} {:>24}  {}\n", c.name, ok, mine.size(),
               judged ? fmt::format("{:.0f}%", 100.0 * within / judged) : "-", 100 * missed, 100 * cut, worst_name.empty() ? "-" : fmt::format("{} {:+.1f}", worst_name, worst),
               key_name.empty() ? "-" : fmt::format("{} {:+.1f}", key_name, key_worst),
               reasons.empty() ? "" : fmt::format("{}x {}", reasons[0].second, reasons[0].first.substr(0, 90)));
    jd.push_back({{"group", c.group},
                  {"condition", c.name},
                  {"scans", mine.size()},
                  {"measured", ok},
                  {"share_within_allowance", judged ? json(double(within) / judged) : json(nullptr)},
                  {"missed_area_fraction", missed},
                  {"holes_cut_fraction", cut},
                  {"worst", worst_name.empty() ? json(nullptr) : json({{"measurement", worst_name}, {"error_mm", worst}})},
                  {"worst_key", key_name.empty() ? json(nullptr) : json({{"measurement", key_name}, {"error_mm", key_worst}})},
                  {"failures", failures_json(mine)}});
  }
  fmt::print("(inside: share of a condition's measurements within their ISO 20685-1 allowance; missed: "
             "surface the scanner missed; cut: body points cut away in holes; worst: largest error beyond its allowance; worst key: largest "
             "error of stature, crotch, axilla and hip height, bust, waist, hip and thigh girth)\n");
  doc["sweeps"] = jd;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::string(argv[1]) == "--time-child")
    return time_child(std::vector<fs::path>(argv + 3, argv + argc), std::atoi(argv[2]));
  const Args args = parse_args(argc, argv);
  json doc = {{"seed", args.seed}};
  try {
    if (args.accuracy && args.bodies > 0) doc["accuracy"] = accuracy(args);
    if (args.makehuman) doc["makehuman"] = makehuman(args);
    if (args.timing) doc["timing"] = timing(args);
    sweeps(args, doc);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_scan: %s\n", e.what());
    return 1;
  }
  fs::create_directories(args.out);
  const fs::path out = args.out / "bench_scan.json";
  sartor::modeling::detail::write_file_atomically(out, doc.dump(1) + "\n");
  fmt::print("\nwrote {}\n", out.string());
  return 0;
}
