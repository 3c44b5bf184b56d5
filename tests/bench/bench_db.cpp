// Database figures: the time of each query over a database (the median of `runs`
// runs after a warm-up, one thread, a fresh read-only connection as the CLI uses),
// the mesh bytes per body, and optionally a generated database of N people with
// every catalogue measurement (no meshes) to time the queries at scale.
//
//     build/tests/bench_db --db FILE [--runs 9]       # an existing database (e.g. populate)
//     build/tests/bench_db --fill 100000 [--runs 5]   # fill a temporary database first
//     build/tests/bench_db --fill 100000 --db FILE    # fill FILE (kept) first
//
// Each line gives the median wall time and the median CPU time of the process (on a
// machine shared with other jobs the wall time is the larger).
//
// The generated values are a Gaussian around the ANSUR-like means of the catalogue
// (their distribution does not matter to the timing, only the row counts).

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <random>
#include <unistd.h>
#include <string>
#include <vector>

#include "db/query.h"
#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/catalogue.h"

namespace {

namespace fs = std::filesystem;
using namespace sartor::db;

double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_ms() { return 1000.0 * double(std::clock()) / CLOCKS_PER_SEC; }

// Median wall and CPU milliseconds of `runs` calls after one warm-up call.
std::pair<double, double> median_ms(int runs, const std::function<void()>& f) {
  f();
  std::vector<double> wall, cpu;
  for (int r = 0; r < runs; ++r) {
    const double t0 = now_ms(), c0 = cpu_ms();
    f();
    wall.push_back(now_ms() - t0);
    cpu.push_back(cpu_ms() - c0);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

// n people with every catalogue value, in one transaction.
void fill(const fs::path& file, int n) {
  auto db = open_store(file, {.create = true});
  const auto& cat = sartor::modeling::builtin_catalogue();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0, 1);
  const double t0 = now_ms();
  Transaction tx(db);
  Statement s = db.prepare("INSERT INTO subjects(external_id, sex, age, source) VALUES (?, ?, ?, 'bench')");
  Statement m = db.prepare("INSERT INTO measurements(subject_id, name, value) VALUES (?, ?, ?)");
  // The matrix row as insert_body writes it.
  std::string cols = "subject_id, sex, age", marks = "?, ?, ?";
  for (const auto& spec : cat.measurements) {
    cols += ", " + spec.name;
    marks += ", ?";
  }
  Statement x = db.prepare(fmt::format("INSERT INTO measurement_matrix({}) VALUES ({})", cols, marks));
  for (int i = 0; i < n; ++i) {
    s.reset();
    s.bind(1, fmt::format("bench-{:07d}", i)).bind(2, i % 2 ? "male" : "female").bind(3, 18.0 + (i % 45));
    s.step();
    const std::int64_t id = db.last_insert_rowid();
    const double scale = 1 + 0.05 * g(rng) + (i % 2 ? 0.06 : 0);
    x.reset();
    x.bind(1, id).bind(2, i % 2 ? "male" : "female").bind(3, 18.0 + (i % 45));
    int col = 4;
    for (const auto& spec : cat.measurements) {
      // Rough magnitudes by kind; only the row count matters here.
      const double base = spec.kind == sartor::modeling::MeasurementKind::height ? 1000
                          : spec.kind == sartor::modeling::MeasurementKind::girth ? 800
                          : spec.kind == sartor::modeling::MeasurementKind::angle ? 5
                                                                                  : 400;
      const double v = spec.name == "stature" ? 1650 * scale
                       : spec.name == "waist_girth" ? 800 * scale * (1 + 0.1 * g(rng))
                       : spec.name == "bust_girth" ? 930 * scale * (1 + 0.05 * g(rng))
                       : spec.name == "hip_girth" ? 1000 * scale * (1 + 0.05 * g(rng))
                                                  : base * scale * (1 + 0.05 * g(rng));
      m.reset();
      m.bind(1, id).bind(2, spec.name).bind(3, v);
      m.step();
      x.bind(col++, v);
    }
    x.step();
  }
  tx.commit();
  db.exec("ANALYZE");
  fmt::print("filled {} people ({} measurement rows) in {:.1f} s\n", n, std::size_t(n) * cat.size(),
             (now_ms() - t0) / 1000);
}

}  // namespace

int main(int argc, char** argv) {
  std::string file;
  int fill_n = 0, runs = 9;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--db" && i + 1 < argc) file = argv[++i];
    else if (a == "--fill" && i + 1 < argc) fill_n = std::atoi(argv[++i]);
    else if (a == "--runs" && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else {
      fmt::print(stderr, "usage: bench_db --db FILE | --fill N [--runs R]\n");
      return 2;
    }
  }
  fs::path tmp;
  if (fill_n > 0) {
    if (file.empty()) {
      tmp = fs::temp_directory_path() / fmt::format("sartor-bench-db-{}", ::getpid());
      fs::create_directories(tmp);
      file = (tmp / "fill.sartor").string();
    }
    fill(file, fill_n);
  }
  if (file.empty()) {
    fmt::print(stderr, "usage: bench_db --db FILE | --fill N [--runs R]\n");
    return 2;
  }
  {
    auto db = open_store(file, {.read_only = true});
    const StoreSize size = store_size(db);
    fmt::print("{}: {} bodies, file {:.1f} MB", file, size.bodies, double(size.file_bytes) / 1e6);
    if (size.mesh_bytes > 0)
      fmt::print(", {} meshes of {:.1f} KB each on average ({:.1f} MB), template {:.1f} KB once", size.meshes,
                 double(size.mesh_bytes) / 1024 / double(size.meshes),
                 double(size.mesh_bytes) / 1e6, double(size.template_bytes) / 1024);
    fmt::print("\n");
  }
  const BodyFilter where{.where = "waist_girth > 800 and stature < 1700"};
  struct Q {
    std::string name;
    std::function<void(Database&)> run;
  };
  const std::vector<Q> queries = {
      {"stats stature", [](Database& db) { stats(db, {"stature"}); }},
      {"stats bust_girth --sex female --where 'waist_girth > 800 and stature < 1700'",
       [&](Database& db) { stats(db, {"bust_girth"}, {.sex = "female", .where = where.where}); }},
      {"stats stature bust_girth waist_girth hip_girth",
       [](Database& db) { stats(db, {"stature", "bust_girth", "waist_girth", "hip_girth"}); }},
      {"hist hip_girth --bin 20", [](Database& db) { histogram(db, "hip_girth", 20); }},
      {"crosstab bust_girth hip_girth --bins 40,40", [](Database& db) { crosstab(db, "bust_girth", "hip_girth", 40, 40); }},
      {"sizes --preset womens-dress",
       [](Database& db) { size_chart(db, size_chart_preset("womens-dress").first, {.sex = "female"}); }},
      {"nearest --bust-girth 920 --waist-girth 740 --hip-girth 1000 -k 5",
       [](Database& db) { nearest(db, {{"bust_girth", 920}, {"waist_girth", 740}, {"hip_girth", 1000}}, 5); }},
      {"sql \"SELECT sex, count(*), avg(stature) FROM measurements_wide GROUP BY sex\"",
       [](Database& db) { run_readonly_sql(db, "SELECT sex, count(*), avg(stature) FROM measurements_wide GROUP BY sex"); }},
  };
  fmt::print("{:>9}  {:>9}  {}\n", "wall ms", "cpu ms", "query (open + run, read-only; medians)");
  for (const auto& q : queries) {
    const auto [wall, cpu] = median_ms(runs, [&] {
      auto db = open_store(file, {.read_only = true});
      q.run(db);
    });
    fmt::print("{:9.2f}  {:9.2f}  {}\n", wall, cpu, q.name);
  }
  if (!tmp.empty()) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
  }
  return 0;
}
