// `sartor train` and `sartor generate` end to end: exit codes, outputs, refusals.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "modeling/body/measure.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/model_io.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using test::quote;
using test::RunResult;
using test::sartor;

// Sixteen women synthesised (no scans) and a surrogate trained on them, once per process.
class SurrogateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    synth_ = new RunResult(sartor("synth --count 16 --seed 5 --sex female --no-scan -j 2 --out " +
                                  quote(*dir_ / "bodies")));
    train_ = new RunResult(sartor("train --from-models " + quote(*dir_ / "bodies") +
                                  " --folds 2 -j 2 --json -o " + quote(*dir_ / "s.json")));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete synth_;
    delete train_;
  }
  static fs::path* dir_;
  static RunResult *synth_, *train_;
};
fs::path* SurrogateCli::dir_ = nullptr;
RunResult* SurrogateCli::synth_ = nullptr;
RunResult* SurrogateCli::train_ = nullptr;

TEST_F(SurrogateCli, train_writes_a_surrogate_with_its_cv_report) {
  ASSERT_EQ(synth_->code, 0) << synth_->err;
  ASSERT_EQ(train_->code, 0) << train_->err;
  const json summary = json::parse(train_->out);
  ASSERT_EQ(summary["models"].size(), 1u);
  EXPECT_EQ(summary["models"][0]["sex"], "female");
  EXPECT_EQ(summary["models"][0]["bodies"], 16);
  EXPECT_EQ(summary["models"][0]["cv_report"]["folds"], 2);
  const json file = json::parse(test::slurp(*dir_ / "s.json"));
  EXPECT_EQ(file["format"], "sartor-surrogate");
  EXPECT_TRUE(file["models"]["female"]["cv_report"].contains("measurements"));
}

TEST_F(SurrogateCli, generate_from_flags_and_from_a_file) {
  ASSERT_EQ(train_->code, 0) << train_->err;
  // The tape measurements of a synthesised woman, as a Seamly2D file.
  fs::path body;
  for (const auto& e : fs::directory_iterator(*dir_ / "bodies"))
    if (e.path().string().ends_with(".model.json")) body = e.path();
  const auto truth = modeling::measure(modeling::read_model(body)).values;
  modeling::write_smis(*dir_ / "tape.smis", truth);

  const RunResult r = sartor("generate --surrogate " + quote(*dir_ / "s.json") + " --from " +
                             quote(*dir_ / "tape.smis") + " --json -o " + quote(*dir_ / "b.obj") +
                             " --model " + quote(*dir_ / "b.model.json") + " --measurements " +
                             quote(*dir_ / "b.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_LE(doc["max_input_error_mm"].get<double>(), 1.0);
  EXPECT_TRUE(doc["measurements"]["stature"]["given"].get<bool>());
  EXPECT_TRUE(doc["measurements"]["crotch_height"].contains("interval95"));
  EXPECT_TRUE(fs::exists(*dir_ / "b.obj"));
  const auto back = modeling::measure(modeling::read_model(*dir_ / "b.model.json")).values;
  EXPECT_NEAR(back["hip_girth"], truth["hip_girth"], 1.0);
  const json m = json::parse(test::slurp(*dir_ / "b.json"));
  EXPECT_TRUE(m["prediction_intervals_95"].contains("crotch_height"));

  // Flags, and a table on stdout.
  const RunResult t = sartor("generate --surrogate " + quote(*dir_ / "s.json") + " --sex female --stature " +
                             std::to_string(truth["stature"]) + " --hip-girth " +
                             std::to_string(truth["hip_girth"]));
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("hip_girth"), std::string::npos);
  EXPECT_NE(t.out.find("given"), std::string::npos);
}

TEST_F(SurrogateCli, generate_refuses_bad_input_and_writes_nothing) {
  ASSERT_EQ(train_->code, 0) << train_->err;
  const std::string s = "generate --surrogate " + quote(*dir_ / "s.json");
  const fs::path out = *dir_ / "refused.glb";
  RunResult r = sartor(s + " --stature 1650 --waist-girth 2100 --hip-girth 1000 -o " + quote(out));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("waist_girth"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  r = sartor(s + " --stature -1650 -o " + quote(out));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("stature"), std::string::npos) << r.err;
  r = sartor(s + " --stature 1650 -o " + quote(*dir_ / "body.xyz"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("body.xyz"), std::string::npos) << r.err;
  r = sartor(s + " --sex male --stature 1650");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no male surrogate"), std::string::npos) << r.err;
  EXPECT_EQ(sartor("generate --stature 1650").code, 2);  // no --surrogate
  EXPECT_EQ(sartor("train -o x.json").code, 1);          // no source of bodies
  r = sartor("generate --surrogate " + quote(*dir_ / "missing.json") + " --stature 1650");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.json"), std::string::npos);
}

}  // namespace
}  // namespace sartor
