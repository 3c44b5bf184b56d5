#include "modeling/body/build_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "modeling/body/check_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "tests/helpers.h"
#include "tests/modeling/body/fifty_bodies.h"

namespace sartor::modeling {
namespace {

// Builds each body of one shard of the 50 and checks its mesh against the fixed
// template and for validity (closed, manifold, oriented, genus 0, outward).
void check_shard(int shard, int shards) {
  const BodyTemplate& tmpl = BodyTemplate::builtin();
  test::for_each_shard_body(shard, shards, [&](const SynthesisResult& body) {
    ASSERT_NO_THROW(validate_model(builtin_topology(), body.model));
    const TriMesh mesh = build_mesh(body.model);

    // The fixed topology: one template, so identical connectivity for every body.
    EXPECT_EQ(mesh.vertices.rows(), tmpl.vertex_count());
    ASSERT_EQ(mesh.faces.rows(), tmpl.faces().rows());
    EXPECT_TRUE(mesh.faces == tmpl.faces()) << "face array differs from the template's";
    EXPECT_TRUE(mesh.vertices.allFinite());

    const MeshCheck check = check_mesh(mesh, {.find_self_intersections = false});
    EXPECT_TRUE(check.is_closed) << check.brief_report();
    EXPECT_TRUE(check.is_manifold) << check.brief_report();
    EXPECT_TRUE(check.is_consistently_oriented) << check.brief_report();
    EXPECT_EQ(check.euler_characteristic, 2) << check.brief_report();
    EXPECT_EQ(check.boundary_edges, 0);
    EXPECT_EQ(check.nonmanifold_edges, 0);
    EXPECT_EQ(check.nonmanifold_vertices, 0);
    EXPECT_GT(check.volume_mm3, 0) << "faces point inwards: " << check.brief_report();
    // A plausible adult: 20 to 300 litres.
    EXPECT_GT(check.volume_mm3, 2e7) << check.brief_report();
    EXPECT_LT(check.volume_mm3, 3e8) << check.brief_report();
  });
}

// Searches each body of one shard for self-intersections and lists every body
// that has any. None may: where the rings' surface passes through itself (the
// armhole band against a deep chest, the tilted shoulder and neck rings, a thigh
// against a deep, low buttock; bench_synth --detail 2 counts those on the raw ring
// surface), build_mesh untangles it.
constexpr int kMaxIntersectingPerShard = 0;
void check_shard_self_intersections(int shard, int shards) {
  const auto& cases = test::fifty_body_cases();
  const std::vector<int> checked = test::shard_indices(shard, shards);
  std::vector<std::string> intersecting;
  for (const int i : checked) {
    const auto& c = cases[i];
    const FeatureModel model = test::synthesize_case(c).model;
    const TriMesh mesh = build_mesh(model);
    const MeshCheck check = check_mesh(mesh);
    EXPECT_TRUE(check.checked_self_intersections);
    // Untangling is local: a few creases (at most 5% of the vertices), never a part
    // of the body.
    const TriMesh raw = assemble_ring_mesh(evaluate_rings(model));
    int moved = 0;
    for (Eigen::Index v = 0; v < raw.vertices.rows(); ++v) moved += raw.vertices.row(v) != mesh.vertices.row(v);
    EXPECT_LE(moved, raw.vertices.rows() / 20) << c.label << ": untangling moved " << moved << " vertices";
    if (moved > 0) std::cout << "[ untangled ] " << c.label << ": " << moved << " vertices moved\n";
    if (check.self_intersections != 0)
      intersecting.push_back(c.label + ": " + std::to_string(check.self_intersections) +
                             " intersecting face pairs");
  }
  for (const auto& s : intersecting) std::cout << "[ self-intersections ] " << s << "\n";
  EXPECT_LE(int(intersecting.size()), kMaxIntersectingPerShard)
      << intersecting.size() << " of " << checked.size()
      << " bodies in this shard intersect themselves (listed above)";
}

TEST(BuildMesh, fifty_bodies_shard_1_of_4_are_valid_on_the_template) { check_shard(0, 4); }
TEST(BuildMesh, fifty_bodies_shard_2_of_4_are_valid_on_the_template) { check_shard(1, 4); }
TEST(BuildMesh, fifty_bodies_shard_3_of_4_are_valid_on_the_template) { check_shard(2, 4); }
TEST(BuildMesh, fifty_bodies_shard_4_of_4_are_valid_on_the_template) { check_shard(3, 4); }

TEST(BuildMesh, fifty_bodies_shard_1_of_4_have_no_self_intersections) {
  check_shard_self_intersections(0, 4);
}
TEST(BuildMesh, fifty_bodies_shard_2_of_4_have_no_self_intersections) {
  check_shard_self_intersections(1, 4);
}
TEST(BuildMesh, fifty_bodies_shard_3_of_4_have_no_self_intersections) {
  check_shard_self_intersections(2, 4);
}
TEST(BuildMesh, fifty_bodies_shard_4_of_4_have_no_self_intersections) {
  check_shard_self_intersections(3, 4);
}

TEST(BuildMesh, fifty_body_cases_cover_both_sexes_and_the_abduction_range) {
  const auto& cases = test::fifty_body_cases();
  ASSERT_EQ(int(cases.size()), 50);
  int female = 0;
  double lo = 1e9, hi = -1e9;
  for (const auto& c : cases) {
    female += c.person.sex == Sex::female;
    lo = std::min(lo, c.arm_abduction_deg), hi = std::max(hi, c.arm_abduction_deg);
  }
  EXPECT_EQ(female, 25);
  EXPECT_DOUBLE_EQ(lo, 15);
  EXPECT_DOUBLE_EQ(hi, 45);
}

TEST(BuildMesh, mesh_rings_and_openmesh_agree) {
  const auto& c = test::fifty_body_cases()[0];
  const FeatureModel model = test::synthesize_case(c).model;
  const TriMesh a = build_mesh(model);
  const TriMesh b = assemble_mesh(evaluate_rings(model));
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.faces, b.faces);
  const OMesh om = build_openmesh(model);
  ASSERT_EQ(int(om.n_vertices()), int(a.vertices.rows()));
  ASSERT_EQ(int(om.n_faces()), int(a.faces.rows()));
  double worst = 0;
  for (auto vh : om.vertices()) {
    const auto p = om.point(vh);
    for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(p[j] - a.vertices(vh.idx(), j)));
  }
  EXPECT_EQ(worst, 0);
  // Same face i, same vertices (OpenMesh may rotate a face's vertex order).
  for (auto fh : om.faces()) {
    std::vector<int> got;
    for (auto vh : om.fv_range(fh)) got.push_back(vh.idx());
    ASSERT_EQ(got.size(), 3u);
    int match = -1;
    for (int r = 0; r < 3; ++r)
      if (got[r] == a.faces(fh.idx(), 0) && got[(r + 1) % 3] == a.faces(fh.idx(), 1) &&
          got[(r + 2) % 3] == a.faces(fh.idx(), 2))
        match = r;
    EXPECT_GE(match, 0) << "face " << fh.idx();
  }
  // Building twice gives the same positions.
  EXPECT_EQ(build_mesh(model).vertices, a.vertices);
}

// A closed sphere whose top vertex is pulled out through the bottom: its fan
// crosses the lower faces until untangle_mesh relaxes it back.
TEST(UntangleMesh, pulls_a_vertex_back_through_the_surface_and_moves_nothing_else) {
  TriMesh mesh = test::icosphere(100, 3);
  Eigen::Index top = 0;
  mesh.vertices.col(2).maxCoeff(&top);
  const Points before = mesh.vertices;
  mesh.vertices(top, 2) = -160;
  const int crossing = check_mesh(mesh).self_intersections;
  ASSERT_GT(crossing, 0);
  const UntangleReport rep = untangle_mesh(mesh);
  EXPECT_EQ(rep.initial_crossings, crossing);
  EXPECT_EQ(rep.final_crossings, 0);
  EXPECT_GT(rep.rounds, 0);
  const MeshCheck after = check_mesh(mesh);
  EXPECT_EQ(after.self_intersections, 0) << after.brief_report();
  EXPECT_TRUE(after.is_closed && after.is_manifold && after.is_consistently_oriented);
  EXPECT_TRUE(mesh.faces == test::icosphere(100, 3).faces);
  // Only the pole's fan and the faces it crossed near the bottom moved.
  int moved = 0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    if (mesh.vertices.row(v) == before.row(v)) continue;
    ++moved;
    if (v != top) {
      EXPECT_TRUE(before(v, 2) < -60 || before(v, 2) > 90) << "vertex " << v << " moved";
    }
  }
  EXPECT_EQ(moved, rep.moved_vertices);
  EXPECT_LT(moved, 40);
  EXPECT_GT(mesh.vertices(top, 2), -100) << "the pulled vertex came back inside";
}

TEST(UntangleMesh, leaves_a_clean_mesh_alone_and_refuses_a_bad_step) {
  TriMesh mesh = test::icosphere(100, 2);
  const Points before = mesh.vertices;
  const UntangleReport rep = untangle_mesh(mesh);
  EXPECT_EQ(rep.initial_crossings, 0);
  EXPECT_EQ(rep.rounds, 0);
  EXPECT_EQ(rep.moved_vertices, 0);
  EXPECT_EQ(mesh.vertices, before);
  EXPECT_THROW(untangle_mesh(mesh, 0.0), InvalidInputError);
  EXPECT_THROW(untangle_mesh(mesh, 1.5), InvalidInputError);
}

TEST(BuildMesh, torso_rings_pass_through_their_key_points) {
  // The torso is sampled at equal angles that include every key angle, so the
  // ring of a named section holds its key points exactly (up to rounding).
  const FeatureModel model = test::synthesize_case(test::fifty_body_cases()[30]).model;
  const Topology& t = builtin_topology();
  const BodyTemplate& tmpl = BodyTemplate::builtin();
  const BodyRings rings = evaluate_rings(model);
  const int K = t.parts[0].key_points, S = t.parts[0].ring_samples;
  ASSERT_EQ(S % K, 0);
  for (const char* name : {"crotch", "hip", "waist", "bust", "armpit", "acromion"}) {
    const int sec = t.section(name);
    const Section& s = model.sections[sec];
    const Points& ring = rings.points[0][tmpl.ring_of(sec)];
    for (int k = 0; k < K; ++k) {
      const Vec3 expected = s.at(2 * M_PI * k / K, s.radii[k]);
      EXPECT_LT((ring.row(k * S / K).transpose() - expected).norm(), 1e-6) << name << " key " << k;
    }
  }
}

TEST(BuildMesh, ring_points_of_a_circular_section) {
  Section s;
  s.centre = Vec3(10, -20, 500);
  s.normal = Vec3(0, 0.6, 0.8);
  s.reference = Vec3(1, 0, 0);
  s.radii = Eigen::VectorXd::Constant(8, 50);
  std::vector<double> angles;
  for (int k = 0; k < 40; ++k) angles.push_back(2 * M_PI * k / 40);
  const Points p = ring_points(s, angles);
  ASSERT_EQ(p.rows(), 40);
  for (int k = 0; k < 40; ++k) {
    const Vec3 d = p.row(k).transpose() - s.centre;
    EXPECT_NEAR(d.dot(s.normal), 0, 1e-9) << "in the section plane";
    // Catmull-Rom through 8 points of a circle cuts inside it by up to 0.85%
    // half way between key points, and never lies outside it.
    EXPECT_LE(d.norm(), 50 + 1e-9);
    EXPECT_GE(d.norm(), 50 * (1 - 0.0086));
    const double a = std::atan2(d.dot(s.side()), d.dot(s.reference));
    EXPECT_NEAR(std::remainder(a - angles[k], 2 * M_PI), 0, 1e-9);
  }
}

}  // namespace
}  // namespace sartor::modeling
