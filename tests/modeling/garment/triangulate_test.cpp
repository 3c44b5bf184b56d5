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
      triangulate_piece("L", l.boundary, l.interior, locks, {}, {.smoothing_iterations = 5});
  const int nb = t.boundary_count;
  EXPECT_EQ(t.points.row(nb), l.interior.row(0));
  EXPECT_EQ(t.points(nb + 1, 0), l.interior(1, 0));
  // The free points moved (the jittered grid is pulled straight).
  double moved = 0;
  for (int i = 2; i < l.interior.rows(); ++i)
    moved += (t.points.row(nb + i) - l.interior.row(i)).norm();
  EXPECT_GT(moved, 0.01);
}

TEST(TriangulatePiece, a_point_outside_the_boundary_is_reported) {
  Points2 square(4, 2);
  square << 0, 0, 100, 0, 100, 100, 0, 100;
  Points2 outside(1, 2);
  outside << 50, -1;
  EXPECT_TRUE(
      test::throws_with<SolverError>([&] { triangulate_piece("square", square, outside, {}); },
                                     {"square", "interior point 4 outside the boundary"}));
}

double signed_area(const PieceTriangulation& t) {
  double area = 0;
  for (int f = 0; f < t.faces.rows(); ++f) {
    const Vec2 a = t.points.row(t.faces(f, 0)), b = t.points.row(t.faces(f, 1)),
               c = t.points.row(t.faces(f, 2));
    area += 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
  }
  return area;
}

bool has_edge(const PieceTriangulation& t, int a, int b) {
  for (int f = 0; f < t.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = t.faces(f, k), v = t.faces(f, (k + 1) % 3);
      if ((u == a && v == b) || (u == b && v == a)) return true;
    }
  return false;
}

TEST(TriangulatePiece, keeps_a_boundary_edge_an_interior_point_comes_close_to) {
  // The bottom edge's diametral circle holds the interior point, so the plain
  // Delaunay mesh has no bottom edge; edge recovery puts it back.
  Points2 square(4, 2);
  square << 0, 0, 100, 0, 100, 100, 0, 100;
  Points2 inside(2, 2);
  inside << 50, 0.5, 40, 60;
  const Faces plain = bowyer_watson((Points2(6, 2) << square, inside).finished());
  bool plain_has_bottom = false;
  for (int f = 0; f < plain.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      plain_has_bottom = plain_has_bottom || (plain(f, k) == 0 && plain(f, (k + 1) % 3) == 1);
  ASSERT_FALSE(plain_has_bottom);
  const PieceTriangulation t =
      triangulate_piece("square", square, inside, {}, {}, {.smoothing_iterations = 0});
  EXPECT_GE(t.recovered_edges, 1);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(has_edge(t, i, (i + 1) % 4)) << "boundary edge " << i;
  EXPECT_NEAR(signed_area(t), 100 * 100, 1e-6);
}

TEST(TriangulatePiece, no_triangle_crosses_a_segment_row) {
  // A jittered grid with one straight row at y = 31 whose neighbouring points
  // are joined by segments; the grid's rows next to it sit 0.4 mm away, so the
  // plain Delaunay mesh has edges across it.
  const LShape l;
  std::vector<Vec2> in;
  for (int i = 0; i < l.interior.rows(); ++i) {
    const Vec2 q = l.interior.row(i).transpose();
    if (std::abs(q.y() - 30) > 1 && std::abs(q.y() - 35) > 1) in.push_back(q);
  }
  const int first_row = int(in.size());
  for (int x = 5; x < 30; x += 5) in.emplace_back(x, 31.0);
  for (int x = 3; x < 30; x += 5) in.emplace_back(x + 0.3, 31.4 + 0.05 * (x % 3));
  for (int x = 3; x < 30; x += 5) in.emplace_back(x + 0.2, 30.6 - 0.05 * (x % 4));
  Points2 interior(in.size(), 2);
  for (std::size_t i = 0; i < in.size(); ++i) interior.row(i) = in[i].transpose();
  const int nb = int(l.boundary.rows());
  std::vector<std::pair<int, int>> row;
  for (int k = 0; k + 1 < 5; ++k) row.emplace_back(nb + first_row + k, nb + first_row + k + 1);
  std::vector<VertexLock> locks(in.size(), VertexLock::free);
  for (int k = 0; k < 5; ++k) locks[first_row + k] = VertexLock::fixed;
  const PieceTriangulation t = triangulate_piece("L", l.boundary, interior, locks, row);
  EXPECT_GE(t.recovered_edges, 1);
  for (const auto& [a, b] : row) EXPECT_TRUE(has_edge(t, a, b)) << a << "-" << b;
  // Inside the row's span every triangle lies on one side of it.
  for (int f = 0; f < t.faces.rows(); ++f) {
    bool above = false, below = false;
    Vec2 c = Vec2::Zero();
    for (int k = 0; k < 3; ++k) {
      const Vec2 q = t.points.row(t.faces(f, k)).transpose();
      above = above || q.y() > 31 + 1e-9;
      below = below || q.y() < 31 - 1e-9;
      c += q / 3;
    }
    if (c.x() > 5 && c.x() < 25) {
      EXPECT_FALSE(above && below) << "triangle " << f << " crosses the row";
    }
  }
  EXPECT_NEAR(signed_area(t), 60 * 60 - 30 * 30, 1e-6);
}

TEST(TriangulatePiece, crossing_segments_are_reported) {
  Points2 square(4, 2);
  square << 0, 0, 100, 0, 100, 100, 0, 100;
  Points2 inside(4, 2);
  inside << 20, 50, 80, 50, 50, 20, 50, 80;
  EXPECT_TRUE(test::throws_with<SolverError>(
      [&] {
        triangulate_piece("square", square, inside, {}, {{4, 5}, {6, 7}});
      },
      {"square", "crosses constraint"}));
}

}  // namespace
}  // namespace sartor::modeling
