#include "modeling/core/feature_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

// A valid model with random centres, orthonormal frames, radii and tensions.
FeatureModel random_model(const Topology& t, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), radius(20, 200), z(0, 1800);
  FeatureModel m = empty_model(t);
  for (auto& s : m.sections) {
    s.centre = Vec3(300 * u(rng), 300 * u(rng), z(rng));
    s.normal = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 h(u(rng), u(rng), u(rng));
    s.reference = (h - h.dot(s.normal) * s.normal).normalized();
    for (int k = 0; k < s.radii.size(); ++k) s.radii[k] = radius(rng);
    s.tension = 0.5 * u(rng);
  }
  return m;
}

// The message of the InvalidInputError that `f` throws ("" when it does not throw).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InvalidInputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

Section vertical_section(double z, const Eigen::VectorXd& radii, double tension) {
  Section s;
  s.centre = Vec3(0, 0, z);
  s.radii = radii;
  s.tension = tension;
  return s;
}

TEST(FeatureModel, vector_round_trip) {
  const Topology& t = builtin_topology();
  const FeatureModel m = random_model(t, 1);
  ASSERT_NO_THROW(validate_model(t, m));
  const Eigen::VectorXd v = m.to_vector();
  ASSERT_EQ(v.size(), t.parameter_count());
  const FeatureModel back = FeatureModel::from_vector(t, v);
  EXPECT_EQ(back.topology_version, t.version);
  ASSERT_EQ(back.sections.size(), m.sections.size());
  for (std::size_t k = 0; k < m.sections.size(); ++k) {
    const auto& a = m.sections[k];
    const auto& b = back.sections[k];
    const std::string name = t.sections[k].name;
    EXPECT_LT((a.centre - b.centre).norm(), 1e-12) << name;
    EXPECT_LT((a.normal - b.normal).norm(), 1e-12) << name;
    EXPECT_LT((a.reference - b.reference).norm(), 1e-12) << name;
    ASSERT_EQ(a.radii.size(), b.radii.size()) << name;
    EXPECT_EQ(a.radii, b.radii) << name;
    EXPECT_EQ(a.tension, b.tension) << name;
  }
  EXPECT_LT((back.to_vector() - v).lpNorm<Eigen::Infinity>(), 1e-12);
  EXPECT_NO_THROW(validate_model(t, back));
}

TEST(FeatureModel, from_vector_reorthonormalises_frames) {
  const Topology& t = builtin_topology();
  FeatureModel m = random_model(t, 2);
  m.sections[0].normal *= 3.0;                            // not unit
  m.sections[1].reference += 0.2 * m.sections[1].normal;  // not perpendicular
  const FeatureModel back = FeatureModel::from_vector(t, m.to_vector());
  EXPECT_NO_THROW(validate_model(t, back));
  EXPECT_LT((back.sections[0].normal - m.sections[0].normal.normalized()).norm(), 1e-12);
}

TEST(FeatureModel, from_vector_rejects_a_wrong_length) {
  const Topology& t = builtin_topology();
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(t.parameter_count() - 1);
  const std::string msg = error_of([&] { FeatureModel::from_vector(t, v); });
  EXPECT_TRUE(contains(msg, std::to_string(t.parameter_count()))) << msg;
}

TEST(FeatureModel, validate_rejects_wrong_radii_count_naming_the_section) {
  const Topology& t = builtin_topology();
  FeatureModel m = random_model(t, 3);
  const int k = t.section("waist");
  m.sections[k].radii.conservativeResize(m.sections[k].radii.size() - 1);
  const std::string msg = error_of([&] { validate_model(t, m); });
  EXPECT_TRUE(contains(msg, "'waist'")) << msg;
  EXPECT_TRUE(contains(msg, "radii")) << msg;
}

TEST(FeatureModel, validate_rejects_nan_naming_the_section) {
  const Topology& t = builtin_topology();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int what = 0; what < 4; ++what) {
    FeatureModel m = random_model(t, 4);
    auto& s = m.sections[t.section("knee_left")];
    if (what == 0) s.centre.y() = nan;
    if (what == 1) s.radii[3] = nan;
    if (what == 2) s.tension = nan;
    if (what == 3) s.radii[0] = std::numeric_limits<double>::infinity();
    const std::string msg = error_of([&] { validate_model(t, m); });
    EXPECT_TRUE(contains(msg, "'knee_left'")) << "case " << what << ": " << msg;
  }
}

TEST(FeatureModel, validate_rejects_a_non_orthonormal_frame_naming_the_section) {
  const Topology& t = builtin_topology();
  for (int what = 0; what < 3; ++what) {
    FeatureModel m = random_model(t, 5);
    auto& s = m.sections[t.section("bust")];
    if (what == 0) s.reference = (s.reference + 0.1 * s.normal).normalized();  // not perpendicular
    if (what == 1) s.normal *= 1.01;                                           // not unit
    if (what == 2) s.reference *= 0.5;
    const std::string msg = error_of([&] { validate_model(t, m); });
    EXPECT_TRUE(contains(msg, "'bust'")) << "case " << what << ": " << msg;
    EXPECT_TRUE(contains(msg, "orthonormal")) << "case " << what << ": " << msg;
  }
}

TEST(FeatureModel, validate_rejects_nonpositive_radii_and_wrong_section_count) {
  const Topology& t = builtin_topology();
  FeatureModel m = random_model(t, 6);
  m.sections[t.section("hip")].radii[2] = 0;
  EXPECT_TRUE(contains(error_of([&] { validate_model(t, m); }), "'hip'"));
  FeatureModel short_model = random_model(t, 6);
  short_model.sections.pop_back();
  EXPECT_TRUE(contains(error_of([&] { validate_model(t, short_model); }),
                       std::to_string(t.sections.size())));
}

TEST(FeatureModel, smooth_interpolation_hits_its_ends) {
  const Topology& t = builtin_topology();
  const FeatureModel m = random_model(t, 7);
  const Section &p = m.sections[0], &a = m.sections[1], &b = m.sections[2], &n = m.sections[3];
  for (double f : {0.0, 1.0}) {
    const Section& want = f == 0 ? a : b;
    const Section s = interpolate_sections_smooth(p, a, b, n, f);
    EXPECT_LT((s.centre - want.centre).norm(), 1e-9) << "f " << f;
    EXPECT_LT((s.normal - want.normal).norm(), 1e-9) << "f " << f;
    EXPECT_LT((s.reference - want.reference).norm(), 1e-9) << "f " << f;
    EXPECT_LT((s.radii - want.radii).lpNorm<Eigen::Infinity>(), 1e-9) << "f " << f;
    EXPECT_NEAR(s.tension, want.tension, 1e-12) << "f " << f;
  }
  // The ends of a part: prev == a, next == b.
  const Section s0 = interpolate_sections_smooth(a, a, b, b, 0.0);
  const Section s1 = interpolate_sections_smooth(a, a, b, b, 1.0);
  EXPECT_LT((s0.radii - a.radii).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_LT((s1.radii - b.radii).lpNorm<Eigen::Infinity>(), 1e-9);
  // Linear interpolation hits its ends and its midpoint.
  const Section mid = interpolate_sections(a, b, 0.5);
  EXPECT_LT((mid.centre - 0.5 * (a.centre + b.centre)).norm(), 1e-9);
  EXPECT_LT((mid.radii - 0.5 * (a.radii + b.radii)).lpNorm<Eigen::Infinity>(), 1e-9);
}

TEST(FeatureModel, smooth_interpolation_never_overshoots_monotone_data) {
  // Fritsch-Butland: for radii monotone along the part (per key point, in either
  // direction), every assistant radius lies between its two sections' radii and
  // runs monotonically between them. Unequal section spacing on purpose.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> step(0, 40), gap(30, 250);
  for (int trial = 0; trial < 50; ++trial) {
    const int K = 16;
    Eigen::VectorXd r[4];
    for (auto& x : r) x.resize(K);
    for (int k = 0; k < K; ++k) {
      const bool up = (k + trial) % 2 == 0;
      double v = 60 + step(rng);
      for (int i = 0; i < 4; ++i) {
        r[up ? i : 3 - i][k] = v;
        v += step(rng) * (k % 5 == 0 ? 0.0 : 1.0);  // some constant runs too
      }
    }
    double z = 0;
    Section s[4];
    double tension = -0.2;
    for (int i = 0; i < 4; ++i) {
      s[i] = vertical_section(z, r[i], tension);
      z += gap(rng);
      tension += 0.1;
    }
    Eigen::VectorXd last = s[1].radii;
    for (int q = 0; q <= 100; ++q) {
      const double f = q / 100.0;
      const Section x = interpolate_sections_smooth(s[0], s[1], s[2], s[3], f);
      for (int k = 0; k < K; ++k) {
        const double lo = std::min(s[1].radii[k], s[2].radii[k]);
        const double hi = std::max(s[1].radii[k], s[2].radii[k]);
        ASSERT_GE(x.radii[k], lo - 1e-9) << "trial " << trial << " f " << f << " key " << k;
        ASSERT_LE(x.radii[k], hi + 1e-9) << "trial " << trial << " f " << f << " key " << k;
        const bool rising = s[2].radii[k] >= s[1].radii[k];
        if (rising) {
          ASSERT_GE(x.radii[k], last[k] - 1e-9) << "trial " << trial << " f " << f << " key " << k;
        } else {
          ASSERT_LE(x.radii[k], last[k] + 1e-9) << "trial " << trial << " f " << f << " key " << k;
        }
      }
      EXPECT_GE(x.tension, s[1].tension - 1e-12);
      EXPECT_LE(x.tension, s[2].tension + 1e-12);
      EXPECT_GE(x.centre.z(), s[1].centre.z() - 1e-9);
      EXPECT_LE(x.centre.z(), s[2].centre.z() + 1e-9);
      last = x.radii;
    }
  }
}

TEST(FeatureModel, smooth_interpolation_stays_within_its_sections_at_an_extremum) {
  // A bulge at `a` (the hip between thigh and waist, say): the assistant
  // sections between a and b never exceed a or fall below b.
  Eigen::VectorXd r0 = Eigen::VectorXd::Constant(8, 100), r1 = Eigen::VectorXd::Constant(8, 180),
                  r2 = Eigen::VectorXd::Constant(8, 120), r3 = Eigen::VectorXd::Constant(8, 150);
  const Section p = vertical_section(0, r0, 0), a = vertical_section(100, r1, 0),
                b = vertical_section(180, r2, 0), n = vertical_section(400, r3, 0);
  for (int q = 0; q <= 50; ++q) {
    const Section x = interpolate_sections_smooth(p, a, b, n, q / 50.0);
    EXPECT_LE(x.radii.maxCoeff(), 180 + 1e-9);
    EXPECT_GE(x.radii.minCoeff(), 120 - 1e-9);
  }
}

}  // namespace
}  // namespace sartor::modeling
