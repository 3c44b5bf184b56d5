// The trained surrogate and the generator on a small family of bodies: one
// synthesised body varied by random smooth scalings (height, overall and
// upper/lower girth, limbs, per-section noise) and measured, so a set of 48 takes
// well under a second instead of the seconds synthesis would.
#include "surrogate/surrogate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/synth/synthesize_body.h"
#include "surrogate/generate.h"
#include "tests/helpers.h"

namespace sartor::surrogate {
namespace {

using namespace sartor::modeling;

const FeatureModel& base_body() {
  static const FeatureModel m =
      synthesize_body(sample_people(builtin_population(), Sex::female, 1, 7).front()).model;
  return m;
}

// Body i of the family (the same for the same i and seed).
TrainingBody family_body(int i, unsigned seed) {
  std::mt19937 rng(seed * 7919u + unsigned(i));
  std::normal_distribution<double> g(0, 1);
  const double height = 1 + 0.04 * g(rng), girth = 1 + 0.06 * g(rng), tilt = 0.08 * g(rng);
  const double arms = 1 + 0.05 * g(rng), legs = 1 + 0.05 * g(rng);
  const Topology& topo = builtin_topology();
  FeatureModel m = base_body();
  m.landmarks.clear();
  const double stature = 1700;
  for (std::size_t s = 0; s < m.sections.size(); ++s) {
    Section& sec = m.sections[s];
    const std::string& part = topo.parts[std::size_t(topo.sections[s].part)].name;
    const double t = std::clamp((sec.centre.z() / stature - 0.55) * 3, -1.0, 1.0);
    double f = girth * (1 + tilt * t) * (1 + 0.01 * g(rng));
    if (part.starts_with("arm")) f *= arms;
    if (part.starts_with("leg")) f *= legs;
    sec.radii *= f;
    sec.centre.x() *= girth;
    sec.centre.y() *= girth;
    sec.centre.z() *= height;
  }
  TrainingBody b;
  b.sex = Sex::female;
  b.id = "family-" + std::to_string(seed) + "-" + std::to_string(i);
  b.model = m;
  b.measurements = measure(m).values;
  return b;
}

TrainingSet family(int n, unsigned seed) {
  TrainingSet set;
  for (int i = 0; i < n; ++i) set.push_back(family_body(i, seed));
  return set;
}

// One surrogate per test process, trained without CV (the CV test trains its own).
const Surrogate& trained() {
  static const Surrogate s = fit_surrogate(family(48, 1), Sex::female, {.threads = 2});
  return s;
}

std::map<std::string, double> values_of(const TrainingBody& b, const std::vector<std::string>& names) {
  std::map<std::string, double> out;
  for (const auto& n : names) out[n] = b.measurements[n];
  return out;
}

TEST(Surrogate, every_subset_of_the_four_main_inputs_is_reproduced_by_the_forward_model) {
  const Surrogate& s = trained();
  const TrainingBody probe = family_body(500, 2);  // not in the training set
  const std::vector<std::string> main{"stature", "bust_girth", "waist_girth", "hip_girth"};
  const Catalogue& cat = builtin_catalogue();
  for (int mask = 1; mask < 16; ++mask) {
    std::vector<std::string> names;
    for (int k = 0; k < 4; ++k)
      if (mask & (1 << k)) names.push_back(main[std::size_t(k)]);
    const auto given = values_of(probe, names);
    const Prediction p = s.predict(given);
    for (const auto& [name, value] : given) {
      const int j = cat.index(name);
      // Conditioned values sit within their residual sd of the input.
      EXPECT_NEAR(p.values[j], value, std::max(2.0, 2 * s.residual_sd(j))) << name << " mask " << mask;
    }
    EXPECT_TRUE(p.sd.head(5).allFinite());
  }
}

TEST(Surrogate, more_inputs_narrow_the_prediction_of_the_rest) {
  const Surrogate& s = trained();
  const TrainingBody probe = family_body(501, 2);
  const int j = builtin_catalogue().index("thigh_girth");
  const Prediction one = s.predict(values_of(probe, {"stature"}));
  const Prediction four = s.predict(values_of(probe, {"stature", "bust_girth", "waist_girth", "hip_girth"}));
  EXPECT_LT(four.sd[j], one.sd[j]);
  // The 95% intervals hold the truth for most bodies the surrogate never saw.
  int inside = 0;
  const int probes = 40;
  for (int i = 0; i < probes; ++i) {
    const TrainingBody b = family_body(900 + i, 2);
    const Prediction p = s.predict(values_of(b, {"stature", "hip_girth"}));
    inside += std::abs(p.values[j] - b.measurements["thigh_girth"]) <= 1.96 * p.sd[j];
  }
  EXPECT_GE(inside, int(0.8 * probes));
}

TEST(Generate, given_measurements_are_within_1_mm_on_the_generated_body) {
  const Surrogate& s = trained();
  const Catalogue& cat = builtin_catalogue();
  for (int i = 0; i < 4; ++i) {
    const TrainingBody probe = family_body(600 + i, 3);
    const std::vector<std::string> names =
        i % 2 ? std::vector<std::string>{"stature", "bust_girth", "waist_girth", "hip_girth"}
              : std::vector<std::string>{"stature", "hip_girth", "thigh_girth", "arm_length", "neck_base_girth"};
    const auto given = values_of(probe, names);
    const GenerateResult r = generate(s, given);
    EXPECT_LE(r.max_input_error_mm, 1.0) << r.brief_report();
    // Measured afresh on the returned model, not taken from the generator's word.
    const BodyMeasurement again = measure(r.model);
    for (const auto& [name, value] : given)
      EXPECT_NEAR(again.values[name], value, 1.0) << name << ": " << r.brief_report();
    // Every other measurement comes with an interval around its value.
    int with_interval = 0;
    for (const GeneratedValue& v : r.values) {
      EXPECT_EQ(v.is_given, given.count(v.name) > 0);
      if (v.is_given || !std::isfinite(v.value)) continue;
      ASSERT_TRUE(std::isfinite(v.lower)) << v.name;
      EXPECT_LT(v.lower, v.value);
      EXPECT_GT(v.upper, v.value);
      ++with_interval;
    }
    EXPECT_GE(with_interval, int(cat.size()) - int(given.size()) - 3);
    EXPECT_FALSE(r.model.landmarks.empty());
  }
}

TEST(Generate, refuses_impossible_and_implausible_inputs) {
  const Surrogate& s = trained();
  const TrainingBody probe = family_body(700, 4);
  auto given = values_of(probe, {"stature", "bust_girth", "waist_girth", "hip_girth"});

  auto negative = given;
  negative["stature"] = -1650;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, negative); }, {"stature", "positive"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, negative, {.force = true}); },
                                                   {"stature"}));  // impossible: force does not help
  auto unknown = given;
  unknown["wingspan"] = 1700;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, unknown); }, {"wingspan"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, {}); }, {"no measurements"}));

  auto wide = given;
  wide["waist_girth"] = 2.05 * wide["hip_girth"];
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, wide); }, {"waist_girth", "hip_girth"}));

  auto giant = given;
  giant["stature"] *= 1.6;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { generate(s, giant); }, {"sd from the female population"}));
  // With force: a body anyway, and the finding as a warning.
  const GenerateResult forced = generate(s, giant, {.force = true});
  ASSERT_FALSE(forced.warnings.empty());
  EXPECT_NE(forced.warnings.front().find("sd from the"), std::string::npos);
  EXPECT_GT(forced.input_mahalanobis, forced.input_limit);
  // A plausible body passes the same check.
  EXPECT_TRUE(check_inputs(s, given).empty());
}

TEST(Surrogate, json_round_trip_predicts_the_same) {
  const Surrogate& s = trained();
  const std::string text = surrogates_to_json({s}).dump();
  const std::vector<Surrogate> back = surrogates_from_json(nlohmann::json::parse(text), "mem.json");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].sex(), Sex::female);
  EXPECT_EQ(back[0].components(), s.components());
  const TrainingBody probe = family_body(800, 5);
  const auto given = values_of(probe, {"stature", "hip_girth"});
  const Prediction a = s.predict(given), b = back[0].predict(given);
  EXPECT_EQ(a.coefficients, b.coefficients);
  for (int j = 0; j < a.values.size(); ++j)
    if (std::isfinite(a.values[j])) {
      EXPECT_EQ(a.values[j], b.values[j]);
    }
  EXPECT_EQ(a.sd.hasNaN(), b.sd.hasNaN());

  // Malformed documents name their source and the problem.
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { surrogates_from_json(nlohmann::json::parse("{\"a\": 1}"), "x.json"); }, {"x.json", "not a sartor surrogate"}));
  nlohmann::json broken = s.to_json();
  broken["shape_space"]["variances"][0] = -1;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { Surrogate::from_json(broken, "y.json"); }, {"y.json"}));
  broken = s.to_json();
  broken["measurements"].erase("hip_girth");
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { Surrogate::from_json(broken, "z.json"); }, {"z.json", "hip_girth"}));
}

TEST(Surrogate, write_and_read_a_file_of_two_sexes) {
  const Surrogate& s = trained();
  TrainingSet men = family(20, 9);
  for (auto& b : men) b.sex = Sex::male;
  const Surrogate m = fit_surrogate(men, Sex::male);
  const auto dir = test::scratch_dir();
  write_surrogates(dir / "s.json", {s, m});
  const auto back = read_surrogates(dir / "s.json");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_NE(back[0].sex(), back[1].sex());
  EXPECT_TRUE(test::throws_with<IoError>([&] { read_surrogates(dir / "missing.json"); }, {"missing.json"}));
  test::write_file(dir / "bad.json", "{not json");
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { read_surrogates(dir / "bad.json"); }, {"bad.json", "not JSON"}));
}

TEST(CrossValidate, report_has_per_measurement_errors_and_coverage) {
  const TrainingSet set = family(40, 11);
  const TrainResult r = train(set, Sex::female, {.folds = 4, .threads = 2});
  const nlohmann::json& cv = r.surrogate.cv_report();
  ASSERT_TRUE(cv.is_object());
  EXPECT_EQ(cv["folds"], 4);
  EXPECT_EQ(cv["subjects"], 40);
  EXPECT_EQ(cv["inputs"].size(), 4u);
  ASSERT_TRUE(cv["measurements"].contains("thigh_girth"));
  EXPECT_FALSE(cv["measurements"].contains("stature"));  // an input is not predicted
  for (const auto& [name, m] : cv["measurements"].items()) {
    EXPECT_EQ(m["n"], 40) << name;
    EXPECT_GE(m["mae"].get<double>(), 0) << name;
    EXPECT_GE(m["rmse"].get<double>(), m["mae"].get<double>()) << name;
    EXPECT_GE(m["coverage95"].get<double>(), 0) << name;
    EXPECT_LE(m["coverage95"].get<double>(), 1) << name;
  }
  // Heights follow stature: predicting one from the inputs beats its spread.
  const int j = builtin_catalogue().index("cervicale_height");
  const double spread = std::sqrt(r.surrogate.measurement_covariance()(j, j));
  EXPECT_LT(cv["measurements"]["cervicale_height"]["mae"].get<double>(), 0.5 * spread);
  EXPECT_GT(cv["mean_coverage95"].get<double>(), 0.7);
  EXPECT_NE(r.brief_report().find("4-fold CV"), std::string::npos);
}

TEST(Surrogate, training_refuses_too_few_bodies) {
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { fit_surrogate(family(5, 1), Sex::female); },
                                                   {"at least 8", "5"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { fit_surrogate(family(10, 1), Sex::male); },
                                                   {"male", "0"}));
}

TEST(EquivalentRadius, matches_the_chi_square_tail) {
  EXPECT_DOUBLE_EQ(equivalent_radius2(1, 4), 16);
  // Two degrees of freedom: the tail is exp(-r2 / 2) in closed form.
  const double tail = std::erfc(4 / std::sqrt(2.0));
  EXPECT_NEAR(equivalent_radius2(2, 4), -2 * std::log(tail), 1e-6);
  // More variables, a larger radius for the same rarity.
  EXPECT_GT(equivalent_radius2(11, 4), equivalent_radius2(4, 4));
}

}  // namespace
}  // namespace sartor::surrogate
