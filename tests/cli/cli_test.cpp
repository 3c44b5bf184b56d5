// The sartor program end to end: run the built binary and check exit codes,
// stdout and the files it writes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "modeling/io/read_scan.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace sartor::modeling;

using test::quote;
using test::RunResult;
using test::sartor;

using test::slurp;

json read_json(const fs::path& path) { return json::parse(slurp(path)); }

// Two bodies synthesised once for the whole suite (fast: no scans).
class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    synth_ = new RunResult(sartor("synth --count 2 --seed 11 --sex both --no-scan --json --out " +
                            quote(*dir_ / "bodies")));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete synth_;
  }
  static fs::path bodies() { return *dir_ / "bodies"; }
  // The first synthesised model file.
  static fs::path first_model() {
    const json summary = json::parse(synth_->out);
    return bodies() / (summary["bodies"][0]["id"].get<std::string>() + ".model.json");
  }

  static fs::path* dir_;
  static RunResult* synth_;
};
fs::path* Cli::dir_ = nullptr;
RunResult* Cli::synth_ = nullptr;

TEST_F(Cli, help_exits_zero) {
  const RunResult r = sartor("--help");
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* sub : {"catalogue", "synth", "scan-sim", "export"})
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
  EXPECT_EQ(sartor("export --help").code, 0);
}

TEST_F(Cli, version_prints_the_version) {
  const RunResult r = sartor("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find(std::string("sartor ") + "0."), std::string::npos) << r.out;
}

TEST_F(Cli, usage_errors_exit_two) {
  EXPECT_EQ(sartor("catalogue --no-such-flag").code, 2);
  EXPECT_EQ(sartor("--no-such-flag").code, 2);
  EXPECT_EQ(sartor("").code, 2);
  EXPECT_EQ(sartor("catalogue --kind colour").code, 2);
  EXPECT_EQ(sartor("synth --count 2").code, 2);  // no --out
}

TEST_F(Cli, catalogue_json_lists_the_catalogue) {
  const RunResult r = sartor("catalogue --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  ASSERT_GE(doc["measurements"].size(), 40u);
  EXPECT_EQ(doc["measurements"].size(), builtin_catalogue().size());
  const json& first = doc["measurements"][0];
  for (const char* key : {"name", "kind", "unit", "ansur", "ansur_counterpart", "seamly2d",
                          "freesewing", "iso_allowance_mm"})
    EXPECT_TRUE(first.contains(key)) << key;

  const RunResult girths = sartor("catalogue --json --kind girth");
  ASSERT_EQ(girths.code, 0);
  // The document is named: a range-for over a member of a temporary reads freed
  // memory (AddressSanitizer: heap-use-after-free).
  const json girth_doc = json::parse(girths.out);
  for (const auto& m : girth_doc["measurements"]) EXPECT_EQ(m["kind"], "girth");

  const RunResult table = sartor("catalogue");
  ASSERT_EQ(table.code, 0);
  EXPECT_NE(table.out.find("bust_girth"), std::string::npos);
  EXPECT_NE(table.out.find("bust_circ"), std::string::npos);
}

TEST_F(Cli, synth_writes_models_whose_measurements_match) {
  ASSERT_EQ(synth_->code, 0) << synth_->err;
  const json summary = json::parse(synth_->out);
  ASSERT_EQ(summary["count"], 2);
  ASSERT_EQ(summary["bodies"].size(), 2u);
  EXPECT_EQ(summary["bodies"][0]["sex"], "female");
  EXPECT_EQ(summary["bodies"][1]["sex"], "male");
  for (const auto& b : summary["bodies"]) {
    const std::string id = b["id"];
    ASSERT_TRUE(fs::exists(bodies() / (id + ".model.json"))) << id;
    ASSERT_TRUE(fs::exists(bodies() / (id + ".json"))) << id;
    EXPECT_FALSE(fs::exists(bodies() / (id + ".scan.ply"))) << id;

    const json truth = read_json(bodies() / (id + ".json"));
    EXPECT_EQ(truth["id"], id);
    EXPECT_TRUE(truth["ansur"].contains("stature"));
    EXPECT_TRUE(truth["synthesis"].contains("max_abs_error_mm"));
    const double abduction = truth["arm_abduction_deg"];
    EXPECT_GE(abduction, 15);
    EXPECT_LE(abduction, 45);

    const BodyMeasurement again = measure(read_model(bodies() / (id + ".model.json")));
    const auto written = measurement_values_from_json(truth, id);
    const Catalogue& cat = builtin_catalogue();
    int compared = 0;
    for (std::size_t i = 0; i < cat.size(); ++i) {
      const std::string& name = cat.measurements[i].name;
      const double v = again.values.values[i];
      if (!std::isfinite(v)) {
        EXPECT_FALSE(written.count(name)) << name;
        continue;
      }
      ASSERT_TRUE(written.count(name)) << id << " " << name;
      EXPECT_NEAR(written.at(name), v, 1e-9 * std::max(1.0, std::abs(v))) << id << " " << name;
      ++compared;
    }
    EXPECT_GE(compared, 40);
  }
}

TEST_F(Cli, synth_is_deterministic_whatever_the_thread_count) {
  ASSERT_EQ(synth_->code, 0) << synth_->err;
  const fs::path other = *dir_ / "bodies-1job";
  const RunResult r = sartor("synth --count 2 --seed 11 --sex both --no-scan --jobs 1 --out " + quote(other));
  ASSERT_EQ(r.code, 0) << r.err;
  const json summary = json::parse(synth_->out);  // named: see catalogue_json_lists_the_catalogue
  for (const auto& b : summary["bodies"]) {
    const std::string id = b["id"];
    EXPECT_EQ(slurp(other / (id + ".model.json")), slurp(bodies() / (id + ".model.json"))) << id;
    EXPECT_EQ(slurp(other / (id + ".json")), slurp(bodies() / (id + ".json"))) << id;
  }
}

TEST_F(Cli, synth_with_scan_records_the_pose) {
  const fs::path out = *dir_ / "scanned";
  const RunResult r = sartor("synth --count 1 --seed 3 --sex male --points 20000 --out " + quote(out));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string id = "synth-male-3-000000";
  const json truth = read_json(out / (id + ".json"));
  ASSERT_TRUE(truth.contains("scan"));
  EXPECT_TRUE(truth["scan"].contains("yaw_deg"));
  EXPECT_EQ(truth["scan"]["offset_mm"].size(), 3u);
  const ScanData scan = read_scan(out / (id + ".scan.ply"));
  EXPECT_EQ(static_cast<long long>(scan.points.rows()), truth["scan"]["points"].get<long long>());
}

TEST_F(Cli, scan_sim_of_a_model_writes_a_readable_scan) {
  ASSERT_EQ(synth_->code, 0) << synth_->err;
  const fs::path ply = *dir_ / "sim" / "model_scan.ply";
  fs::create_directories(ply.parent_path());
  const RunResult r = sartor("scan-sim " + quote(first_model()) + " -o " + quote(ply) +
                       " --points 20000 --seed 5 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const ScanData scan = read_scan(ply);
  const json sidecar = read_json(*dir_ / "sim" / "model_scan.json");
  EXPECT_EQ(json::parse(r.out), sidecar);
  EXPECT_EQ(static_cast<long long>(scan.points.rows()), sidecar["points"].get<long long>());
  EXPECT_GT(sidecar["body_points"].get<double>(), 10000);
  EXPECT_TRUE(sidecar.contains("yaw_deg"));
  EXPECT_TRUE(sidecar["true_measurements"]["measurements"].contains("bust_girth"));
}

TEST_F(Cli, scan_sim_of_a_foreign_mesh) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const fs::path obj = data / "makehuman" / "mh_dev00_female.obj";
  if (!fs::exists(obj)) GTEST_SKIP() << obj << " is absent";
  const fs::path ply = *dir_ / "mh_scan.ply";
  const RunResult r = sartor("scan-sim " + quote(obj) + " -o " + quote(ply) +
                       " --points 20000 --no-random-pose --floor --noise 0.5");
  ASSERT_EQ(r.code, 0) << r.err;
  const ScanData scan = read_scan(ply);
  const json sidecar = read_json(*dir_ / "mh_scan.json");
  EXPECT_EQ(static_cast<long long>(scan.points.rows()), sidecar["points"].get<long long>());
  EXPECT_GT(sidecar["floor_points"].get<double>(), 0);
  EXPECT_EQ(sidecar["yaw_deg"].get<double>(), 0.0);
  EXPECT_EQ(sidecar["frame"]["units"], "mm");
  EXPECT_FALSE(sidecar.contains("true_measurements"));
}

TEST_F(Cli, export_writes_every_format) {
  ASSERT_EQ(synth_->code, 0) << synth_->err;
  const fs::path model = first_model();
  const BodyMeasurement truth = measure(read_model(model));
  const fs::path out = *dir_ / "export";
  fs::create_directories(out);
  auto exp = [&](const std::string& format, const std::string& file) {
    const RunResult r = sartor("export " + quote(model) + " --format " + format + " -o " + quote(out / file));
    EXPECT_EQ(r.code, 0) << format << ": " << r.err;
    return out / file;
  };
  for (const char* f : {"glb", "obj", "ply", "stl"}) {
    const TriMesh mesh = read_mesh(exp(f, std::string("body.") + f));
    EXPECT_GT(mesh.vertices.rows(), 1000) << f;
    EXPECT_GT(mesh.faces.rows(), 2000) << f;
  }
  const json j = read_json(exp("json", "m.json"));
  EXPECT_EQ(j["measurements"].size(), builtin_catalogue().size());
  EXPECT_EQ(measurement_values_from_json(j, "m.json").count("stature"), 1u);

  std::istringstream csv(slurp(exp("csv", "m.csv")));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "name,value,unit");
  std::size_t rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, builtin_catalogue().size());

  auto check_values = [&](const std::map<std::string, double>& got, const char* what) {
    EXPECT_GE(got.size(), 15u) << what;
    for (const auto& [name, v] : got) EXPECT_NEAR(v, truth.values[name], 0.011) << what << " " << name;
  };
  check_values(read_smis(exp("smis", "m.smis")), "smis");
  check_values(read_vit(exp("vit", "m.vit")), "vit");
  check_values(read_freesewing(exp("freesewing", "m.freesewing.json")), "freesewing");

  // The format follows the extension when --format is left out.
  const RunResult inferred = sartor("export " + quote(model) + " -o " + quote(out / "again.obj"));
  EXPECT_EQ(inferred.code, 0) << inferred.err;
  EXPECT_TRUE(fs::exists(out / "again.obj"));
  // CSV to stdout.
  const RunResult to_stdout = sartor("export " + quote(model) + " --format csv -o -");
  EXPECT_EQ(to_stdout.code, 0) << to_stdout.err;
  EXPECT_EQ(to_stdout.out.rfind("name,value,unit\n", 0), 0u);
}

TEST_F(Cli, bad_model_file_exits_one_naming_the_file) {
  const fs::path bad = *dir_ / "broken.model.json";
  std::ofstream(bad) << "{\"topology\": {\"name\": \"sartor-body\", ";
  RunResult r = sartor("export " + quote(bad) + " --format obj -o " + quote(*dir_ / "x.obj"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("broken.model.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(*dir_ / "x.obj"));

  const fs::path other = *dir_ / "other.model.json";
  std::ofstream(other) << R"({"topology": {"name": "another-body", "version": 9}, "sections": {}})";
  r = sartor("scan-sim " + quote(other) + " -o " + quote(*dir_ / "y.ply"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("other.model.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("another-body"), std::string::npos) << r.err;

  r = sartor("export " + quote(*dir_ / "missing.model.json") + " -o " + quote(*dir_ / "z.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.model.json"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace sartor
