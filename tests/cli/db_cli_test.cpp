// The database commands end to end: populate, queries, sql, ingest and export from a
// database, through the built binary; exit codes, stdout and files read back.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "db/schema.h"
#include "db/store.h"
#include "modeling/body/template_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using test::quote;
using test::RunResult;
using test::sartor;

// One database of six synthesised people (--direct: no scans) for the suite.
class DbCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    populate_ = new RunResult(sartor("populate --count 6 --seed 3 --direct --jobs 2 --json --db " + db()));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete populate_;
  }
  static std::string db() { return quote(*dir_ / "bodies.sartor"); }
  static fs::path* dir_;
  static RunResult* populate_;
};
fs::path* DbCli::dir_ = nullptr;
RunResult* DbCli::populate_ = nullptr;

// Values of one measurement by external id, read with the sql command.
std::map<std::string, double> column(const std::string& db, const std::string& name, const std::string& where = "") {
  const RunResult r = sartor("sql --json --db " + db + " \"SELECT external_id, " + name +
                             " AS v FROM measurements_wide" + (where.empty() ? "" : " WHERE " + where) + "\"");
  EXPECT_EQ(r.code, 0) << r.err;
  std::map<std::string, double> out;
  const json doc = json::parse(r.out);  // kept: a range-for over a temporary's member dangles
  for (const auto& row : doc["rows"]) out[row["external_id"].get<std::string>()] = row["v"].get<double>();
  return out;
}

TEST_F(DbCli, populate_stores_and_a_rerun_skips) {
  ASSERT_EQ(populate_->code, 0) << populate_->err;
  const json s = json::parse(populate_->out);
  EXPECT_EQ(s["stored"], 6);
  EXPECT_EQ(s["failed"], 0);
  EXPECT_LE(s["mesh_bytes_per_body"].get<double>(), 25 * 1024.0);
  const RunResult again = sartor("populate --count 6 --seed 3 --direct --json --db " + db());
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["skipped"], 6);
  EXPECT_EQ(json::parse(again.out)["database_bodies"], 6);
}

TEST_F(DbCli, stats_match_the_stored_values) {
  ASSERT_EQ(populate_->code, 0);
  const auto v = column(db(), "bust_girth", "sex = 'female'");
  ASSERT_EQ(v.size(), 3u);
  double mean = 0, mn = 1e9, mx = -1e9;
  for (const auto& [id, x] : v) {
    mean += x / 3;
    mn = std::min(mn, x);
    mx = std::max(mx, x);
  }
  const RunResult r = sartor("stats bust_girth --sex female --percentiles 50 --json --db " + db());
  ASSERT_EQ(r.code, 0) << r.err;
  const json st = json::parse(r.out)["stats"][0];
  EXPECT_EQ(st["n"], 3);
  EXPECT_NEAR(st["mean"].get<double>(), mean, 1e-6);
  EXPECT_NEAR(st["min"].get<double>(), mn, 1e-9);
  EXPECT_NEAR(st["max"].get<double>(), mx, 1e-9);
  const RunResult csv = sartor("stats bust_girth stature --csv --db " + db());
  ASSERT_EQ(csv.code, 0);
  EXPECT_EQ(csv.out.substr(0, csv.out.find('\n')), "name,n,mean,sd,min,p1,p5,p10,p25,p50,p75,p90,p95,p99,max");
}

TEST_F(DbCli, hist_crosstab_sizes_nearest_and_their_plots) {
  ASSERT_EQ(populate_->code, 0);
  const auto hips = column(db(), "hip_girth");
  const RunResult h = sartor("hist hip_girth --bin 50 --json --db " + db() + " --svg " + quote(*dir_ / "h.svg"));
  ASSERT_EQ(h.code, 0) << h.err;
  std::size_t total = 0;
  const json hist = json::parse(h.out);
  for (const auto& b : hist["bins"]) {
    std::size_t want = 0;
    for (const auto& [id, x] : hips) want += x >= b["lo"].get<double>() && x < b["hi"].get<double>();
    EXPECT_EQ(b["count"].get<std::size_t>(), want);
    total += b["count"].get<std::size_t>();
  }
  EXPECT_EQ(total, hips.size());
  EXPECT_NE(test::slurp(*dir_ / "h.svg").find("<svg"), std::string::npos);

  const RunResult c = sartor("crosstab bust_girth hip_girth --bins 40,40 --json --db " + db() + " --svg " +
                             quote(*dir_ / "c.svg"));
  ASSERT_EQ(c.code, 0) << c.err;
  int cells = 0;
  const json table = json::parse(c.out);
  for (const auto& row : table["counts"])
    for (const auto& x : row) cells += x.get<int>();
  EXPECT_EQ(cells, 6);

  const fs::path reps = *dir_ / "reps";
  const RunResult s = sartor("sizes --primary bust_girth:40 --secondary hip_girth:40 --cover 1 --json --db " + db() +
                             " --export-representatives " + quote(reps) + " --svg " + quote(*dir_ / "s.svg"));
  ASSERT_EQ(s.code, 0) << s.err;
  const json chart = json::parse(s.out);
  EXPECT_EQ(chart["n"], 6);
  EXPECT_DOUBLE_EQ(chart["covered_share"].get<double>(), 1.0);
  for (const auto& size : chart["sizes"]) {
    ASSERT_TRUE(size.contains("representative")) << size.dump();
    const modeling::TriMesh m = modeling::read_mesh(size["representative"].get<std::string>());
    EXPECT_EQ(m.faces.rows(), modeling::BodyTemplate::builtin().faces().rows());
  }
  EXPECT_TRUE(fs::exists(*dir_ / "s.svg"));

  const RunResult n = sartor("nearest --bust-girth 920 --waist-girth 740 -k 2 --json --db " + db());
  ASSERT_EQ(n.code, 0) << n.err;
  const json nb = json::parse(n.out)["neighbours"];
  ASSERT_EQ(nb.size(), 2u);
  EXPECT_LE(nb[0]["distance"].get<double>(), nb[1]["distance"].get<double>());
}

TEST_F(DbCli, refuses_bad_input_with_exit_codes) {
  ASSERT_EQ(populate_->code, 0);
  RunResult r = sartor("stats stature --where 'waist > 800' --db " + db());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("'waist'"), std::string::npos) << r.err;
  r = sartor("stats no_such_name --db " + db());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no_such_name"), std::string::npos) << r.err;
  r = sartor("stats stature --db " + quote(*dir_ / "absent.sartor"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("absent.sartor"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(*dir_ / "absent.sartor"));
  EXPECT_EQ(sartor("stats stature").code, 2);              // no --db
  EXPECT_EQ(sartor("hist stature --bin -3 --db " + db()).code, 2);
  EXPECT_EQ(sartor("sizes --preset kids --db " + db()).code, 2);
  r = sartor("sizes --primary bust:40 --db " + db());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bust"), std::string::npos);
  r = sartor("nearest -k 3 --db " + db());
  EXPECT_EQ(r.code, 1);
  for (const char* bad : {"DELETE FROM subjects", "ATTACH DATABASE 'x.db' AS x", "PRAGMA journal_mode = DELETE",
                          "SELECT load_extension('x')"}) {
    r = sartor(std::string("sql \"") + bad + "\" --db " + db());
    EXPECT_EQ(r.code, 1) << bad;
  }
  EXPECT_EQ(column(db(), "stature").size(), 6u);  // nothing was deleted
  r = sartor("export nobody --db " + db() + " -o " + quote(*dir_ / "x.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nobody"), std::string::npos);
  EXPECT_FALSE(fs::exists(*dir_ / "x.json"));
}

TEST_F(DbCli, export_from_the_database_reads_back) {
  ASSERT_EQ(populate_->code, 0);
  auto database = db::open_store(*dir_ / "bodies.sartor", {.read_only = true});
  const std::string id = "synth-female-3-000001";
  const db::StoredBody body = db::load_body(database, db::resolve_subject(database, id));
  const auto& cat = modeling::builtin_catalogue();
  const fs::path out = *dir_ / "export";
  fs::create_directories(out);
  for (const char* f : {"glb", "obj", "stl", "ply"}) {
    const fs::path file = out / (std::string("b.") + f);
    const RunResult r = sartor(std::string("export ") + id + " --db " + db() + " --format " + f + " -o " + quote(file));
    ASSERT_EQ(r.code, 0) << f << r.err;
    const modeling::TriMesh m = modeling::read_mesh(file);
    EXPECT_EQ(m.faces.rows(), body.mesh.faces.rows()) << f;
    if (std::string(f) == "obj" || std::string(f) == "ply") {
      // Vertex order is kept: the stored positions come back vertex by vertex.
      ASSERT_EQ(m.vertices.rows(), body.mesh.vertices.rows());
      EXPECT_LT((m.vertices - body.mesh.vertices).cwiseAbs().maxCoeff(), 1e-3) << f;
    } else {
      // GLB and STL may reorder or merge: compare the bounding box.
      const Eigen::RowVector3d lo = body.mesh.vertices.colwise().minCoeff(), hi = body.mesh.vertices.colwise().maxCoeff();
      EXPECT_LT((m.vertices.colwise().minCoeff() - lo).cwiseAbs().maxCoeff(), 0.6) << f;
      EXPECT_LT((m.vertices.colwise().maxCoeff() - hi).cwiseAbs().maxCoeff(), 0.6) << f;
    }
  }
  auto same = [&](const std::map<std::string, double>& got, const char* f, double tol) {
    ASSERT_GE(got.size(), 5u) << f;
    for (const auto& [name, v] : got) EXPECT_NEAR(v, body.measurements[name], tol) << f << " " << name;
  };
  for (const char* f : {"json", "smis", "vit", "freesewing", "csv"}) {
    const fs::path file = out / (std::string("m.") + f);
    const RunResult r = sartor(std::string("export ") + id + " --db " + db() + " --format " + f + " -o " + quote(file));
    ASSERT_EQ(r.code, 0) << f << r.err;
    const std::string fmt(f);
    if (fmt == "json") same(modeling::measurement_values_from_json(json::parse(test::slurp(file)), "m.json"), f, 1e-6);
    else if (fmt == "smis") same(modeling::read_smis(file), f, 0.01);
    else if (fmt == "vit") same(modeling::read_vit(file), f, 0.01);
    else if (fmt == "freesewing") same(modeling::read_freesewing(file), f, 0.01);
    else {
      std::istringstream in(test::slurp(file));
      std::string line;
      std::getline(in, line);
      EXPECT_EQ(line, "name,value,unit");
      std::map<std::string, double> got;
      while (std::getline(in, line)) {
        const auto a = line.find(','), b = line.rfind(',');
        if (b > a + 1) got[line.substr(0, a)] = std::stod(line.substr(a + 1, b - a - 1));
      }
      EXPECT_EQ(got.size(), cat.size());
      same(got, f, 0.006);
    }
  }
}

TEST_F(DbCli, populate_scan_path_exits_one_exactly_when_it_stores_fewer_than_asked) {
  // The scan path runs process_scan on a simulated scan held in memory; 15,000
  // points are fewer than the pipeline takes (20,000), so every body is
  // refused, and replaced from the reserve (4 per sex) until it runs out. The
  // exit code, the summary and the scans table must agree.
  const fs::path file = *dir_ / "scanned.sartor";
  const RunResult r = sartor("populate --count 2 --points 15000 --seed 5 --jobs 2 --json --db " + quote(file));
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  const json s = json::parse(r.out);
  const int stored = s["stored"].get<int>(), failed = s["failed"].get<int>(), replaced = s["replaced"].get<int>();
  EXPECT_EQ(stored + failed, 2 + replaced);
  EXPECT_EQ(r.code == 1, stored < 2);
  EXPECT_EQ(failed, 10);
  EXPECT_EQ(replaced, 8);
  if (r.code == 1) {
    EXPECT_NE(r.err.find("reserve ran out"), std::string::npos) << r.err;
  }
  const RunResult q = sartor("sql \"SELECT status, point_count, error FROM scans\" --json --db " + quote(file));
  ASSERT_EQ(q.code, 0) << q.err;
  const json rows = json::parse(q.out)["rows"];
  ASSERT_EQ(rows.size(), std::size_t(stored + failed));
  for (const auto& row : rows) {
    EXPECT_GE(row["point_count"].get<int>(), 10000);
    if (row["status"] == "failed") {
      EXPECT_FALSE(row["error"].get<std::string>().empty());
    }
  }
}

TEST_F(DbCli, ingest_records_failures_and_exits_one) {
  const fs::path scans = *dir_ / "scans";
  fs::create_directories(scans);
  modeling::Points p(300, 3);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 500);
  for (int i = 0; i < p.rows(); ++i) p.row(i) << u(rng), u(rng), u(rng);
  modeling::write_points_ply(scans / "cube.ply", p);
  test::write_file(scans / "junk.ply", "ply\nthis is not a ply header\n");
  const fs::path file = *dir_ / "ingest.sartor";
  RunResult r = sartor("ingest " + quote(scans) + " --db " + quote(file) + " --json --sex female");
  EXPECT_EQ(r.code, 1) << r.err;
  json s = json::parse(r.out);
  EXPECT_EQ(s["failed"], 2);
  EXPECT_EQ(s["stored"], 0);
  for (const auto& f : s["failures"]) EXPECT_TRUE(f["recorded"].get<bool>()) << f.dump();
  r = sartor("sql \"SELECT file_name, status, error FROM scans ORDER BY file_name\" --json --db " + quote(file));
  ASSERT_EQ(r.code, 0) << r.err;
  const json rows = json::parse(r.out)["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["file_name"], "cube.ply");
  EXPECT_EQ(rows[0]["status"], "failed");
  EXPECT_NE(rows[0]["error"].get<std::string>().find("cube.ply"), std::string::npos);
  // A second run retries them and still fails; nothing is duplicated.
  r = sartor("ingest " + quote(scans) + " --db " + quote(file) + " --json");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(column(quote(file), "stature").size(), 0u);
  EXPECT_EQ(sartor("ingest " + quote(*dir_ / "nothing-here") + " --db " + quote(file)).code, 1);
  EXPECT_EQ(sartor("ingest " + quote(scans)).code, 2);  // no --db
}

}  // namespace
}  // namespace sartor
