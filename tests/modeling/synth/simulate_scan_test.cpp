#include "modeling/synth/simulate_scan.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

using test::box;
using test::icosphere;
using test::merge;

// Only the scan of the body: no stray points, clusters or floor.
ScanSimOptions body_only(std::size_t target) {
  ScanSimOptions o;
  o.target_points = target;
  o.stray_fraction = 0;
  o.noise_clusters = 0;
  o.random_pose = false;
  return o;
}

const Vec3 kCentre(0, 0, 1000);
constexpr double kRadius = 300;

std::vector<double> radial_residuals(const Points& p, const Vec3& centre, double r) {
  std::vector<double> d(static_cast<std::size_t>(p.rows()));
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    d[static_cast<std::size_t>(i)] = (p.row(i).transpose() - centre).norm() - r;
  return d;
}

TEST(SimulateScan, range_noise_has_the_requested_sd_along_near_normal_rays) {
  // With a 20 degree grazing limit every kept ray meets the sphere within 20
  // degrees of its normal, so noise along the ray shows almost fully in the
  // radius (sd * cos, cos >= 0.94).
  auto opts = body_only(60'000);
  opts.range_noise_mm = 2.0;
  opts.grazing_limit_deg = 20;
  const auto res = simulate_scan(icosphere(kRadius, 5, kCentre), opts, 3);
  ASSERT_EQ(res.body_points, static_cast<std::size_t>(res.points.rows()));
  const auto d = radial_residuals(res.points, kCentre, kRadius);
  double mean = 0, sq = 0;
  for (double x : d) mean += x;
  mean /= static_cast<double>(d.size());
  for (double x : d) sq += (x - mean) * (x - mean);
  const double sd = std::sqrt(sq / static_cast<double>(d.size() - 1));
  EXPECT_NEAR(sd, opts.range_noise_mm, 0.1 * opts.range_noise_mm);
  EXPECT_NEAR(mean, 0, 0.1);  // facets lie at most 0.06 mm inside the sphere
}

TEST(SimulateScan, noiseless_points_lie_on_the_surface) {
  auto opts = body_only(40'000);
  opts.range_noise_mm = 0;
  const auto res = simulate_scan(icosphere(kRadius, 5, kCentre), opts, 4);
  for (double x : radial_residuals(res.points, kCentre, kRadius)) {
    ASSERT_LE(x, 0.01);
    ASSERT_GE(x, -0.1);  // the flat facets' sagitta
  }
}

// A dimple on the sphere's +x side: noiseless points near its axis lie its
// profile's depth inside the sphere (the rays from the towers meet its floor
// and walls), points outside its radius on the sphere, and the rest of the
// scan is unchanged.
TEST(SimulateScan, a_dimple_lies_its_depth_under_the_surface) {
  auto opts = body_only(200'000);
  opts.range_noise_mm = 0;
  const auto plain = simulate_scan(icosphere(kRadius, 6, kCentre), opts, 4);
  const SurfaceDimple d{.centre = kCentre + Vec3(kRadius, 0, 0), .normal = Vec3::UnitX(),
                        .radius_mm = 14, .depth_mm = 8};
  opts.dimples = {d};
  const auto dimpled = simulate_scan(icosphere(kRadius, 6, kCentre), opts, 4);
  ASSERT_EQ(plain.points.rows(), dimpled.points.rows());
  int in_floor = 0, moved_outside = 0;
  for (Eigen::Index i = 0; i < dimpled.points.rows(); ++i) {
    const Vec3 p = dimpled.points.row(i).transpose();
    const Vec3 w = p - d.centre;
    const double lateral = (w - w.dot(d.normal) * d.normal).norm();
    const double sunk = kRadius - (p - kCentre).norm();
    if (lateral < 3 && w.x() > -20) {
      ++in_floor;
      const double r2 = lateral * lateral / (d.radius_mm * d.radius_mm);
      EXPECT_NEAR(sunk, d.depth_mm * (1 - r2) * (1 - r2), 0.5) << "at " << lateral << " mm from the axis";
    }
    if (lateral > d.radius_mm + 1 && (p - plain.points.row(i).transpose()).norm() > 1e-9) ++moved_outside;
  }
  EXPECT_GT(in_floor, 5);
  EXPECT_EQ(moved_outside, 0);
}

TEST(SimulateScan, body_point_count_is_near_the_target) {
  for (std::size_t target : {20'000u, 100'000u, 400'000u}) {
    auto opts = body_only(target);
    const auto res = simulate_scan(icosphere(kRadius, 4, kCentre), opts, 5);
    EXPECT_NEAR(static_cast<double>(res.body_points), static_cast<double>(target),
                0.1 * static_cast<double>(target));
  }
}

TEST(SimulateScan, stray_cluster_and_floor_counts_follow_the_options) {
  ScanSimOptions opts;
  opts.target_points = 50'000;
  opts.stray_fraction = 0.01;
  opts.noise_clusters = 4;
  opts.cluster_points = 250;
  opts.floor_patch = true;
  const auto res = simulate_scan(icosphere(kRadius, 4, kCentre), opts, 6);
  EXPECT_EQ(res.stray_points,
            static_cast<std::size_t>(std::llround(0.01 * static_cast<double>(res.body_points))));
  EXPECT_EQ(res.cluster_points, 1000u);
  EXPECT_GT(res.floor_points, 0u);
  EXPECT_EQ(static_cast<std::size_t>(res.points.rows()),
            res.body_points + res.stray_points + res.cluster_points + res.floor_points);
  // Everything lies in the booth: radius 0.92 * 1200 mm, 2.2 m high (floor noise aside).
  for (Eigen::Index i = 0; i < res.points.rows(); ++i) {
    ASSERT_LE(res.points.row(i).head<2>().norm(), 0.92 * opts.tower_distance_mm + 1);
    ASSERT_GE(res.points(i, 2), -10);
    ASSERT_LE(res.points(i, 2), 2200 + 1);
  }
}

TEST(SimulateScan, stray_points_are_spread_over_the_booth) {
  auto opts = body_only(50'000);
  opts.stray_fraction = 0.02;
  opts.range_noise_mm = 0.5;
  const auto res = simulate_scan(icosphere(kRadius, 4, kCentre), opts, 7);
  ASSERT_EQ(res.stray_points, static_cast<std::size_t>(std::llround(0.02 * res.body_points)));
  // Points more than 10 mm off the sphere are stray; a few strays fall in that
  // 20 mm shell by chance (its volume is ~0.3% of the booth's).
  int off = 0, high = 0;
  for (Eigen::Index i = 0; i < res.points.rows(); ++i) {
    if (std::abs((res.points.row(i).transpose() - kCentre).norm() - kRadius) > 10) {
      ++off;
      high += res.points(i, 2) > 1100;
    }
  }
  EXPECT_LE(off, static_cast<int>(res.stray_points));
  EXPECT_GE(off, static_cast<int>(0.98 * static_cast<double>(res.stray_points)));
  EXPECT_NEAR(high, 0.5 * off, 0.1 * off);  // uniform in height 0..2200 mm
}

TEST(SimulateScan, clusters_lie_between_the_distance_limits) {
  auto opts = body_only(50'000);
  opts.noise_clusters = 3;
  opts.cluster_points = 300;
  opts.cluster_min_distance_mm = 500;
  opts.cluster_max_distance_mm = 900;
  opts.random_pose = true;
  const TriMesh sphere = icosphere(kRadius, 4, kCentre);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto res = simulate_scan(sphere, opts, seed);
    const Vec3 centre = kCentre + res.offset;  // the sphere sits on the yaw axis
    int cluster = 0;
    for (Eigen::Index i = 0; i < res.points.rows(); ++i) {
      const double d = (res.points.row(i).transpose() - centre).norm() - kRadius;
      if (d < 10) continue;  // body point
      ++cluster;
      EXPECT_GE(d, opts.cluster_min_distance_mm - 0.5);  // -0.5: the mesh lies inside the sphere
      EXPECT_LE(d, opts.cluster_max_distance_mm + 0.5);
    }
    EXPECT_EQ(cluster, 900);
    EXPECT_EQ(res.cluster_points, 900u);
  }
}

TEST(SimulateScan, clusters_are_dense) {
  auto opts = body_only(30'000);
  opts.noise_clusters = 1;
  opts.cluster_points = 400;
  const auto res = simulate_scan(icosphere(kRadius, 4, kCentre), opts, 8);
  std::vector<Vec3> far;
  for (Eigen::Index i = 0; i < res.points.rows(); ++i)
    if ((res.points.row(i).transpose() - kCentre).norm() - kRadius > 10)
      far.push_back(res.points.row(i).transpose());
  ASSERT_EQ(far.size(), 400u);
  Vec3 mean = Vec3::Zero();
  for (const auto& p : far) mean += p;
  mean /= static_cast<double>(far.size());
  double sq = 0;
  for (const auto& p : far) sq += (p - mean).squaredNorm();
  const double sd = std::sqrt(sq / (3.0 * static_cast<double>(far.size())));
  EXPECT_GT(sd, 10);  // sd 15-30 mm per axis, cut at 3 sd
  EXPECT_LT(sd, 33);
}

TEST(SimulateScan, a_hidden_surface_gets_no_points) {
  // A small sphere inside a big one: no ray reaches it, so all of its area is
  // missed and every point lies on the outer sphere.
  const TriMesh outer = icosphere(kRadius, 4, kCentre);
  const TriMesh inner = icosphere(100, 4, kCentre);
  const auto res = simulate_scan(merge(outer, inner), body_only(50'000), 9);
  for (double x : radial_residuals(res.points, kCentre, kRadius)) ASSERT_NEAR(x, 0, 6);
  const double inner_share = 100.0 * 100 / (100.0 * 100 + kRadius * kRadius);
  EXPECT_GE(res.missed_area_fraction, inner_share);
  EXPECT_LT(res.missed_area_fraction, inner_share + 0.05);
}

TEST(SimulateScan, grazing_surface_is_missed) {
  // One camera per tower, level with the sphere's centre, and a 45 degree
  // grazing limit: the polar caps are never seen.
  auto opts = body_only(50'000);
  opts.cameras_per_tower = 1;
  opts.grazing_limit_deg = 45;
  opts.range_noise_mm = 0;
  const Vec3 centre(0, 0, 1050);  // the single camera's height
  const auto res = simulate_scan(icosphere(kRadius, 4, centre), opts, 10);
  double top = -1;
  for (Eigen::Index i = 0; i < res.points.rows(); ++i)
    top = std::max(top, std::abs(res.points(i, 2) - centre.z()) / kRadius);
  // The camera is level with the centre, so a point at latitude phi is seen at
  // phi degrees or more off its normal: nothing above ~45 degrees (plus a facet).
  EXPECT_LT(top, std::sin(50 * std::numbers::pi / 180));
  EXPECT_GT(res.missed_area_fraction, 1 - std::sin(46 * std::numbers::pi / 180));

  // A wide grazing limit sees much more.
  opts.grazing_limit_deg = 85;
  const auto wide = simulate_scan(icosphere(kRadius, 4, centre), opts, 10);
  EXPECT_LT(wide.missed_area_fraction, 0.5 * res.missed_area_fraction);
}

TEST(SimulateScan, faces_edge_on_to_every_camera_are_missed) {
  // A thin horizontal plate level with the cameras (one per tower, at 1050 mm,
  // looking level): each camera sees only the plate's rim facing it; the top and
  // bottom faces are edge-on to every ray.
  auto opts = body_only(20'000);
  opts.cameras_per_tower = 1;  // one level camera at 1050 mm
  opts.range_noise_mm = 0;
  const TriMesh plate = box(Vec3(-200, -200, 1049), Vec3(200, 200, 1051));
  const auto res = simulate_scan(plate, opts, 11);
  // The two big faces (2 x 400 x 400) are missed, the 2 mm rims are seen.
  const double faces = 2 * 400.0 * 400, rims = 4 * 400.0 * 2;
  EXPECT_NEAR(res.missed_area_fraction, faces / (faces + rims), 1e-6);
  for (Eigen::Index i = 0; i < res.points.rows(); ++i)
    ASSERT_NEAR(res.points.row(i).head<2>().cwiseAbs().maxCoeff(), 200, 1e-3);
}

TEST(SimulateScan, same_seed_gives_the_same_scan) {
  ScanSimOptions opts;
  opts.target_points = 30'000;
  opts.floor_patch = true;
  const TriMesh sphere = icosphere(kRadius, 3, kCentre);
  const auto a = simulate_scan(sphere, opts, 42);
  const auto b = simulate_scan(sphere, opts, 42);
  EXPECT_EQ(a.yaw_deg, b.yaw_deg);
  EXPECT_EQ(a.offset, b.offset);
  ASSERT_EQ(a.points.rows(), b.points.rows());
  EXPECT_TRUE(a.points == b.points);
  EXPECT_EQ(a.missed_area_fraction, b.missed_area_fraction);

  const auto c = simulate_scan(sphere, opts, 43);
  EXPECT_NE(a.yaw_deg, c.yaw_deg);
  EXPECT_NE(a.offset, c.offset);
  EXPECT_FALSE(a.points.rows() == c.points.rows() && a.points == c.points);
}

TEST(SimulateScan, random_pose_stays_in_range_and_is_applied) {
  ScanSimOptions opts = body_only(20'000);
  opts.random_pose = true;
  opts.max_offset_mm = 50;
  opts.range_noise_mm = 0;
  const TriMesh sphere = icosphere(kRadius, 4, Vec3(0, 0, 1000));
  double yaw_min = 360, yaw_max = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto res = simulate_scan(sphere, opts, seed);
    EXPECT_GE(res.yaw_deg, 0);
    EXPECT_LT(res.yaw_deg, 360);
    EXPECT_LE(res.offset.norm(), 50);
    EXPECT_EQ(res.offset.z(), 0);
    yaw_min = std::min(yaw_min, res.yaw_deg);
    yaw_max = std::max(yaw_max, res.yaw_deg);
    if (seed <= 3) {
      for (double x : radial_residuals(res.points, Vec3(0, 0, 1000) + res.offset, kRadius))
        ASSERT_NEAR(x, 0, 0.5);  // level-4 facets lie up to ~0.35 mm inside the sphere
    }
  }
  EXPECT_GT(yaw_max - yaw_min, 180);  // spread over the circle
}

TEST(SimulateScan, fixed_yaw_turns_the_body_about_z) {
  // A block long in x (the body's facing direction), turned 90 degrees: long in y.
  auto opts = body_only(30'000);
  opts.yaw_deg = 90;
  opts.range_noise_mm = 0;
  const auto res = simulate_scan(box(Vec3(-200, -50, 0), Vec3(200, 50, 1500)), opts, 12);
  EXPECT_EQ(res.yaw_deg, 90);
  EXPECT_EQ(res.offset, Vec3::Zero());
  const Vec3 lo = res.points.colwise().minCoeff(), hi = res.points.colwise().maxCoeff();
  EXPECT_NEAR(hi.x() - lo.x(), 100, 10);  // points lie ~4 mm apart
  EXPECT_NEAR(hi.y() - lo.y(), 400, 10);
}

TEST(SimulateScan, rejects_invalid_options_and_meshes) {
  const TriMesh sphere = icosphere(kRadius, 2, kCentre);
  auto message = [&](const ScanSimOptions& o, const TriMesh& m) -> std::string {
    try {
      simulate_scan(m, o, 1);
    } catch (const InvalidInputError& e) {
      return e.what();
    }
    return "no error";
  };
  ScanSimOptions o;
  o.towers = 0;
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::towers >= 1");
  o = {};
  o.cameras_per_tower = 0;
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::cameras_per_tower >= 1");
  o = {};
  o.range_noise_mm = -1;
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::range_noise_mm >= 0");
  o = {};
  o.dimples = {{.centre = kCentre, .normal = Vec3(2, 0, 0), .radius_mm = 10, .depth_mm = 5}};
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::dimples[].normal is a unit vector");
  o.dimples = {{.centre = kCentre, .normal = Vec3::UnitX(), .radius_mm = 0, .depth_mm = 5}};
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::dimples[].radius_mm > 0");
  o.dimples = {{.centre = kCentre, .normal = Vec3::UnitX(), .radius_mm = 10, .depth_mm = 11}};
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::dimples[].depth_mm <= radius_mm");
  o = {};
  o.grazing_limit_deg = 95;
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::grazing_limit_deg <= 90");
  o = {};
  o.cluster_max_distance_mm = 400;
  EXPECT_EQ(message(o, sphere),
            "Violated constraint: ScanSimOptions::cluster_max_distance_mm >= "
            "cluster_min_distance_mm");
  o = {};
  o.target_points = 0;
  EXPECT_EQ(message(o, sphere), "Violated constraint: ScanSimOptions::target_points >= 1");

  EXPECT_THROW(simulate_scan(TriMesh{}, {}, 1), InvalidInputError);
  TriMesh bad = sphere;
  bad.faces(0, 0) = static_cast<int>(bad.vertices.rows());
  EXPECT_THROW(simulate_scan(bad, {}, 1), InvalidInputError);
  // A body wider than the booth.
  EXPECT_THROW(simulate_scan(icosphere(1500, 2, kCentre), {}, 1), InvalidInputError);
}

// ---- the MakeHuman body from the shared data -----------------------------------------

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Distance to the plane when the projection falls inside, else to the edges.
  const Vec3 n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  if (nn > 0) {
    const Vec3 q = p - n * (n.dot(p - a) / nn);
    const double s0 = (b - a).cross(q - a).dot(n), s1 = (c - b).cross(q - b).dot(n),
                 s2 = (a - c).cross(q - c).dot(n);
    if (s0 >= 0 && s1 >= 0 && s2 >= 0) return (p - q).norm();
  }
  auto seg = [&](const Vec3& u, const Vec3& w) {
    const Vec3 e = w - u;
    const double t = std::clamp(e.dot(p - u) / std::max(e.squaredNorm(), 1e-300), 0.0, 1.0);
    return (p - (u + t * e)).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

TEST(SimulateScan, scans_the_makehuman_body_close_to_its_surface) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const TriMesh body = read_mesh(data / "makehuman" / "mh_dev00_female.obj");
  ASSERT_EQ(body.vertices.rows(), 13380);
  const auto res = simulate_scan(body, {}, 2024);
  EXPECT_NEAR(static_cast<double>(res.body_points), 400'000, 40'000);
  EXPECT_EQ(res.cluster_points, 900u);
  EXPECT_EQ(res.stray_points,
            static_cast<std::size_t>(std::llround(0.004 * static_cast<double>(res.body_points))));
  EXPECT_GT(res.missed_area_fraction, 0.01);  // armpits, crotch, soles
  EXPECT_LT(res.missed_area_fraction, 0.2);

  // Undo the pose, then measure every 20th point against the mesh through a grid
  // of faces (each face listed in the cells its box, grown by 3 mm, touches).
  const double yaw = res.yaw_deg * std::numbers::pi / 180;
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  constexpr double kTol = 3, kCell = 25;
  const Vec3 lo = body.vertices.colwise().minCoeff().transpose() - Vec3::Constant(kTol);
  const Vec3 hi = body.vertices.colwise().maxCoeff().transpose() + Vec3::Constant(kTol);
  const Eigen::Vector3i dims = ((hi - lo) / kCell).array().ceil().cast<int>();
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(dims.prod()));
  auto cell = [&](const Vec3& p) {
    return ((p - lo) / kCell)
        .array()
        .floor()
        .cast<int>()
        .max(0)
        .min(dims.array() - 1)
        .matrix()
        .eval();
  };
  for (Eigen::Index fi = 0; fi < body.faces.rows(); ++fi) {
    Vec3 flo = Vec3::Constant(1e300), fhi = Vec3::Constant(-1e300);
    for (int k = 0; k < 3; ++k) {
      flo = flo.cwiseMin(body.vertices.row(body.faces(fi, k)).transpose());
      fhi = fhi.cwiseMax(body.vertices.row(body.faces(fi, k)).transpose());
    }
    const Eigen::Vector3i a = cell(flo - Vec3::Constant(kTol)),
                          b = cell(fhi + Vec3::Constant(kTol));
    for (int z = a.z(); z <= b.z(); ++z)
      for (int y = a.y(); y <= b.y(); ++y)
        for (int x = a.x(); x <= b.x(); ++x)
          cells[static_cast<std::size_t>((z * dims.y() + y) * dims.x() + x)].push_back(
              static_cast<int>(fi));
  }
  int tested = 0, near = 0;
  for (Eigen::Index i = 0; i < res.points.rows(); i += 20) {
    ++tested;
    const Vec3 p = rot.transpose() * (res.points.row(i).transpose() - res.offset);
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    const Eigen::Vector3i c = cell(p);
    for (int fi : cells[static_cast<std::size_t>((c.z() * dims.y() + c.y()) * dims.x() + c.x())]) {
      const Vec3 a = body.vertices.row(body.faces(fi, 0)), b = body.vertices.row(body.faces(fi, 1)),
                 d = body.vertices.row(body.faces(fi, 2));
      if (point_triangle_distance(p, a, b, d) <= kTol) {
        ++near;
        break;
      }
    }
  }
  // 1 mm noise: 99.7% of body points within 3 mm; strays and clusters are 0.6%.
  EXPECT_GT(static_cast<double>(near) / tested, 0.98);
}

}  // namespace
}  // namespace sartor::modeling
