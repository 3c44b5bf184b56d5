#include "modeling/body/measure.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "tests/helpers.h"
#include "tests/modeling/body/fifty_bodies.h"

namespace sartor::modeling {
namespace {

double ramanujan_perimeter(double a, double b) {
  const double h = std::pow((a - b) / (a + b), 2);
  return M_PI * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
}

// Half-depth a (along x, the body's front) and half-breadth b (along y), mm.
struct Ellipse {
  double a, b;
};

// A synthesised body whose torso sections are replaced by exact ellipses: each
// section horizontal at its own height, centred on the z axis, key points on the
// ellipse, Catmull-Rom tension. The limbs stay as synthesised.
FeatureModel elliptic_torso(const std::map<std::string, Ellipse>& shape) {
  FeatureModel m = test::synthesize_case(test::fifty_body_cases()[0]).model;
  const Topology& t = builtin_topology();
  const auto& torso = t.parts[0];
  for (int i = 0; i < torso.section_count; ++i) {
    const int g = torso.first_section + i;
    const auto it = shape.find(t.sections[g].name);
    SARTOR_ASSERT(it != shape.end(), "no ellipse for " + t.sections[g].name);
    const auto [a, b] = it->second;
    Section& s = m.sections[g];
    s.centre = Vec3(0, 0, s.centre.z());
    s.normal = Vec3::UnitZ();
    s.reference = Vec3::UnitX();
    s.tension = 0;
    const int K = int(s.radii.size());
    for (int k = 0; k < K; ++k) {
      const double th = 2 * M_PI * k / K;
      s.radii[k] = a * b / std::hypot(b * std::cos(th), a * std::sin(th));
    }
  }
  validate_model(t, m);
  return m;
}

// A torso profile of nested ellipses: the hip is the widest section below the
// waist, the waist the narrowest between hip and bust, the bust the widest near
// the armpits (each contains its neighbours, so the extremal girth searches land
// on those sections).
const std::map<std::string, Ellipse> kProfile = {
    {"crotch", {150, 170}},        {"hip", {160, 185}},       {"omphalion", {140, 160}},
    {"waist", {128, 148}},         {"underbust", {138, 155}}, {"bust", {155, 172}},
    {"armpit", {150, 166}},        {"across", {140, 162}},    {"acromion", {128, 168}},
    {"shoulder_slope", {95, 125}}, {"neck_base", {58, 62}}};

double z_of(const FeatureModel& m, const std::string& section) {
  return m.sections[builtin_topology().section(section)].centre.z();
}

TEST(Measure, girths_of_elliptic_sections_match_the_ellipse_perimeter) {
  const FeatureModel m = elliptic_torso(kProfile);
  const Measurements v = measure(m).values;
  auto expect_perimeter = [&](const char* measurement, const char* section) {
    const auto [a, b] = kProfile.at(section);
    const double want = ramanujan_perimeter(a, b);
    EXPECT_NEAR(v[measurement], want, 0.005 * want) << measurement << " at the " << section;
  };
  // Girths taken at a section's own level, and the extremal ones.
  expect_perimeter("chest_girth", "armpit");
  expect_perimeter("underbust_girth", "underbust");
  expect_perimeter("omphalion_waist_girth", "omphalion");
  expect_perimeter("neck_base_girth", "neck_base");
  expect_perimeter("bust_girth", "bust");
  expect_perimeter("waist_girth", "waist");
  expect_perimeter("hip_girth", "hip");
  // Breadths and depths: the key points at 0, 90, 180 and 270 degrees lie on the
  // ring, so the extents are the ellipse's axes.
  const auto bust = kProfile.at("bust"), omph = kProfile.at("omphalion"), hip = kProfile.at("hip");
  EXPECT_NEAR(v["bust_breadth"], 2 * bust.b, 1e-6);
  EXPECT_NEAR(v["bust_depth"], 2 * bust.a, 1e-6);
  EXPECT_NEAR(v["waist_breadth"], 2 * omph.b, 1e-6);
  EXPECT_NEAR(v["waist_depth"], 2 * omph.a, 1e-6);
  EXPECT_NEAR(v["hip_breadth"], 2 * hip.b, 1e-6);
  EXPECT_NEAR(v["hip_depth"], 2 * hip.a, 1e-6);
}

TEST(Measure, a_uniform_elliptic_torso_has_one_girth_everywhere) {
  for (const Ellipse e : {Ellipse{150, 150}, Ellipse{130, 170}, Ellipse{110, 175}}) {
    std::map<std::string, Ellipse> shape;
    for (const auto& [name, unused] : kProfile) shape[name] = e;
    const Measurements v = measure(elliptic_torso(shape)).values;
    const double want = ramanujan_perimeter(e.a, e.b);
    for (const char* g : {"chest_girth", "underbust_girth", "omphalion_waist_girth", "bust_girth",
                          "waist_girth", "hip_girth", "neck_base_girth"})
      EXPECT_NEAR(v[g], want, 0.005 * want) << g << ", a " << e.a << " b " << e.b;
  }
}

TEST(Measure, heights_are_section_heights) {
  const FeatureModel m = elliptic_torso(kProfile);
  const BodyMeasurement bm = measure(m);
  const Measurements& v = bm.values;
  const double tol = 1e-6;
  EXPECT_NEAR(v["crotch_height"], z_of(m, "crotch"), tol);
  EXPECT_NEAR(v["hip_height"], z_of(m, "hip"), tol);
  EXPECT_NEAR(v["omphalion_height"], z_of(m, "omphalion"), tol);
  EXPECT_NEAR(v["waist_height"], z_of(m, "waist"), tol);
  EXPECT_NEAR(v["bust_height"], z_of(m, "bust"), tol);
  EXPECT_NEAR(v["axilla_height"], z_of(m, "armpit"), tol);
  EXPECT_NEAR(v["cervicale_height"], z_of(m, "neck_base"), tol);
  EXPECT_NEAR(v["front_neck_height"], z_of(m, "neck_base"), tol);
  EXPECT_NEAR(v["acromion_height"], z_of(m, "acromion"), tol);
  EXPECT_NEAR(bm.levels.at("bust_level"), z_of(m, "bust"), tol);
  EXPECT_NEAR(bm.levels.at("waist_level"), z_of(m, "waist"), tol);
  EXPECT_NEAR(bm.levels.at("hip_level"), z_of(m, "hip"), tol);
}

TEST(Measure, limb_heights_and_stature_follow_their_sections_on_any_body) {
  const Topology& t = builtin_topology();
  for (int i : {0, 24, 25, 49}) {
    const auto& c = test::fifty_body_cases()[i];
    SCOPED_TRACE(c.label);
    const FeatureModel m = test::synthesize_case(c).model;
    const Measurements v = measure(m).values;
    EXPECT_NEAR(v["knee_height"], 0.5 * (z_of(m, "knee_left") + z_of(m, "knee_right")), 1e-9);
    EXPECT_NEAR(v["ankle_height"], 0.5 * (z_of(m, "ankle_left") + z_of(m, "ankle_right")), 1e-9);
    // The vertex is the head's pole: kCapHeight mean radii beyond its last section.
    const Section& top = m.sections[t.parts[t.part("head")].first_section +
                                    t.parts[t.part("head")].section_count - 1];
    EXPECT_NEAR(v["stature"], top.centre.z() + top.normal.z() * kCapHeight * top.radii.mean(),
                1e-9);
  }
}

// The vertical trunk tape is pinned at the bust point and the buttock and bridges
// what lies inside: a narrower waist between the bust and the hip leaves it as it
// is, a waist that bulges past them lengthens it, and a fuller bust lengthens it.
TEST(Measure, vertical_trunk_girth_bridges_hollows_and_follows_bulges) {
  const double base = measure(elliptic_torso(kProfile)).values["vertical_trunk_girth"];
  auto with = [&](std::map<std::string, Ellipse> changes) {
    std::map<std::string, Ellipse> shape = kProfile;
    for (const auto& [name, e] : changes) shape[name] = e;
    return measure(elliptic_torso(shape)).values["vertical_trunk_girth"];
  };
  // A loop over the trunk: longer than twice the crotch-to-shoulder height.
  const FeatureModel m = elliptic_torso(kProfile);
  EXPECT_GT(base, 2 * (z_of(m, "acromion") - z_of(m, "crotch")));
  // Hollows under the bust and at the small of the back: bridged.
  EXPECT_NEAR(with({{"waist", {110, 148}}, {"underbust", {125, 155}}}), base, 0.5);
  // A belly beyond the bust and the hip: followed.
  EXPECT_GT(with({{"waist", {200, 148}}}), base + 10);
  // A deeper bust: the tape passes over the bust point.
  EXPECT_GT(with({{"bust", {185, 172}}}), base + 10);
}

// Measures every body of one shard: no NaN, twice the same, and the synthesis
// report agrees with a fresh measurement of the model it returned.
void measure_shard(int shard, int shards) {
  const auto& cat = builtin_catalogue();
  test::for_each_shard_body(shard, shards, [&](const SynthesisResult& body) {
    const BodyMeasurement a = measure(body.model), b = measure(body.model);
    ASSERT_EQ(a.values.values.size(), cat.size());
    for (std::size_t k = 0; k < cat.size(); ++k) {
      const auto& spec = cat.measurements[k];
      const double x = a.values.values[k];
      EXPECT_TRUE(std::isfinite(x)) << spec.name << " = " << x;
      if (spec.kind != MeasurementKind::angle) {
        EXPECT_GT(x, 0) << spec.name;
      }
      // Bit for bit: measure is a pure function of the model.
      EXPECT_EQ(std::memcmp(&x, &b.values.values[k], sizeof x), 0)
          << spec.name << ": " << x << " then " << b.values.values[k];
      EXPECT_NEAR(body.measured.values.values[k], x, 1e-6 * std::max(1.0, std::abs(x)))
          << spec.name << ": the synthesis report differs from measure(model)";
    }
    EXPECT_EQ(a.levels, b.levels);
    ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
    for (const auto& [name, p] : a.landmarks) {
      EXPECT_TRUE(p.allFinite()) << name;
      EXPECT_EQ(p, b.landmarks.at(name)) << name;
    }
  });
}

TEST(Measure, fifty_bodies_shard_1_of_4_measure_finite_and_repeatable) { measure_shard(0, 4); }
TEST(Measure, fifty_bodies_shard_2_of_4_measure_finite_and_repeatable) { measure_shard(1, 4); }
TEST(Measure, fifty_bodies_shard_3_of_4_measure_finite_and_repeatable) { measure_shard(2, 4); }
TEST(Measure, fifty_bodies_shard_4_of_4_measure_finite_and_repeatable) { measure_shard(3, 4); }

TEST(Measure, unknown_names_throw) {
  const Measurements v = measure(test::synthesize_case(test::fifty_body_cases()[1]).model).values;
  EXPECT_THROW(v["no_such_measurement"], InvalidInputError);
  const auto map = v.to_map();
  EXPECT_EQ(map.size(), builtin_catalogue().size());
  EXPECT_EQ(map.at("stature"), v["stature"]);
}

}  // namespace
}  // namespace sartor::modeling
