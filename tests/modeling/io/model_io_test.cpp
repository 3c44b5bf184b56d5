#include "modeling/io/model_io.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <random>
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

// A valid model whose numbers use all 53 bits: random centres, radii, tensions and
// rotated orthonormal frames, and a few landmarks.
FeatureModel random_model(unsigned seed) {
  const Topology& topo = builtin_topology();
  FeatureModel m = empty_model(topo);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto& s : m.sections) {
    s.centre = Vec3(300 * u(rng), 300 * u(rng), 900 + 900 * u(rng));
    const Eigen::Quaterniond q(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized());
    const Eigen::Matrix3d r = q.toRotationMatrix();
    s.normal = r.col(2);
    s.reference = r.col(0);
    for (Eigen::Index k = 0; k < s.radii.size(); ++k) s.radii[k] = 60 + 50 * u(rng);
    s.tension = 0.3 * u(rng);
  }
  m.landmarks["cervicale"] = Vec3(u(rng), u(rng), 1400 + u(rng));
  m.landmarks["suprasternale"] = Vec3(100 * u(rng), 1e-300, -0.0);
  return m;
}

void expect_identical(const FeatureModel& a, const FeatureModel& b) {
  ASSERT_EQ(a.topology_version, b.topology_version);
  ASSERT_EQ(a.sections.size(), b.sections.size());
  for (std::size_t k = 0; k < a.sections.size(); ++k) {
    const auto& x = a.sections[k];
    const auto& y = b.sections[k];
    EXPECT_TRUE(x.centre == y.centre) << k;
    EXPECT_TRUE(x.normal == y.normal) << k;
    EXPECT_TRUE(x.reference == y.reference) << k;
    ASSERT_EQ(x.radii.size(), y.radii.size()) << k;
    EXPECT_TRUE(x.radii == y.radii) << k;
    EXPECT_EQ(x.tension, y.tension) << k;
  }
  ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
  for (const auto& [name, p] : a.landmarks) {
    ASSERT_TRUE(b.landmarks.count(name)) << name;
    EXPECT_TRUE(p == b.landmarks.at(name)) << name;
  }
}

// The JSON of a valid model, for editing into bad ones.
json good_doc() { return json::parse(model_to_json(random_model(3))); }

TEST(ModelIo, round_trip_is_exact) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const FeatureModel m = random_model(seed);
    const std::string text = model_to_json(m);
    const FeatureModel back = model_from_json(text, "mem.model.json");
    expect_identical(m, back);
    // And the text is stable: writing the read-back model gives the same bytes.
    EXPECT_EQ(model_to_json(back), text);
  }
}

TEST(ModelIo, document_names_topology_and_sections) {
  const json doc = good_doc();
  const Topology& topo = builtin_topology();
  EXPECT_EQ(doc["topology"]["name"], topo.name);
  EXPECT_EQ(doc["topology"]["version"], topo.version);
  ASSERT_EQ(doc["sections"].size(), topo.sections.size());
  for (const auto& spec : topo.sections) {
    ASSERT_TRUE(doc["sections"].contains(spec.name)) << spec.name;
    EXPECT_EQ(doc["sections"][spec.name]["radii"].size(),
              static_cast<std::size_t>(topo.parts[spec.part].key_points));
  }
  EXPECT_TRUE(doc["landmarks"].contains("cervicale"));
}

TEST(ModelIo, file_round_trip_and_atomic_write) {
  const fs::path dir = test::scratch_dir();
  const FeatureModel m = random_model(5);
  write_model(dir / "a.model.json", m);
  EXPECT_FALSE(fs::exists(dir / "a.model.json.tmp"));
  expect_identical(m, read_model(dir / "a.model.json"));
}

TEST(ModelIo, missing_or_unreadable_file_is_io_error) {
  const fs::path dir = test::scratch_dir();
  EXPECT_TRUE(throws_with<IoError>([&] { read_model(dir / "none.model.json"); }, {"none.model.json"}));
  EXPECT_TRUE(throws_with<IoError>([&] { read_model(dir); }, {"folder"}));
  EXPECT_TRUE(throws_with<IoError>(
      [&] { write_model(dir / "no" / "such" / "x.model.json", random_model(1)); }, {"x.model.json"}));
}

TEST(ModelIo, bad_file_content_names_the_file) {
  const fs::path dir = test::scratch_dir();
  write_file(dir / "bad.model.json", "{\"topology\": ");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_model(dir / "bad.model.json"); },
                                             {"bad.model.json", "not valid JSON"}));
}

TEST(ModelIo, rejects_other_topology_name_or_version) {
  json doc = good_doc();
  doc["topology"]["name"] = "other-body";
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "x.model.json"); },
                                             {"x.model.json", "'other-body'", builtin_topology().name}));
  doc = good_doc();
  doc["topology"]["version"] = builtin_topology().version + 1;
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { model_from_json(doc.dump(), "y.model.json"); },
      {"y.model.json", "version " + std::to_string(builtin_topology().version + 1)}));
  doc = good_doc();
  doc.erase("topology");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "z"); },
                                             {"z: ", "topology"}));
}

TEST(ModelIo, rejects_unknown_and_missing_sections) {
  const std::string first = builtin_topology().sections.front().name;
  json doc = good_doc();
  doc["sections"]["tail"] = doc["sections"][first];
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", "unknown section 'tail'"}));
  doc = good_doc();
  doc["sections"].erase(first);
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", "'" + first + "' is missing"}));
  doc = good_doc();
  doc.erase("sections");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", "sections"}));
}

TEST(ModelIo, rejects_malformed_section_fields) {
  const std::string name = builtin_topology().sections.front().name;
  json doc = good_doc();
  doc["sections"][name]["colour"] = 1;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "unknown field 'colour'"}));
  doc = good_doc();
  doc["sections"][name].erase("tension");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "tension"}));
  doc = good_doc();
  doc["sections"][name]["centre"] = json::array({1, 2});
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "centre"}));
  doc = good_doc();
  doc["sections"][name]["tension"] = "tight";
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "tension", "number"}));
}

TEST(ModelIo, rejects_wrong_radii_count) {
  const auto& spec = builtin_topology().sections.back();
  const int k = builtin_topology().parts[spec.part].key_points;
  json doc = good_doc();
  doc["sections"][spec.name]["radii"].push_back(50.0);
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { model_from_json(doc.dump(), "m.json"); },
      {"m.json", spec.name, std::to_string(k + 1) + " radii", "needs " + std::to_string(k)}));
}

TEST(ModelIo, rejects_non_finite_numbers) {
  const std::string name = builtin_topology().sections[2].name;
  json doc = good_doc();
  doc["sections"][name]["radii"][0] = nullptr;  // how a NaN comes out of a JSON writer
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "radii[0]", "null"}));
  // An overflowing literal parses to infinity.
  std::string text = good_doc().dump();
  const std::string key = "\"tension\":";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  const auto end = text.find_first_of(",}", at);
  text.replace(at + key.size(), end - at - key.size(), "1e999");
  EXPECT_THROW(model_from_json(text, "m.json"), InvalidInputError);
  doc = good_doc();
  doc["landmarks"]["cervicale"][1] = nullptr;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", "landmark 'cervicale'"}));
}

TEST(ModelIo, rejects_models_that_fail_validation) {
  const std::string name = builtin_topology().sections[1].name;
  json doc = good_doc();
  doc["sections"][name]["radii"][3] = -4.0;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "radius"}));
  doc = good_doc();
  doc["sections"][name]["normal"] = json::array({0.0, 0.0, 2.0});
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { model_from_json(doc.dump(), "m.json"); },
                                             {"m.json", name, "orthonormal"}));
}

TEST(ModelIo, refuses_to_write_an_invalid_model) {
  FeatureModel m = random_model(1);
  m.sections[0].radii[0] = std::nan("");
  EXPECT_THROW(model_to_json(m), InvalidInputError);
  m = random_model(1);
  m.topology_version += 1;
  EXPECT_THROW(model_to_json(m), InvalidInputError);
}

}  // namespace
}  // namespace sartor::modeling
