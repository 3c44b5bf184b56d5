// sartor synth --count N --seed S --sex female|male|both --out DIR: synthetic people
// drawn from the ANSUR II summary, each as a feature model, its true measurements
// and (unless --no-scan) a simulated scan.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli/common.h"
#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct SynthArgs {
  int count = 1;                      // bodies to make
  std::uint64_t seed = 1;             // seeds every random choice
  std::string sex = "female";         // female, male or both (alternating)
  std::string out;                    // folder for the files
  std::size_t points = 400'000;       // approximate body points per scan
  bool no_scan = false;               // skip the simulated scans
  unsigned jobs = 0;                  // worker threads; 0: one per hardware thread
  bool json = false;                  // summary as JSON on stdout
};

// Per-body random streams come from (seed, body index, purpose) alone, so the
// output does not depend on how bodies are spread over threads.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index, std::uint64_t purpose) {
  return splitmix64(splitmix64(splitmix64(seed) ^ index) ^ purpose);
}
// Uniform in [0, 1) from 53 bits, the same with every standard library.
double unit_uniform(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

enum Purpose : std::uint64_t { kFemale = 1, kMale = 2, kAbduction = 3, kScan = 4 };

struct Body {
  Person person;
  int index = 0;             // position in the run
  double abduction_deg = 0;  // drawn from the seed
  std::uint64_t scan_seed = 0;
  // Filled by the worker:
  double max_error_mm = 0;
  std::string worst;
  std::size_t scan_points = 0;
  std::exception_ptr error;
};

// The people of the run, in order: one sex, or female and male alternating.
std::vector<Body> draw_bodies(const SynthArgs& args) {
  const PopulationModel& pop = builtin_population();
  auto draw = [&](Sex sex, int n) {
    auto people = sample_people(pop, sex, n, derive_seed(args.seed, 0, sex == Sex::female ? kFemale : kMale));
    // Ids name the user's seed, not the derived stream.
    for (std::size_t i = 0; i < people.size(); ++i)
      people[i].id = fmt::format("synth-{}-{}-{:06d}", to_string(sex), args.seed, i);
    return people;
  };
  std::vector<Person> people;
  if (args.sex == "both") {
    const auto female = draw(Sex::female, (args.count + 1) / 2);
    const auto male = draw(Sex::male, args.count / 2);
    for (int i = 0; i < args.count; ++i)
      people.push_back(i % 2 == 0 ? female[static_cast<std::size_t>(i / 2)]
                                  : male[static_cast<std::size_t>(i / 2)]);
  } else {
    people = draw(parse_sex(args.sex), args.count);
  }
  std::vector<Body> bodies(people.size());
  for (std::size_t i = 0; i < people.size(); ++i) {
    Body& b = bodies[i];
    b.person = std::move(people[i]);
    b.index = static_cast<int>(i);
    // The arms as a scanning booth asks: 15-45 degrees from the body.
    b.abduction_deg = 15 + 30 * unit_uniform(derive_seed(args.seed, i, kAbduction));
    b.scan_seed = derive_seed(args.seed, i, kScan);
  }
  return bodies;
}

void write_json_file(const fs::path& path, const nlohmann::json& doc) {
  detail::write_file_atomically(path, doc.dump(1) + "\n");
}

void make_body(const SynthArgs& args, Body& b) {
  const fs::path dir(args.out);
  const SynthesisResult res = synthesize_body(b.person, {.arm_abduction_deg = b.abduction_deg});
  b.max_error_mm = res.max_abs_error_mm;
  b.worst = res.worst;
  write_model(dir / (b.person.id + ".model.json"), res.model);

  // The truth is what the written model measures, whatever the synthesis reported.
  nlohmann::json doc = measurements_to_json(measure(res.model));
  doc["id"] = b.person.id;
  doc["sex"] = to_string(b.person.sex);
  doc["seed"] = args.seed;
  doc["index"] = b.index;
  doc["model_file"] = b.person.id + ".model.json";
  doc["arm_abduction_deg"] = b.abduction_deg;
  doc["ansur"] = b.person.values;
  doc["synthesis"] = {{"max_abs_error_mm", res.max_abs_error_mm},
                      {"worst", res.worst},
                      {"iterations", res.iterations},
                      {"errors_mm", res.errors}};
  if (!args.no_scan) {
    const std::string scan_name = b.person.id + ".scan.ply";
    const ScanSimResult scan =
        simulate_scan(build_mesh(res.model), {.target_points = args.points, .dimples = {res.navel}}, b.scan_seed);
    write_points_ply(dir / scan_name, scan.points,
                     fmt::format("sartor synth {} scan seed {}", b.person.id, b.scan_seed));
    b.scan_points = static_cast<std::size_t>(scan.points.rows());
    doc["scan"] = {{"file", scan_name},
                   {"seed", b.scan_seed},
                   {"target_points", args.points},
                   {"yaw_deg", scan.yaw_deg},
                   {"offset_mm", {scan.offset.x(), scan.offset.y(), scan.offset.z()}},
                   {"points", scan.points.rows()},
                   {"body_points", scan.body_points},
                   {"floor_points", scan.floor_points},
                   {"stray_points", scan.stray_points},
                   {"cluster_points", scan.cluster_points},
                   {"missed_area_fraction", scan.missed_area_fraction}};
  }
  write_json_file(dir / (b.person.id + ".json"), doc);
}

void run_synth(const SynthArgs& args) {
  if (args.count < 1) throw InvalidInputError(fmt::format("--count must be at least 1 (is {})", args.count));
  if (!args.no_scan && args.points < 1)
    throw InvalidInputError("--points must be at least 1");
  std::error_code ec;
  fs::create_directories(args.out, ec);
  if (ec || !fs::is_directory(args.out))
    throw IoError(fmt::format("{}: cannot create the output folder: {}", args.out,
                              ec ? ec.message() : "not a folder"));

  const auto start = std::chrono::steady_clock::now();
  std::vector<Body> bodies = draw_bodies(args);
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = std::min<unsigned>(args.jobs == 0 ? hw : args.jobs,
                                           static_cast<unsigned>(bodies.size()));
  log(fmt::format("synthesising {} bodies ({}) with seed {} into {} with {} thread{}{}",
                  bodies.size(), args.sex == "both" ? "female and male" : args.sex, args.seed, args.out, jobs, jobs == 1 ? "" : "s",
                  args.no_scan ? "" : fmt::format(", scans of ~{} points", args.points)));

  {
    Progress progress("synth", bodies.size());
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    auto worker = [&] {
      for (;;) {
        const std::size_t i = next++;
        if (i >= bodies.size() || failed) return;
        try {
          make_body(args, bodies[i]);
        } catch (...) {
          bodies[i].error = std::current_exception();
          failed = true;
        }
        progress.tick();
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < jobs; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  }
  // The first failure in body order, so the message does not depend on timing.
  for (const Body& b : bodies) {
    if (!b.error) continue;
    try {
      std::rethrow_exception(b.error);
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(b.person.id + ": " + e.what());
    } catch (const IoError&) {
      throw;
    } catch (const std::exception& e) {
      throw std::runtime_error(b.person.id + ": " + e.what());
    }
  }

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const Body* worst = &bodies.front();
  int female = 0;
  for (const Body& b : bodies) {
    if (b.max_error_mm > worst->max_error_mm) worst = &b;
    female += b.person.sex == Sex::female;
  }
  log(fmt::format("synthesised {} bodies ({} female, {} male) in {:.1f} s; largest synthesis "
                  "error {:.2f} mm ({}, {}); wrote {}",
                  bodies.size(), female, static_cast<int>(bodies.size()) - female, seconds,
                  worst->max_error_mm, worst->person.id, worst->worst, args.out));

  if (args.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const Body& b : bodies) {
      nlohmann::json files = {b.person.id + ".model.json", b.person.id + ".json"};
      if (!args.no_scan) files.push_back(b.person.id + ".scan.ply");
      nlohmann::json entry = {{"id", b.person.id},
                              {"sex", to_string(b.person.sex)},
                              {"arm_abduction_deg", b.abduction_deg},
                              {"max_abs_error_mm", b.max_error_mm},
                              {"worst", b.worst},
                              {"files", files}};
      if (!args.no_scan) entry["scan_points"] = b.scan_points;
      list.push_back(std::move(entry));
    }
    print_json({{"count", bodies.size()},
                {"seed", args.seed},
                {"sex", args.sex},
                {"out", args.out},
                {"scans", !args.no_scan},
                {"seconds", seconds},
                {"max_abs_error_mm", worst->max_error_mm},
                {"bodies", list}});
  }
}

}  // namespace

void register_synth(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* cmd = app.add_subcommand(
      "synth",
      "Draw synthetic people from the ANSUR II summary and write, per body, its feature model "
      "(<id>.model.json), its true measurements (<id>.json) and a simulated scan (<id>.scan.ply)");
  cmd->add_option("--count,-n", args->count, "Number of bodies")->required();
  cmd->add_option("--seed", args->seed, "Seed of every random choice (same seed, same files)")
      ->capture_default_str();
  cmd->add_option("--sex", args->sex, "female, male or both (alternating, female first)")
      ->check(CLI::IsMember({"female", "male", "both"}))
      ->capture_default_str();
  cmd->add_option("--out,-o", args->out, "Folder for the files (created when missing)")->required();
  cmd->add_option("--points", args->points, "Approximate body points per simulated scan")
      ->capture_default_str();
  cmd->add_flag("--no-scan", args->no_scan, "Skip the simulated scans");
  cmd->add_option("--jobs,-j", args->jobs, "Worker threads (default: one per hardware thread)");
  cmd->add_flag("--json", args->json, "Print a JSON summary on stdout");
  cmd->callback([args] { run_synth(*args); });
}

}  // namespace sartor::cli
