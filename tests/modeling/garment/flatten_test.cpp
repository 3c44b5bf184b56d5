#include "modeling/garment/flatten.h"

#include <gtest/gtest.h>

#include <cmath>

#include "modeling/garment/make_garment.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

// A grid patch of #nu by #nv vertices mapped by f(u, v) -> 3D, with its
// parameter coordinates as the initial 2D map.
struct Patch {
  TriMesh mesh;
  Points2 uv;
};
template <typename F>
Patch grid_patch(int nu, int nv, double du, double dv, F&& f) {
  Patch p;
  p.mesh.vertices.resize(nu * nv, 3);
  p.uv.resize(nu * nv, 2);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      p.mesh.vertices.row(j * nu + i) = f(i * du, j * dv).transpose();
      p.uv.row(j * nu + i) << i * du, j * dv;
    }
  p.mesh.faces.resize(2 * (nu - 1) * (nv - 1), 3);
  int k = 0;
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i + 1 < nu; ++i) {
      const int a = j * nu + i;
      p.mesh.faces.row(k++) << a, a + 1, a + nu + 1;
      p.mesh.faces.row(k++) << a, a + nu + 1, a + nu;
    }
  return p;
}

// A 120 x 120 mm patch of a sphere of radius R (6 mm grid), centred on its pole.
Patch spherical_cap(double R) {
  return grid_patch(21, 21, 6, 6, [&](double u, double v) {
    const double x = u - 60, y = v - 60;
    return Vec3(x, y, std::sqrt(R * R - x * x - y * y));
  });
}

TEST(FlattenPiece, a_cylinder_patch_flattens_without_strain) {
  const double r = 150;
  // Half way round a cylinder, 300 mm tall; the initial map is squashed by 20%.
  Patch p = grid_patch(31, 21, M_PI * r / 30, 15, [&](double u, double v) {
    return Vec3(r * std::cos(u / r), r * std::sin(u / r), v);
  });
  p.uv.col(0) *= 0.8;
  const FlattenResult f = flatten_piece(p.mesh, p.uv);
  EXPECT_LT(f.strain.rms, 1e-3);
  EXPECT_LT(f.strain.max, 5e-3);
  EXPECT_LT(f.strain.area_change, 1e-3);
  EXPECT_EQ(f.strain.folded, 0);
  // The squashed start has 20% strain; the metric sees it.
  EXPECT_GT(flatten_strain(p.mesh, p.uv).max, 0.15);
}

TEST(FlattenPiece, a_spherical_cap_cannot_flatten_without_strain) {
  Patch p = spherical_cap(120);
  const FlattenResult f = flatten_piece(p.mesh, p.uv);
  EXPECT_GT(f.strain.max, 0.01);  // doubly curved: a dart would be needed
  EXPECT_EQ(f.strain.folded, 0);
}

TEST(FlattenPiece, length_constraints_hold_exactly_on_a_doubly_curved_patch) {
  Patch p = spherical_cap(120);
  // The bottom and left edges of the cap, each asked for its 3D length; the
  // top edge asked for 5% more than its 3D length.
  auto chain = [&](int first, int step, double scale) {
    LengthConstraint c;
    double l3 = 0;
    for (int i = 0; i + 1 < 21; ++i) {
      const int a = first + i * step, b = first + (i + 1) * step;
      c.edges.push_back({a, b});
      l3 += (p.mesh.vertices.row(a) - p.mesh.vertices.row(b)).norm();
    }
    c.length_mm = scale * l3;
    return c;
  };
  const std::vector<LengthConstraint> lengths{chain(0, 1, 1.0), chain(0, 21, 1.0),
                                              chain(20 * 21, 1, 1.05)};
  auto length_2d = [&](const Points2& uv, const LengthConstraint& c) {
    double l = 0;
    for (const auto& [a, b] : c.edges) l += (uv.row(a) - uv.row(b)).norm();
    return l;
  };
  const FlattenResult plain = flatten_piece(p.mesh, p.uv, {.minimax_rounds = 0});
  const FlattenResult held = flatten_piece(p.mesh, p.uv, {.minimax_rounds = 0}, lengths);
  for (const auto& c : lengths) EXPECT_NEAR(length_2d(held.uv, c), c.length_mm, 1e-3);
  EXPECT_LT(held.length_error_mm, 1e-3);
  // Without the constraints the stretched top edge is far from its target.
  EXPECT_GT(std::abs(length_2d(plain.uv, lengths[2]) - lengths[2].length_mm), 5.0);
  EXPECT_EQ(held.strain.folded, 0);
}

TEST(FlattenPiece, reweighting_lowers_the_largest_strain) {
  Patch p = spherical_cap(150);
  const FlattenResult plain = flatten_piece(p.mesh, p.uv, {.minimax_rounds = 0});
  const FlattenResult minimax = flatten_piece(p.mesh, p.uv, {.minimax_rounds = 3});
  EXPECT_LT(minimax.strain.max, 0.9 * plain.strain.max);
  EXPECT_EQ(minimax.strain.folded, 0);
}

TEST(MeshSliceGirth, cylinder_slice_is_its_polygon_perimeter) {
  const TriMesh c = test::cylinder(100, 200, 64, 10, false);
  const double polygon = 64 * 2 * 100 * std::sin(M_PI / 64);
  EXPECT_NEAR(mesh_slice_girth(c, 100), polygon, 1e-6);
  EXPECT_NEAR(mesh_slice_girth(c, 33.3), polygon, 1e-6);
  EXPECT_EQ(mesh_slice_girth(c, 500), 0);
}

}  // namespace
}  // namespace sartor::modeling
