#include "modeling/scan/orient.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/filter_noise.h"
#include "modeling/scan/normalize_frame.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

TriMesh body_mesh(Sex sex, int index, double arm_abduction_deg = 30) {
  const auto people = sample_people(builtin_population(), sex, index + 1, 13);
  return build_mesh(synthesize_body(people[static_cast<std::size_t>(index)], {.arm_abduction_deg = arm_abduction_deg}).model);
}

// a - b in degrees, wrapped into [-180, 180).
double angle_between(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d >= 180) d -= 360;
  if (d < -180) d += 360;
  return d;
}

OrientResult pipeline(const Points& raw) {
  const FrameResult frame = normalize_frame(raw);
  const FilterNoiseResult clean = filter_noise(frame.points);
  return orient(clean.points);
}

TEST(Orient, recovers_the_facing_for_every_yaw_in_10_degree_steps) {
  const TriMesh mesh = body_mesh(Sex::female, 0);
  double worst = 0;
  for (int yaw = 0; yaw < 360; yaw += 10) {
    const ScanSimResult scan =
        simulate_scan(mesh, {.target_points = 120'000, .random_pose = false, .yaw_deg = static_cast<double>(yaw)},
                      static_cast<std::uint64_t>(100 + yaw));
    const OrientResult o = pipeline(scan.points);
    const double err = angle_between(o.facing_deg, yaw);
    EXPECT_LE(std::abs(err), 3.0) << "yaw " << yaw << ": " << o.brief_report();
    EXPECT_NEAR(angle_between(-o.yaw_deg, yaw), 0, 3.0);
    EXPECT_GT(o.front_confidence, 0.2) << o.brief_report();
    EXPECT_GT(o.width_contrast, 0.3) << o.brief_report();
    worst = std::max(worst, std::abs(err));
  }
  RecordProperty("worst_facing_error_deg", std::to_string(worst));
}

TEST(Orient, recovers_random_poses_of_several_bodies) {
  int case_no = 0;
  for (const auto& [sex, index, arms] : {std::tuple{Sex::male, 0, 30.0}, std::tuple{Sex::female, 1, 20.0},
                                         std::tuple{Sex::male, 2, 40.0}}) {
    const TriMesh mesh = body_mesh(sex, index, arms);
    for (int k = 0; k < 4; ++k, ++case_no) {
      const ScanSimResult scan =
          simulate_scan(mesh, {.target_points = 120'000, .floor_patch = k % 2 == 1}, static_cast<std::uint64_t>(7 * case_no + 1));
      const OrientResult o = pipeline(scan.points);
      EXPECT_LE(std::abs(angle_between(o.facing_deg, scan.yaw_deg)), 3.0)
          << "yaw " << scan.yaw_deg << ": " << o.brief_report();
    }
  }
}

TEST(Orient, output_faces_plus_x_centred_at_the_ankles) {
  const TriMesh mesh = body_mesh(Sex::female, 2);
  // Two poses of the same body end up in the same place.
  std::vector<Points> outs;
  for (const std::uint64_t seed : {3u, 4u}) {
    const ScanSimResult scan =
        simulate_scan(mesh, {.target_points = 120'000, .stray_fraction = 0, .noise_clusters = 0}, seed);
    const OrientResult o = orient(normalize_frame(scan.points).points);
    // Turned again, the output needs no turn and no shift.
    const OrientResult again = orient(o.points);
    EXPECT_LE(std::abs(angle_between(again.facing_deg, 0)), 1.0) << again.brief_report();
    EXPECT_LT(again.centre.head<2>().norm(), 1.0) << again.brief_report();
    // The rotation and translation reproduce the output points.
    const Eigen::Index i = o.points.rows() / 2;
    const Vec3 expected = o.rotation * normalize_frame(scan.points).points.row(i).transpose() + o.translation;
    EXPECT_LT((expected - o.points.row(i).transpose()).norm(), 1e-9);
    EXPECT_NEAR(o.rotation.determinant(), 1, 1e-12);
    outs.push_back(o.points);
  }
  auto median = [](const Points& p, int axis) {
    std::vector<double> v(p.col(axis).data(), p.col(axis).data() + p.rows());
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  for (int axis = 0; axis < 2; ++axis) EXPECT_NEAR(median(outs[0], axis), median(outs[1], axis), 5.0) << axis;
  // Facing +x: the toes (lowest 5 cm) reach farther along +x than along -x.
  const Points& p = outs[0];
  double front = 0, back = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    if (p(i, 2) < 50) {
      front = std::max(front, p(i, 0));
      back = std::max(back, -p(i, 0));
    }
  EXPECT_GT(front, back + 50);
}

TEST(Orient, refuses_a_cloud_without_a_body) {
  try {
    orient(Points::Random(50, 3));
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("orient: 50 points"), std::string::npos) << e.what();
  }
  // A cylinder standing on z = 0 with nothing at knee level but a thin ring.
  Points ring = test::ellipse_ring(150, 100, 1000, 1700);
  Points floor = test::ellipse_ring(150, 100, 1000, 0);
  Points both(2000, 3);
  both << ring, floor;
  try {
    orient(both);
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("the knee slice"), std::string::npos) << e.what();
  }
  EXPECT_THROW(orient(both, {.knee_level = 1.5}), InvalidInputError);
}

TEST(Orient, makehuman_scans_recover_the_file_yaw) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  for (const char* name : {"mh_dev00_female", "mh_dev01_male", "mh_dev02_female", "mh_dev03_male"}) {
    const auto dir = data / "makehuman";
    const ScanData scan = read_scan(dir / (std::string(name) + ".scan.ply"));
    std::ifstream in(dir / (std::string(name) + ".json"));
    const double yaw = nlohmann::json::parse(in)["scan"]["yaw_deg"].get<double>();
    // The file's yaw turned a body facing +x, so the body now faces that yaw.
    const OrientResult o = pipeline(scan.points);
    EXPECT_LE(std::abs(angle_between(o.facing_deg, yaw)), 3.0) << name << ": " << o.brief_report();
  }
}

}  // namespace
}  // namespace sartor::modeling
