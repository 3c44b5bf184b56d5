#include "modeling/core/section_geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

// Ramanujan's second approximation of an ellipse's perimeter; its relative error
// is below 1e-5 even at b / a = 0.05.
double ramanujan_perimeter(double a, double b) {
  const double h = std::pow((a - b) / (a + b), 2);
  return M_PI * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
}

Points2 planar(const Points& p) { return p.leftCols(2); }

// A star polygon: 2n vertices alternating outer radius R and inner radius r,
// counter-clockwise, starting with an outer vertex at angle 0.
Points2 star(int n, double R, double r) {
  Points2 p(2 * n, 2);
  for (int i = 0; i < 2 * n; ++i) {
    const double a = M_PI * i / n, rad = i % 2 == 0 ? R : r;
    p(i, 0) = rad * std::cos(a);
    p(i, 1) = rad * std::sin(a);
  }
  return p;
}

TEST(SectionGeometry, dense_ellipse_polygon_perimeter_matches_ramanujan_within_0_1_percent) {
  const double a = 160;
  for (double ratio : {1.0, 0.8, 0.6, 0.4, 0.25, 0.1}) {
    const double b = a * ratio;
    const Points2 ring = planar(test::ellipse_ring(a, b, 2000));
    const double expected = ramanujan_perimeter(a, b);
    EXPECT_NEAR(polygon_perimeter(ring), expected, 1e-3 * expected) << "b / a = " << ratio;
    EXPECT_NEAR(hull_perimeter(ring), expected, 1e-3 * expected) << "b / a = " << ratio;
    EXPECT_NEAR(polygon_area(ring), M_PI * a * b, 1e-3 * M_PI * a * b) << "b / a = " << ratio;
  }
  // The circle is exact: 2 pi r.
  EXPECT_NEAR(ramanujan_perimeter(100, 100), 200 * M_PI, 1e-9);
}

TEST(SectionGeometry, polygon_area_is_signed_by_orientation) {
  Points2 square(4, 2);
  square << 0, 0, 10, 0, 10, 10, 0, 10;
  EXPECT_DOUBLE_EQ(polygon_area(square), 100);
  EXPECT_DOUBLE_EQ(polygon_perimeter(square), 40);
  const Points2 clockwise = square.colwise().reverse();
  EXPECT_DOUBLE_EQ(polygon_area(clockwise), -100);
}

TEST(SectionGeometry, convex_hull_of_a_star_is_its_outer_points) {
  const int n = 5;
  const Points2 s = star(n, 100, 40);
  const Points2 hull = convex_hull(s);
  ASSERT_EQ(hull.rows(), n) << "a five-pointed star's hull is a pentagon";
  EXPECT_GT(polygon_area(hull), 0) << "counter-clockwise";
  for (int i = 0; i < hull.rows(); ++i) {
    EXPECT_NEAR(hull.row(i).norm(), 100, 1e-9) << "hull vertex " << i << " is not an outer point";
    // Consecutive hull vertices are adjacent outer points: 2 pi / n apart, CCW.
    const Vec2 p = hull.row(i).transpose(), q = hull.row((i + 1) % n).transpose();
    const double turn = std::atan2(p.x() * q.y() - p.y() * q.x(), p.dot(q));
    EXPECT_NEAR(turn, 2 * M_PI / n, 1e-9);
  }
  // Every outer point appears once; no first point repeated at the end.
  for (int k = 0; k < n; ++k) {
    int hits = 0;
    for (int i = 0; i < hull.rows(); ++i)
      if ((hull.row(i) - s.row(2 * k)).norm() < 1e-9) ++hits;
    EXPECT_EQ(hits, 1) << "outer point " << k;
  }
  // The regular pentagon's perimeter.
  EXPECT_NEAR(hull_perimeter(s), 2 * n * 100 * std::sin(M_PI / n), 1e-9);
}

TEST(SectionGeometry, convex_hull_drops_interior_and_collinear_points) {
  Points2 p(9, 2);
  p << 0, 0, 5, 0, 10, 0, 10, 5, 10, 10, 5, 10, 0, 10, 0, 5, 5, 5;
  const Points2 hull = convex_hull(p);
  EXPECT_EQ(hull.rows(), 4);
  EXPECT_DOUBLE_EQ(polygon_area(hull), 100);
  EXPECT_DOUBLE_EQ(polygon_perimeter(hull), 40);
}

TEST(SectionGeometry, hull_perimeter_bridges_a_concave_notch) {
  // A 200 x 100 rectangle with a 60 mm deep V notch in its top edge: the tape
  // (hull) runs straight across the notch.
  Points2 notched(7, 2);
  notched << 0, 0, 200, 0, 200, 100, 130, 100, 100, 40, 70, 100, 0, 100;
  const double tape = hull_perimeter(notched);
  EXPECT_NEAR(tape, 600, 1e-9);
  const double outline = polygon_perimeter(notched);
  const double notch_sides = 2 * std::hypot(30, 60);
  EXPECT_NEAR(outline, 600 - 60 + notch_sides, 1e-9);
  EXPECT_LT(tape, outline);
  // Same on a dense, noisy-free "bean": a circle with a hollow on one side.
  const int n = 720;
  Points2 bean(n, 2);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    const double d = std::remainder(a - M_PI, 2 * M_PI);
    const double r = 100 - 15 * std::exp(-d * d / 0.05);  // a dent at angle pi
    bean(i, 0) = r * std::cos(a);
    bean(i, 1) = r * std::sin(a);
  }
  EXPECT_LT(hull_perimeter(bean), polygon_perimeter(bean));
  EXPECT_LT(hull_perimeter(bean), 2 * M_PI * 100);
  EXPECT_GT(hull_perimeter(bean), 2 * M_PI * 100 * 0.97);
}

TEST(SectionGeometry, polar_resample_recovers_a_circle_radius) {
  const double r = 123;
  const int n = 360;
  const Points2 circle = planar(test::ellipse_ring(r, r, n));
  std::vector<double> angles;
  for (int i = 0; i < 97; ++i) angles.push_back(-7.0 + 0.147 * i);  // negative and > 2 pi too
  const std::vector<double> got = polar_resample(circle, angles);
  ASSERT_EQ(got.size(), angles.size());
  // Linear interpolation between chord end points: within the chord's sagitta.
  const double sagitta = r * (1 - std::cos(M_PI / n));
  for (std::size_t i = 0; i < got.size(); ++i)
    EXPECT_NEAR(got[i], r, sagitta + 1e-9) << "angle " << angles[i];
}

TEST(SectionGeometry, polar_resample_follows_an_ellipse_and_a_rotated_start) {
  const double a = 150, b = 90;
  const int n = 1440;
  Points2 ring = planar(test::ellipse_ring(a, b, n));
  // Start the contour half way round: the result must not depend on it.
  Points2 rotated(n, 2);
  for (int i = 0; i < n; ++i) rotated.row(i) = ring.row((i + n / 2 + 17) % n);
  std::vector<double> angles;
  for (int i = 0; i < 64; ++i) angles.push_back(2 * M_PI * i / 64 + 0.01);
  const auto r1 = polar_resample(ring, angles), r2 = polar_resample(rotated, angles);
  for (std::size_t i = 0; i < angles.size(); ++i) {
    const double c = std::cos(angles[i]), s = std::sin(angles[i]);
    const double exact = a * b / std::hypot(b * c, a * s);
    EXPECT_NEAR(r1[i], exact, 0.05) << "angle " << angles[i];
    EXPECT_NEAR(r2[i], r1[i], 1e-9);
  }
}

TEST(SectionGeometry, polar_key_points_lie_at_equal_angles) {
  Eigen::VectorXd radii(8);
  radii << 100, 110, 120, 130, 140, 150, 160, 170;
  const Points2 p = polar_key_points(radii);
  ASSERT_EQ(p.rows(), 8);
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(p.row(k).norm(), radii[k], 1e-12);
    EXPECT_NEAR(std::atan2(p(k, 1), p(k, 0)), std::remainder(2 * M_PI * k / 8, 2 * M_PI), 1e-12);
  }
}

TEST(SectionGeometry, section_contour_of_equal_radii_is_nearly_a_circle) {
  const Eigen::VectorXd radii = Eigen::VectorXd::Constant(16, 100);
  const Points2 c = section_contour(radii, 0.0, 12);
  ASSERT_EQ(c.rows(), 16 * 12);
  for (int i = 0; i < c.rows(); ++i) EXPECT_NEAR(c.row(i).norm(), 100, 0.1);
  EXPECT_NEAR(polygon_perimeter(c), 200 * M_PI, 1e-3 * 200 * M_PI);
}

}  // namespace
}  // namespace sartor::modeling
