#include "modeling/body/check_mesh.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

constexpr double kPi = std::numbers::pi;

using test::box;
using test::cylinder;
using test::icosphere;
using test::make_mesh;
using test::merge;
using test::torus;

TriMesh drop_face(const TriMesh& m, Eigen::Index k) {
  TriMesh out = m;
  out.faces.resize(m.faces.rows() - 1, 3);
  for (Eigen::Index i = 0, r = 0; i < m.faces.rows(); ++i)
    if (i != k) out.faces.row(r++) = m.faces.row(i);
  return out;
}

// Two triangles as one mesh with six distinct vertices.
int crossings(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
  return check_mesh(make_mesh({a[0], a[1], a[2], b[0], b[1], b[2]}, {{0, 1, 2}, {3, 4, 5}}))
      .self_intersections;
}

void expect_valid_closed(const MeshCheck& c) {
  EXPECT_TRUE(c.is_closed);
  EXPECT_TRUE(c.is_manifold);
  EXPECT_TRUE(c.is_consistently_oriented);
  EXPECT_EQ(c.boundary_edges, 0);
  EXPECT_EQ(c.nonmanifold_edges, 0);
  EXPECT_EQ(c.nonmanifold_vertices, 0);
  EXPECT_EQ(c.self_intersections, 0);
  EXPECT_TRUE(c.checked_self_intersections);
}

TEST(CheckMesh, a_sphere_is_a_closed_manifold_of_genus_zero) {
  const auto c = check_mesh(icosphere(100, 4));
  expect_valid_closed(c);
  EXPECT_EQ(c.euler_characteristic, 2);
  // The inscribed polyhedron falls short of the sphere by under 0.5%.
  const double volume = 4.0 / 3 * kPi * 1e6, area = 4 * kPi * 1e4;
  EXPECT_LT(c.volume_mm3, volume);
  EXPECT_GT(c.volume_mm3, 0.995 * volume);
  EXPECT_LT(c.area_mm2, area);
  EXPECT_GT(c.area_mm2, 0.995 * area);
}

TEST(CheckMesh, box_volume_and_area_are_exact) {
  TriMesh b = box(Vec3::Zero(), Vec3(100, 200, 300));
  b.vertices.rowwise() += Eigen::RowVector3d(1e4, -2e4, 5e3);  // far from the origin
  const auto c = check_mesh(b);
  expect_valid_closed(c);
  EXPECT_EQ(c.euler_characteristic, 2);
  EXPECT_NEAR(c.volume_mm3, 6e6, 1e-6);
  EXPECT_NEAR(c.area_mm2, 2 * (100.0 * 200 + 200.0 * 300 + 100.0 * 300), 1e-6);
}

TEST(WindingNumber, is_one_inside_a_closed_mesh_and_zero_outside) {
  TriMesh b = box(Vec3::Zero(), Vec3(100, 200, 300));
  EXPECT_NEAR(winding_number(b, Vec3(50, 100, 150)), 1.0, 1e-9);
  EXPECT_NEAR(winding_number(b, Vec3(99, 1, 299)), 1.0, 1e-9);
  EXPECT_NEAR(winding_number(b, Vec3(101, 100, 150)), 0.0, 1e-9);
  EXPECT_NEAR(winding_number(b, Vec3(-500, 900, -40)), 0.0, 1e-9);
  b.faces.col(1).swap(b.faces.col(2));  // turned inwards
  EXPECT_NEAR(winding_number(b, Vec3(50, 100, 150)), -1.0, 1e-9);
}

TEST(CheckMesh, inward_faces_give_negative_volume) {
  TriMesh b = box(Vec3::Zero(), Vec3(100, 200, 300));
  b.faces.col(1).swap(b.faces.col(2));
  const auto c = check_mesh(b);
  EXPECT_TRUE(c.is_consistently_oriented);
  EXPECT_NEAR(c.volume_mm3, -6e6, 1e-6);
}

TEST(CheckMesh, one_flipped_face_breaks_the_orientation) {
  TriMesh s = icosphere(100, 2);
  std::swap(s.faces(7, 1), s.faces(7, 2));
  const auto c = check_mesh(s);
  EXPECT_TRUE(c.is_closed);
  EXPECT_TRUE(c.is_manifold);
  EXPECT_FALSE(c.is_consistently_oriented);
  EXPECT_EQ(c.euler_characteristic, 2);
}

TEST(CheckMesh, cylinders_open_and_capped) {
  const auto open = check_mesh(cylinder(50, 200, 32, 8, false));
  EXPECT_FALSE(open.is_closed);
  EXPECT_TRUE(open.is_manifold);
  EXPECT_TRUE(open.is_consistently_oriented);
  EXPECT_EQ(open.boundary_edges, 64);
  EXPECT_EQ(open.euler_characteristic, 0);
  EXPECT_EQ(open.self_intersections, 0);

  const auto closed = check_mesh(cylinder(50, 200, 32, 8, true));
  expect_valid_closed(closed);
  EXPECT_EQ(closed.euler_characteristic, 2);
  const double polygon = 0.5 * 32 * 50 * 50 * std::sin(2 * kPi / 32);
  EXPECT_NEAR(closed.volume_mm3, polygon * 200, 1e-6 * polygon * 200);
}

TEST(CheckMesh, a_torus_has_euler_characteristic_zero) {
  const auto c = check_mesh(torus(100, 30, 48, 24));
  expect_valid_closed(c);
  EXPECT_EQ(c.euler_characteristic, 0);
  EXPECT_NEAR(c.volume_mm3, 2 * kPi * kPi * 100 * 30 * 30, 0.02 * 2 * kPi * kPi * 100 * 900);
}

TEST(CheckMesh, a_hole_leaves_a_boundary) {
  const auto c = check_mesh(drop_face(icosphere(100, 3), 17));
  EXPECT_FALSE(c.is_closed);
  EXPECT_TRUE(c.is_manifold);
  EXPECT_TRUE(c.is_consistently_oriented);
  EXPECT_EQ(c.boundary_edges, 3);
  EXPECT_EQ(c.euler_characteristic, 1);
}

TEST(CheckMesh, a_bow_tie_is_not_vertex_manifold) {
  // Two triangles sharing only vertex 0.
  const auto tie = check_mesh(make_mesh(
      {{0, 0, 0}, {10, 5, 0}, {10, -5, 0}, {-10, 5, 0}, {-10, -5, 0}}, {{0, 1, 2}, {0, 4, 3}}));
  EXPECT_FALSE(tie.is_manifold);
  EXPECT_FALSE(tie.is_closed);
  EXPECT_EQ(tie.nonmanifold_edges, 0);
  EXPECT_EQ(tie.nonmanifold_vertices, 1);
  EXPECT_EQ(tie.boundary_edges, 6);
  EXPECT_EQ(tie.euler_characteristic, 1);
  EXPECT_EQ(tie.self_intersections, 0);  // they share a vertex, so they never count

  // Two closed tetrahedra touching at a vertex: closed but not manifold.
  const std::vector<Vec3> v = {{0, 0, 0},   {10, 0, 0},  {0, 10, 0}, {0, 0, 10},
                               {-10, 0, 0}, {0, -10, 0}, {0, 0, -10}};
  const auto tets = check_mesh(make_mesh(
      v, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {0, 4, 5}, {0, 6, 4}, {0, 5, 6}, {4, 6, 5}}));
  EXPECT_TRUE(tets.is_closed);
  EXPECT_FALSE(tets.is_manifold);
  EXPECT_TRUE(tets.is_consistently_oriented);
  EXPECT_EQ(tets.nonmanifold_vertices, 1);
  EXPECT_EQ(tets.euler_characteristic, 7 - 12 + 8);
  EXPECT_NEAR(tets.volume_mm3, 2 * 1000.0 / 6, 1e-9);
}

TEST(CheckMesh, three_faces_on_an_edge_are_not_edge_manifold) {
  const auto c = check_mesh(make_mesh({{0, 0, 0}, {0, 0, 10}, {10, 0, 5}, {-5, 8, 5}, {-5, -8, 5}},
                                      {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}));
  EXPECT_EQ(c.nonmanifold_edges, 1);
  EXPECT_FALSE(c.is_manifold);
  EXPECT_FALSE(c.is_closed);
  EXPECT_FALSE(c.is_consistently_oriented);
  EXPECT_EQ(c.boundary_edges, 6);
}

TEST(CheckMesh, unreferenced_vertices_do_not_count) {
  TriMesh b = box(Vec3::Zero(), Vec3(10, 10, 10));
  b.vertices.conservativeResize(10, 3);
  b.vertices.bottomRows(2).setConstant(50);
  const auto c = check_mesh(b);
  EXPECT_EQ(c.euler_characteristic, 2);
  EXPECT_NEAR(c.volume_mm3, 1000, 1e-9);
}

TEST(CheckMesh, interpenetrating_spheres_intersect_along_a_circle) {
  // Radius 100, centres 100 apart: they cross on a circle of radius 86.6 mm
  // (544 mm round). Edges are ~7.5 mm, so over 72 faces of each sphere cross
  // it, each in at least one intersecting pair.
  const auto c = check_mesh(merge(icosphere(100, 4), icosphere(100, 4, Vec3(100, 0, 0))));
  EXPECT_TRUE(c.is_closed);
  EXPECT_TRUE(c.is_manifold);
  EXPECT_EQ(c.euler_characteristic, 4);
  std::cout << "interpenetrating spheres: " << c.self_intersections << " pairs\n";
  EXPECT_GT(c.self_intersections, 72);
  EXPECT_LT(c.self_intersections, 2000);

  const auto apart = check_mesh(merge(icosphere(100, 3), icosphere(100, 3, Vec3(201, 0, 0))));
  EXPECT_EQ(apart.self_intersections, 0);

  CheckMeshOptions quick;
  quick.find_self_intersections = false;
  const auto skipped =
      check_mesh(merge(icosphere(100, 3), icosphere(100, 3, Vec3(100, 0, 0))), quick);
  EXPECT_FALSE(skipped.checked_self_intersections);
  EXPECT_EQ(skipped.self_intersections, 0);
  EXPECT_NE(skipped.brief_report().find("not searched"), std::string::npos);
}

TEST(CheckMesh, a_duplicated_surface_intersects_itself_everywhere) {
  // The same positions under other indices: every face meets its copy (coplanar).
  const TriMesh s = icosphere(100, 2);
  const auto c = check_mesh(merge(s, s));
  EXPECT_GE(c.self_intersections, static_cast<int>(s.faces.rows()));
}

TEST(CheckMesh, triangle_pairs) {
  using T = std::array<Vec3, 3>;
  const T base = {Vec3(0, 0, 0), Vec3(10, 0, 0), Vec3(0, 10, 0)};
  // Crossing: a vertical triangle through the base's interior.
  EXPECT_EQ(crossings(base, {Vec3(2, 2, -5), Vec3(3, 3, 5), Vec3(2, 3, 5)}), 1);
  // Only an edge pierces the other triangle (no vertex of either inside the other).
  EXPECT_EQ(crossings(base, {Vec3(2, 2, -5), Vec3(2, 2, 5), Vec3(30, 30, 0)}), 1);
  // Above the plane, and beside the triangle in its plane's line of sight.
  EXPECT_EQ(crossings(base, {Vec3(2, 2, 0.001), Vec3(3, 3, 5), Vec3(2, 3, 5)}), 0);
  EXPECT_EQ(crossings(base, {Vec3(8, 8, -5), Vec3(8, 8, 5), Vec3(9, 9, 5)}), 0);
  // Touching: a vertex on the base's interior, and an edge on its edge.
  EXPECT_EQ(crossings(base, {Vec3(2, 2, 0), Vec3(3, 3, 5), Vec3(2, 3, 5)}), 1);
  EXPECT_EQ(crossings(base, {Vec3(5, 0, 0), Vec3(5, 0, 5), Vec3(5, -5, 5)}), 1);
  // Coplanar: overlapping, one inside the other, and apart.
  EXPECT_EQ(crossings(base, {Vec3(5, 5, 0), Vec3(-5, 5, 0), Vec3(5, -5, 0)}), 1);
  EXPECT_EQ(crossings(base, {Vec3(1, 1, 0), Vec3(3, 1, 0), Vec3(1, 3, 0)}), 1);
  EXPECT_EQ(crossings(base, {Vec3(6, 6, 0), Vec3(16, 6, 0), Vec3(6, 16, 0)}), 0);
  // Parallel planes.
  EXPECT_EQ(crossings(base, {Vec3(0, 0, 1), Vec3(10, 0, 1), Vec3(0, 10, 1)}), 0);
  // The order of the two triangles does not matter.
  EXPECT_EQ(crossings({Vec3(2, 2, -5), Vec3(3, 3, 5), Vec3(2, 3, 5)}, base), 1);
}

TEST(CheckMesh, random_triangle_pairs_agree_with_separating_axes) {
  // Two (non-coplanar) triangles are apart exactly when one of 11 axes, the two
  // normals and the 9 edge-edge cross products, separates their projections.
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> u(-10, 10);
  int crossed = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::array<Vec3, 3> a, b;
    for (auto& p : a) p = Vec3(u(gen), u(gen), u(gen));
    for (auto& p : b) p = Vec3(u(gen), u(gen), u(gen));
    const int got = crossings(a, b);
    // A separating axis among the face normals and edge-edge cross products
    // proves the pair apart (separating axis theorem for two triangles).
    std::vector<Vec3> axes = {(a[1] - a[0]).cross(a[2] - a[0]), (b[1] - b[0]).cross(b[2] - b[0])};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        axes.push_back((a[(i + 1) % 3] - a[i]).cross(b[(j + 1) % 3] - b[j]));
    bool separated = false;
    for (const auto& ax : axes) {
      if (ax.squaredNorm() < 1e-12) continue;
      double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
      for (const auto& p : a) amin = std::min(amin, ax.dot(p)), amax = std::max(amax, ax.dot(p));
      for (const auto& p : b) bmin = std::min(bmin, ax.dot(p)), bmax = std::max(bmax, ax.dot(p));
      separated |= amax < bmin || bmax < amin;
    }
    ASSERT_EQ(got, separated ? 0 : 1) << "trial " << trial;
    crossed += got;
  }
  EXPECT_GT(crossed, 100);  // both outcomes exercised
}

TEST(CheckMesh, brief_report_names_the_findings) {
  const auto c = check_mesh(drop_face(icosphere(100, 2), 0));
  const std::string r = c.brief_report();
  EXPECT_NE(r.find("open"), std::string::npos);
  EXPECT_NE(r.find("V-E+F = 1"), std::string::npos);
  EXPECT_NE(r.find("3 boundary"), std::string::npos);
  EXPECT_NE(r.find("0 self-intersecting"), std::string::npos);
  EXPECT_EQ(r.find('\n'), std::string::npos);
}

TEST(CheckMesh, rejects_faces_that_refer_to_missing_vertices) {
  TriMesh b = box(Vec3::Zero(), Vec3(1, 1, 1));
  b.faces(3, 2) = 8;
  EXPECT_THROW(check_mesh(b), InvalidInputError);
  b.faces(3, 2) = -1;
  EXPECT_THROW(check_mesh(b), InvalidInputError);
  const auto empty = check_mesh(TriMesh{});
  EXPECT_FALSE(empty.is_closed);
  EXPECT_EQ(empty.euler_characteristic, 0);
}

TEST(CheckMesh, handles_a_20k_face_mesh) {
  const TriMesh s = icosphere(300, 5);  // 20,480 faces
  const auto t0 = std::chrono::steady_clock::now();
  const auto c = check_mesh(s);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "check_mesh on " << s.faces.rows() << " faces: " << ms << " ms\n";
  expect_valid_closed(c);
}

// ---- the MakeHuman body from the shared data -----------------------------------------

TEST(CheckMesh, the_makehuman_body_is_a_closed_sphere_like_surface) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const auto c = check_mesh(read_mesh(data / "makehuman" / "mh_dev00_female.obj"));
  std::cout << c.brief_report() << "\n";
  EXPECT_TRUE(c.is_closed);
  EXPECT_TRUE(c.is_manifold);
  EXPECT_TRUE(c.is_consistently_oriented);
  EXPECT_EQ(c.euler_characteristic, 2);
  EXPECT_GT(c.volume_mm3, 30e6);  // 30 to 150 litres
  EXPECT_LT(c.volume_mm3, 150e6);
  EXPECT_LT(c.self_intersections, 100);  // a few where skin folds touch, at most
}

}  // namespace
}  // namespace sartor::modeling
