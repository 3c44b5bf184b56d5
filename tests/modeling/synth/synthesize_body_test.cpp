// Synthesis hits its targets: bodies built from ANSUR II rows measure what the
// survey measured (the catalogue's counterparts), within 2 mm.
#include "modeling/synth/synthesize_body.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "modeling/body/check_mesh.h"
#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

// Counterparts the synthesis cannot always meet: both tapes pass through the
// crotch, and the vertical trunk girth has one lever (trunk depth, then rounded
// shoulders under its floor). They are held to looser, per-sex bounds here and
// reported by bench_synth.
const std::set<std::string> kLooser = {"vertical_trunk_girth", "crotch_length"};

// Looser bounds of one sex: the share of subjects within 2 mm of each.
struct LooserBounds {
  double crotch_length_within = 0;
  double vertical_trunk_girth_within = 0;
  double median_mm = 2;  ///< median |error| of both
};

struct Tally {
  std::map<std::string, std::vector<double>> errors;  // |measured - target| per name
  int bodies = 0;
  int all_within = 0;       // every strict target within 2 mm
  int all_within_any = 0;   // every target, the looser ones included
};

Tally synthesise(const std::vector<Person>& people, int count) {
  Tally t;
  const int stride = std::max(1, int(people.size()) / count);
  for (int i = 0; i < count; ++i) {
    SynthesisOptions opts;
    opts.arm_abduction_deg = 15 + 30.0 * i / count;
    const auto res = synthesize_body(people[i * stride], opts);
    bool all = true, all_any = true;
    for (const auto& [name, e] : res.errors) {
      t.errors[name].push_back(std::abs(e));
      if (std::abs(e) > 2.0) all_any = false;
      if (!kLooser.count(name) && std::abs(e) > 2.0) all = false;
    }
    t.all_within += all;
    t.all_within_any += all_any;
    ++t.bodies;
  }
  return t;
}

double share_within(const std::vector<double>& v, double tol) {
  return double(std::count_if(v.begin(), v.end(), [&](double e) { return e <= tol; })) / v.size();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void expect_targets_met(const Tally& t, const LooserBounds& looser) {
  for (const auto& [name, v] : t.errors) {
    if (kLooser.count(name)) {
      EXPECT_LE(median(v), looser.median_mm) << name;
      EXPECT_GE(share_within(v, 2.0), name == "crotch_length" ? looser.crotch_length_within
                                                              : looser.vertical_trunk_girth_within)
          << name << ": share within 2 mm";
      continue;
    }
    // Women and men together are checked in the benchmark; per sex here one
    // infeasible row (a girth beyond any section of its depth) is allowed.
    EXPECT_GE(share_within(v, 2.0), 0.99) << name << ": share within 2 mm";
    EXPECT_LE(median(v), 0.5) << name << ": median |error| (mm)";
  }
}

TEST(SynthesizeBody, hits_ansur_targets_for_100_women) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const auto t = synthesise(read_ansur(data / "ansur2", Sex::female), 100);
  expect_targets_met(t, {.crotch_length_within = 0.99, .vertical_trunk_girth_within = 0.98});
  EXPECT_GE(t.all_within, 99) << "women with every strict target within 2 mm";
  EXPECT_GE(t.all_within_any, 96) << "women with every target within 2 mm";
}

TEST(SynthesizeBody, hits_ansur_targets_for_100_men) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const auto t = synthesise(read_ansur(data / "ansur2", Sex::male), 100);
  expect_targets_met(t, {.crotch_length_within = 0.95, .vertical_trunk_girth_within = 0.97});
  EXPECT_GE(t.all_within, 98) << "men with every strict target within 2 mm";
  EXPECT_GE(t.all_within_any, 94) << "men with every target within 2 mm";
}

TEST(SynthesizeBody, sampled_people_build_valid_bodies) {
  // Without the survey files: people drawn from the committed summary.
  const auto people = sample_people(builtin_population(), Sex::female, 6, 7);
  for (const auto& p : people) {
    const auto res = synthesize_body(p);
    validate_model(builtin_topology(), res.model);
    EXPECT_NEAR(res.measured.values["stature"], p.values.at("stature"), 2.0);
    EXPECT_NEAR(res.measured.values["hip_girth"], p.values.at("buttockcircumference"), 2.0);
    const auto check = check_mesh(build_mesh(res.model), {.find_self_intersections = false});
    EXPECT_TRUE(check.is_closed && check.is_manifold && check.is_consistently_oriented);
    EXPECT_EQ(check.euler_characteristic, 2);
    EXPECT_GT(check.volume_mm3, 0);
  }
}

TEST(SynthesizeBody, is_deterministic) {
  const auto p = sample_people(builtin_population(), Sex::male, 1, 3).front();
  const auto a = synthesize_body(p), b = synthesize_body(p);
  EXPECT_EQ(a.model.to_vector(), b.model.to_vector());
}

TEST(SynthesizeBody, holds_an_ankle_height_given_besides_the_survey) {
  // Without the target the ankle ring rides on the lowest foot point's depth
  // below the floor; a scan's ankle height is met as the other heights are.
  const auto people = sample_people(builtin_population(), Sex::male, 3, 11);
  for (const auto& p : people) {
    const double free = synthesize_body(p).measured.values["ankle_height"];
    for (const double target : {free - 12, free + 9}) {
      SynthesisOptions opts;
      opts.extra_targets["ankle_height"] = target;
      const auto res = synthesize_body(p, opts);
      EXPECT_NEAR(res.measured.values["ankle_height"], target, 1.0) << p.id;
      EXPECT_NEAR(res.measured.values["stature"], p.values.at("stature"), 2.0) << p.id;
      EXPECT_NEAR(res.measured.values["knee_height"], p.values.at("kneeheightmidpatella"), 2.0) << p.id;
    }
  }
  SynthesisOptions bad;
  bad.extra_targets["waist_girth"] = 800;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { synthesize_body(people[0], bad); },
                                                   {"extra_targets", "waist_girth"}));
  bad.extra_targets = {{"ankle_height", -3}};
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { synthesize_body(people[0], bad); },
                                                   {"extra_targets", "-3"}));
}

TEST(SynthesizeBody, refuses_a_person_without_stature) {
  Person p;
  p.id = "nobody";
  EXPECT_THROW(synthesize_body(p), sartor::InvalidInputError);
}

}  // namespace
}  // namespace sartor::modeling
