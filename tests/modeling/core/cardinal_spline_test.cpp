#include "modeling/core/cardinal_spline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "modeling/core/section_geometry.h"

namespace sartor::modeling {
namespace {

// Key points of a section-like closed curve: K points at equal angles with
// radii between 80 and 160 mm, so the polygon is star-shaped but not convex.
Points2 random_keys(int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> r(80, 160);
  Eigen::VectorXd radii(k);
  for (int i = 0; i < k; ++i) radii[i] = r(rng);
  return polar_key_points(radii);
}

// A convex, irregular key polygon: an ellipse's points at unequal angles.
Points2 convex_keys() {
  const std::vector<double> deg = {0, 35, 80, 120, 170, 200, 250, 290, 330};
  Points2 p(int(deg.size()), 2);
  for (int i = 0; i < int(deg.size()); ++i) {
    const double a = deg[i] * M_PI / 180;
    p(i, 0) = 150 * std::cos(a);
    p(i, 1) = 100 * std::sin(a);
  }
  return p;
}

Vec2 key(const Points2& keys, int i) {
  const int k = int(keys.rows());
  return keys.row(((i % k) + k) % k).transpose();
}

// Outward unit normal of edge i -> i+1 of a counter-clockwise polygon.
Vec2 outward_normal(const Points2& keys, int i) {
  const Vec2 d = key(keys, i + 1) - key(keys, i);
  return Vec2(d.y(), -d.x()).normalized();
}

const std::vector<double> kTensions = {-1.0, -0.5, 0.0, 0.3, 0.5, 0.8, 1.0};

TEST(CardinalSpline, passes_through_every_key_point_exactly) {
  for (int k : {3, 4, 8, 12, 16}) {
    const Points2 keys = random_keys(k, 100 + k);
    for (double t : kTensions) {
      for (int per : {1, 5, 12}) {
        const Points2 s = sample_cardinal(keys, t, per);
        ASSERT_EQ(s.rows(), k * per);
        for (int i = 0; i < k; ++i) {
          // At u = 0 the basis is exactly (0, 1, 0, 0): no rounding at all.
          EXPECT_EQ(s(i * per, 0), keys(i, 0)) << "K " << k << " t " << t << " key " << i;
          EXPECT_EQ(s(i * per, 1), keys(i, 1)) << "K " << k << " t " << t << " key " << i;
        }
      }
      for (int i = 0; i < k; ++i) {
        EXPECT_EQ(cardinal_point(keys, t, i, 0.0), key(keys, i));
        // The end of segment i is the next key point (up to the rounding of the
        // basis weights at u = 1).
        EXPECT_LT((cardinal_point(keys, t, i, 1.0) - key(keys, i + 1)).norm(), 1e-10);
      }
    }
  }
}

TEST(CardinalSpline, sample_cardinal_agrees_with_cardinal_point) {
  const Points2 keys = random_keys(12, 7);
  const int per = 10;
  for (double t : kTensions) {
    const Points2 s = sample_cardinal(keys, t, per);
    for (int i = 0; i < 12; ++i)
      for (int q = 0; q < per; ++q)
        EXPECT_LT(
            (s.row(i * per + q).transpose() - cardinal_point(keys, t, i, double(q) / per)).norm(),
            1e-9);
  }
}

TEST(CardinalSpline, tangent_at_key_point_is_s_times_neighbour_chord) {
  // Wang, Qin & Guan eq. (2): P'(P_i) = s (P_{i+1} - P_{i-1}), s = (1 - t) / 2, on
  // both sides of the key point (the closed spline is C1 there).
  // The spline is C1 but not C2 at key points, so a difference quotient is off by
  // about h |P''| <= h 6 |chord|: the tolerance is relative to the chord.
  const double h = 1e-6;
  for (int k : {4, 8, 16}) {
    const Points2 keys = random_keys(k, 200 + k);
    for (double t : kTensions) {
      const double s = 0.5 * (1 - t);
      for (int i = 0; i < k; ++i) {
        const Vec2 chord = key(keys, i + 1) - key(keys, i - 1);
        const Vec2 expected = s * chord;
        const double tol = 1e-4 * std::max(chord.norm(), (key(keys, i + 1) - key(keys, i)).norm());
        // One-sided differences: leaving P_i along segment i, arriving along i - 1.
        const Vec2 after = (cardinal_point(keys, t, i, h) - cardinal_point(keys, t, i, 0)) / h;
        const Vec2 before =
            (cardinal_point(keys, t, i - 1, 1.0) - cardinal_point(keys, t, i - 1, 1.0 - h)) / h;
        const Vec2 central =
            (cardinal_point(keys, t, i, h) - cardinal_point(keys, t, i - 1, 1.0 - h)) / (2 * h);
        EXPECT_LT((after - expected).norm(), tol) << "K " << k << " t " << t << " i " << i;
        EXPECT_LT((before - expected).norm(), tol) << "K " << k << " t " << t << " i " << i;
        EXPECT_LT((central - expected).norm(), tol) << "K " << k << " t " << t << " i " << i;
      }
    }
  }
}

TEST(CardinalSpline, higher_tension_pulls_a_convex_curve_onto_its_key_polygon) {
  // Wang, Qin & Guan Fig. 6: for a convex key polygon the curve lies outside the
  // polygon for t < 1, moves towards it monotonically as t grows, and is the
  // polygon itself at t = 1.
  const Points2 keys = convex_keys();
  const double polygon = polygon_area(keys);
  ASSERT_GT(polygon, 0);
  const int per = 64;
  double previous = std::numeric_limits<double>::infinity();
  for (double t = -1.0; t <= 1.0 + 1e-12; t += 0.125) {
    const Points2 curve = sample_cardinal(keys, t, per);
    const double area = polygon_area(curve);
    EXPECT_LT(area, previous) << "area must fall as tension rises; t " << t;
    EXPECT_GE(area, polygon - 1e-6 * polygon) << "t " << t;
    previous = area;
  }
  EXPECT_NEAR(polygon_area(sample_cardinal(keys, 1.0, per)), polygon, 1e-9 * polygon);
  EXPECT_GT(polygon_area(sample_cardinal(keys, 0.0, per)), polygon * 1.001);
}

TEST(CardinalSpline, full_tension_gives_straight_segments) {
  const Points2 keys = convex_keys();
  const int k = int(keys.rows());
  for (int i = 0; i < k; ++i) {
    const Vec2 a = key(keys, i), b = key(keys, i + 1);
    const Vec2 d = (b - a).normalized();
    for (int q = 0; q <= 20; ++q) {
      const Vec2 p = cardinal_point(keys, 1.0, i, q / 20.0);
      const Vec2 ap = p - a;
      EXPECT_LT(std::abs(ap.x() * d.y() - ap.y() * d.x()), 1e-9) << "off the chord, segment " << i;
      const double along = ap.dot(d) / (b - a).norm();
      EXPECT_GE(along, -1e-12);
      EXPECT_LE(along, 1 + 1e-12);
    }
  }
}

TEST(CardinalSpline, lower_tension_bulges_further_outside_the_key_polygon) {
  // On a convex polygon, every point of segment i lies on the outer side of edge
  // i for t <= 1; the bulge (distance beyond the edge) grows as t falls, so a
  // negative tension bulges more than Catmull-Rom (t = 0).
  const Points2 keys = convex_keys();
  const int k = int(keys.rows());
  auto bulge = [&](double t, int i, double u) {
    return (cardinal_point(keys, t, i, u) - key(keys, i)).dot(outward_normal(keys, i));
  };
  for (int i = 0; i < k; ++i) {
    for (double u : {0.1, 0.25, 0.5, 0.75, 0.9}) {
      const double neg = bulge(-0.5, i, u), zero = bulge(0.0, i, u), pos = bulge(0.5, i, u);
      EXPECT_GT(neg, zero) << "segment " << i << " u " << u;
      EXPECT_GT(zero, pos) << "segment " << i << " u " << u;
      EXPECT_GT(pos, 0) << "segment " << i << " u " << u;
      EXPECT_GT(bulge(-1.0, i, u), neg) << "segment " << i << " u " << u;
    }
  }
  // Beyond full tension (t > 1) the curve cuts inside: the other side of the edge.
  EXPECT_LT(bulge(1.5, 0, 0.5), 0);
}

}  // namespace
}  // namespace sartor::modeling
