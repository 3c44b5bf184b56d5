// sartor garment end to end: exit codes, stdout, and the files it writes.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "modeling/io/model_io.h"
#include "tests/helpers.h"
#include "tests/modeling/garment/garment_fixture.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;

using test::RunResult;
// `sartor garment ARGS`.
RunResult garment(const std::string& args) { return test::sartor("garment " + args); }
using test::quote;

TEST(GarmentCli, writes_the_garment_and_prints_json) {
  const fs::path dir = test::scratch_dir();
  modeling::write_model(dir / "body.model.json", test::garment_test_body());
  const RunResult r = garment("--model " + quote(dir / "body.model.json") +
                              " --type skirt --ease waist=40,hip=80 --json -o " + quote(dir / "out"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["type"], "skirt");
  EXPECT_EQ(doc["body"], "body");
  for (const auto& c : doc["girths"]) {
    EXPECT_DOUBLE_EQ(c["ease"].get<double>(), c["level"] == "waist" ? 40.0 : 80.0);
    EXPECT_NEAR(c["garment"].get<double>(), c["body"].get<double>() + c["ease"].get<double>(), 2.0);
  }
  for (const char* f : {"garment.glb", "garment.obj", "pattern.dxf", "preview.svg",
                        "skirt_front.svg", "skirt_back.svg"})
    EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
}

TEST(GarmentCli, bad_input_exits_1_and_names_the_problem_writing_nothing) {
  const fs::path dir = test::scratch_dir();
  RunResult r = garment("--model " + quote(dir / "missing.model.json") + " -o " + quote(dir / "out"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.model.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  test::write_file(dir / "bad.model.json", "{\"not\": \"a model\"}");
  r = garment("--model " + quote(dir / "bad.model.json") + " -o " + quote(dir / "out"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bad.model.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  modeling::write_model(dir / "body.model.json", test::garment_test_body());
  r = garment("--model " + quote(dir / "body.model.json") + " --ease bust=lots -o " + quote(dir / "out"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--ease"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(GarmentCli, usage_errors_exit_2) {
  EXPECT_EQ(garment("--type coat --model x -o y").code, 2);
  EXPECT_EQ(garment("--type skirt").code, 2);
}

}  // namespace
}  // namespace sartor
