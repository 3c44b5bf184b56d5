#include "modeling/io/measurements_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;
using test::throws_with;
using test::write_file;
using json = nlohmann::json;

// Plausible-looking values with every digit used, one measurement left unmeasured.
Measurements fake_measurements() {
  const Catalogue& cat = builtin_catalogue();
  Measurements m;
  for (std::size_t i = 0; i < cat.size(); ++i)
    m.values.push_back(cat.measurements[i].unit == "deg" ? 3.25 : 100.0 + 23.456789 * double(i));
  m.values[cat.index("bust_girth")] = std::numeric_limits<double>::quiet_NaN();
  return m;
}

// Every written measurement with an alias comes back within `tol_mm`, NaN ones
// stay absent.
void expect_round_trip(const Measurements& m, const std::map<std::string, double>& back,
                       const std::function<std::string(const MeasurementSpec&)>& alias,
                       double tol_mm) {
  const Catalogue& cat = builtin_catalogue();
  int compared = 0;
  for (std::size_t i = 0; i < cat.size(); ++i) {
    const auto& s = cat.measurements[i];
    if (alias(s).empty() || !std::isfinite(m.values[i])) {
      EXPECT_FALSE(back.count(s.name)) << s.name;
      continue;
    }
    ASSERT_TRUE(back.count(s.name)) << s.name;
    EXPECT_NEAR(back.at(s.name), m.values[i], tol_mm) << s.name;
    ++compared;
  }
  EXPECT_GE(compared, 15);
}

TEST(MeasurementsIo, smis_round_trip_in_each_unit) {
  const fs::path dir = test::scratch_dir();
  const Measurements m = fake_measurements();
  for (const char* unit : {"mm", "cm", "inch"}) {
    const fs::path path = dir / (std::string("body_") + unit + ".smis");
    write_smis(path, m, {.unit = unit, .given_name = "Ann <\"A&B\">", .gender = "female"});
    expect_round_trip(m, read_smis(path), [](const MeasurementSpec& s) { return s.seamly2d; }, 0.006);
  }
}

TEST(MeasurementsIo, vit_round_trip) {
  const fs::path dir = test::scratch_dir();
  const Measurements m = fake_measurements();
  write_vit(dir / "body.vit", m, {.unit = "cm"});
  const auto back = read_vit(dir / "body.vit");
  expect_round_trip(m, back, [](const MeasurementSpec& s) { return s.seamly2d; }, 0.006);
  EXPECT_EQ(back, read_measurement_file(dir / "body.vit"));
}

TEST(MeasurementsIo, freesewing_round_trip) {
  const fs::path dir = test::scratch_dir();
  const Measurements m = fake_measurements();
  write_freesewing(dir / "body.json", m, {.given_name = "synth-1"});
  const auto back = read_freesewing(dir / "body.json");
  // FreeSewing's shoulderSlope is an angle; a length never goes there.
  auto alias = [](const MeasurementSpec& s) {
    return s.freesewing == "shoulderSlope" && s.unit != "deg" ? std::string() : s.freesewing;
  };
  expect_round_trip(m, back, alias, 0.006);
  const json doc = json::parse(std::ifstream(dir / "body.json"));
  EXPECT_EQ(doc["units"], "metric");
  EXPECT_EQ(doc["name"], "synth-1");
  EXPECT_EQ(doc["measies"]["waist"].get<double>(), std::round(m.values[builtin_catalogue().index("waist_girth")] * 100) / 100);
  EXPECT_EQ(back, read_measurement_file(dir / "body.json"));
}

TEST(MeasurementsIo, smis_document_structure) {
  const std::string xml = measurements_to_smis(fake_measurements(), {.unit = "cm"});
  for (const char* part : {"<smis>", "<version>0.3.4</version>", "<read-only>false</read-only>",
                           "<unit>cm</unit>", "<personal>", "<body-measurements>",
                           "<m name=\"waist_circ\" value=\"", "</smis>"})
    EXPECT_NE(xml.find(part), std::string::npos) << part;
  EXPECT_EQ(xml.find("\"bust_circ\""), std::string::npos);  // NaN is not written
  const std::string vit = measurements_to_vit(fake_measurements());
  EXPECT_NE(vit.find("<vit>"), std::string::npos);
  EXPECT_NE(vit.find("<unit>mm</unit>"), std::string::npos);
}

TEST(MeasurementsIo, reads_files_written_elsewhere) {
  // Comments, attribute order and quotes, entities, custom and unknown measurements,
  // Seamly2D's 0 for "not taken", and centimetres.
  const std::string text = R"(<?xml version='1.0' encoding='UTF-8'?>
<!-- made by hand -->
<vit>
  <version>0.3.3</version>
  <read-only>false</read-only>
  <notes>Fitting &amp; alterations</notes>
  <unit> cm </unit>
  <pm_system>998</pm_system>
  <personal><family-name/><given-name>B&#233;a</given-name></personal>
  <body-measurements>
    <m value="88.5" name="bust_circ" full_name="Bust"/>
    <m name='waist_circ' value='70'></m>
    <!-- <m name="hip_circ" value="1"/> -->
    <m name="hip_circ" value=" 96.25 "/>
    <m name="@my_own" value="bust_circ/2"/>
    <m name="hand_palm_length" value="10"/>
    <m name="neck_circ" value="0"/>
  </body-measurements>
</vit>
)";
  const auto got = parse_seamly_measurements(text, "hand.vit");
  ASSERT_EQ(got.size(), 3u);
  EXPECT_DOUBLE_EQ(got.at("bust_girth"), 885.0);
  EXPECT_DOUBLE_EQ(got.at("waist_girth"), 700.0);
  EXPECT_DOUBLE_EQ(got.at("hip_girth"), 962.5);
}

TEST(MeasurementsIo, seamly_reader_errors_name_file_and_problem) {
  auto doc = [](const std::string& root, const std::string& unit, const std::string& body) {
    return "<" + root + "><version>0.3.4</version>" + unit + body + "</" + root + ">";
  };
  const std::string mm = "<unit>mm</unit>";
  auto parse = [](const std::string& t) { return parse_seamly_measurements(t, "in.smis"); };
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse("<smis><unit>mm</unit>"); },
                                             {"in.smis", "not a valid XML file", "not closed"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse("just text"); }, {"in.smis", "XML"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { parse(doc("smms", mm, "<body-measurements/>")); }, {"in.smis", "multisize"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { parse(doc("pattern", mm, "<body-measurements/>")); }, {"in.smis", "<pattern>"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse(doc("smis", "", "<body-measurements/>")); },
                                             {"in.smis", "<unit>"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { parse(doc("smis", "<unit>yard</unit>", "<body-measurements/>")); },
      {"in.smis", "unknown <unit> 'yard'"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse(doc("smis", mm, "")); },
                                             {"in.smis", "<body-measurements>"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { parse(doc("smis", mm, "<body-measurements><m value=\"3\"/></body-measurements>")); },
      {"in.smis", "no name"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { parse(doc("smis", mm, "<body-measurements><m name=\"waist_circ\"/></body-measurements>")); },
      {"in.smis", "'waist_circ' has no value"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] {
        parse(doc("smis", mm,
                  "<body-measurements><m name=\"waist_circ\" value=\"hip_circ - 200\"/>"
                  "</body-measurements>"));
      },
      {"in.smis", "'waist_circ'", "hip_circ - 200", "not a number"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] {
        parse(doc("smis", mm,
                  "<body-measurements><m name=\"waist_circ\" value=\"700\"/>"
                  "<m name=\"waist_circ\" value=\"701\"/></body-measurements>"));
      },
      {"in.smis", "'waist_circ' is given twice"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] {
        parse(doc("smis", mm, "<body-measurements><m name=\"waist_circ\" value=\"-7\"/></body-measurements>"));
      },
      {"in.smis", "negative"}));
}

TEST(MeasurementsIo, file_readers_check_the_root_and_the_file) {
  const fs::path dir = test::scratch_dir();
  write_vit(dir / "a.vit", fake_measurements());
  fs::copy_file(dir / "a.vit", dir / "a.smis");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_smis(dir / "a.smis"); },
                                             {"a.smis", "<vit>", "<smis>"}));
  EXPECT_TRUE(throws_with<IoError>([&] { read_vit(dir / "none.vit"); }, {"none.vit"}));
  EXPECT_TRUE(throws_with<IoError>([&] { read_freesewing(dir / "none.json"); }, {"none.json"}));
  write_file(dir / "x.txt", "height 170");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_measurement_file(dir / "x.txt"); },
                                             {"x.txt", "not a measurement file"}));
}

TEST(MeasurementsIo, freesewing_reader_errors) {
  auto parse = [](const std::string& t) { return parse_freesewing_measurements(t, "fs.json"); };
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse("{\"measies\": "); }, {"fs.json", "JSON"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse("[1, 2]"); }, {"fs.json", "object"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse(R"({"measies": {"waist": "70cm"}})"); },
                                             {"fs.json", "'waist'", "70cm"}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { parse(R"({"measurements": {"chest": -1}})"); },
                                             {"fs.json", "'chest'"}));
  // Flat objects, unknown names and angles in degrees are fine.
  const auto got = parse(R"({"waist": 700.5, "hips": 900, "shoulderSlope": 13, "foo": "bar"})");
  ASSERT_EQ(got.size(), 1u);
  EXPECT_DOUBLE_EQ(got.at("waist_girth"), 700.5);
}

TEST(MeasurementsIo, measurements_json_has_values_units_landmarks_levels) {
  BodyMeasurement bm;
  bm.values = fake_measurements();
  bm.landmarks["cervicale"] = Vec3(1, 2, 1400);
  bm.levels["waist"] = 1043.25;
  const json doc = measurements_to_json(bm);
  const Catalogue& cat = builtin_catalogue();
  EXPECT_EQ(doc["catalogue_version"], cat.version);
  ASSERT_EQ(doc["measurements"].size(), cat.size());
  EXPECT_TRUE(doc["measurements"]["bust_girth"]["value"].is_null());
  EXPECT_EQ(doc["measurements"]["stature"]["unit"], "mm");
  EXPECT_EQ(doc["measurements"]["stature"]["value"].get<double>(), bm.values.values[0]);
  EXPECT_EQ(doc["landmarks"]["cervicale"], json::array({1.0, 2.0, 1400.0}));
  EXPECT_EQ(doc["levels"]["waist"].get<double>(), 1043.25);

  const auto values = measurement_values_from_json(doc, "m.json");
  EXPECT_EQ(values.size(), cat.size() - 1);
  for (const auto& [name, v] : values) EXPECT_EQ(v, bm.values[name]) << name;

  json bad = doc;
  bad["measurements"]["stature"]["unit"] = "cm";
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { measurement_values_from_json(bad, "m.json"); },
                                             {"m.json", "stature", "cm"}));
  bad = doc;
  bad["measurements"]["elbow_width"] = {{"value", 1.0}, {"unit", "mm"}};
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { measurement_values_from_json(bad, "m.json"); },
                                             {"m.json", "unknown measurement 'elbow_width'"}));
}

TEST(MeasurementsIo, writers_validate_options) {
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [] { measurements_to_smis(fake_measurements(), {.unit = "ft"}); }, {"unit", "ft"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [] { measurements_to_vit(fake_measurements(), {.gender = "x"}); }, {"gender"}));
  Measurements short_one;
  short_one.values = {1.0, 2.0};
  EXPECT_THROW(measurements_to_freesewing(short_one), InvalidInputError);
}

}  // namespace
}  // namespace sartor::modeling
