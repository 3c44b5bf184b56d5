#include "modeling/garment/triangulate.h"

#include <gtest/gtest.h>

#include <random>

#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

TEST(BowyerWatson, triangulation_is_delaunay_and_complete) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0, 100);
  Points2 p(300, 2);
  for (int i = 0; i < p.rows(); ++i) p.row(i) << u(rng), u(rng);
  const Faces f = bowyer_watson(p);
  // Euler: 2n - 2 - h triangles for n points with h on the hull.
  const int h = int(convex_hull(p).rows());
  EXPECT_EQ(f.rows(), 2 * p.rows() - 2 - h);
  double area = 0;
  for (int t = 0; t < f.rows(); ++t) {
    const Vec2 a = p.row(f(t, 0)), b = p.row(f(t, 1)), c = p.row(f(t, 2));
    const double cross = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    ASSERT_GT(cross, 0) << "triangle " << t << " is not counter-clockwise";
    area += 0.5 * cross;
    // Empty circumcircle.
    const double d =
        2 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
    const Vec2 o((a.squaredNorm() * (b.y() - c.y()) + b.squaredNorm() * (c.y() - a.y()) +
                  c.squaredNorm() * (a.y() - b.y())) /
                     d,
                 (a.squaredNorm() * (c.x() - b.x()) + b.squaredNorm() * (a.x() - c.x()) +
                  c.squaredNorm() * (b.x() - a.x())) /
                     d);
    const double r2 = (a - o).squaredNorm();
    for (int i = 0; i < p.rows(); ++i)
      ASSERT_GE((p.row(i).transpose() - o).squaredNorm(), r2 * (1 - 1e-9))
          << "point " << i << " in triangle " << t;
  }
  EXPECT_NEAR(area, polygon_area(convex_hull(p)), 1e-6);
}

// An L-shaped piece: boundary every 2 mm, interior grid every 5 mm.
struct LShape {
  Points2 boundary, interior;
  LShape() {
    const std::vector<Vec2> corners{{0, 0}, {60, 0}, {60, 30}, {30, 30}, {30, 60}, {0, 60}};
    std::vector<Vec2> b;
    for (std::size_t i = 0; i < corners.size(); ++i) {
      const Vec2 a = corners[i], c = corners[(i + 1) % corners.size()];
      const int n = int(std::round((c - a).norm() / 2));
      for (int k = 0; k < n; ++k) b.push_back(a + (c - a) * double(k) / n);
    }
    boundary.resize(b.size(), 2);
    for (std::size_t i = 0; i < b.size(); ++i) boundary.row(i) = b[i].transpose();
    std::vector<Vec2> in;
    for (int x = 5; x < 60; x += 5)
      for (int y = 5; y < 60; y += 5)
        if (x < 30 - 2 || y < 30 - 2) in.emplace_back(x + 0.01 * (y % 3), y + 0.01 * (x % 7));
    interior.resize(in.size(), 2);
    for (std::size_t i = 0; i < in.size(); ++i) interior.row(i) = in[i].transpose();
  }
};

TEST(TriangulatePiece, l_shape_keeps_its_boundary_and_area) {
  const LShape l;
  const PieceTriangulation t = triangulate_piece("L", l.boundary, l.interior, {});
  EXPECT_EQ(t.boundary_count, l.boundary.rows());
  EXPECT_GT(t.removed_outside, 0);  // the notch of the L lies inside the hull
  double area = 0;
  for (int f = 0; f < t.faces.rows(); ++f) {
    const Vec2 a = t.points.row(t.faces(f, 0)), b = t.points.row(t.faces(f, 1)),
               c = t.points.row(t.faces(f, 2));
    area += 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
  }
  EXPECT_NEAR(area, 60 * 60 - 30 * 30, 1e-6);
  // Boundary points never move; fixed interior points neither.
  for (int i = 0; i < l.boundary.rows(); ++i) EXPECT_EQ(t.points.row(i), l.boundary.row(i));
}

TEST(TriangulatePiece, smoothing_respects_locks) {
  const LShape l;
  std::vector<VertexLock> locks(l.interior.rows(), VertexLock::free);
  locks[0] = VertexLock::fixed;
  locks[1] = VertexLock::vertical_only;
  const PieceTriangulation t =
      triangulate_piece("L", l.boundary, l.interior, locks, {.smoothing_iterations = 5});
  const int nb = t.boundary_count;
  EXPECT_EQ(t.points.row(nb), l.interior.row(0));
  EXPECT_EQ(t.points(nb + 1, 0), l.interior(1, 0));
  // The free points moved (the jittered grid is pulled straight).
  double moved = 0;
  for (int i = 2; i < l.interior.rows(); ++i)
    moved += (t.points.row(nb + i) - l.interior.row(i)).norm();
  EXPECT_GT(moved, 0.01);
}

TEST(TriangulatePiece, a_point_across_the_boundary_is_reported) {
  Points2 square(4, 2);
  square << 0, 0, 100, 0, 100, 100, 0, 100;
  Points2 inside(1, 2);
  inside << 50, -1;  // just outside the bottom edge: that edge is no longer Delaunay
  EXPECT_TRUE(test::throws_with<SolverError>(
      [&] { triangulate_piece("square", square, inside, {}); }, {"square", "lost boundary edge"}));
}

}  // namespace
}  // namespace sartor::modeling
