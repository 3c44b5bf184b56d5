#include "modeling/scan/normalize_frame.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <random>
#include <string>

#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/filter_noise.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

TriMesh body_mesh(Sex sex, int index) {
  const auto people = sample_people(builtin_population(), sex, index + 1, 17);
  return build_mesh(synthesize_body(people[static_cast<std::size_t>(index)]).model);
}

const ScanSimResult& scan_fixture() {
  static const ScanSimResult scan = simulate_scan(body_mesh(Sex::male, 0), {.target_points = 150'000}, 21);
  return scan;
}

// What the message of the InvalidInputError thrown by f is ("" when none is).
template <class F>
std::string refusal(F&& f) {
  try {
    f();
  } catch (const InvalidInputError& e) {
    return e.what();
  }
  return "";
}

TEST(NormalizeFrame, keeps_our_own_scans_in_mm_z_up) {
  const ScanSimResult& scan = scan_fixture();
  const FrameResult r = normalize_frame(scan.points);
  SCOPED_TRACE(r.brief_report());
  EXPECT_EQ(r.up_axis, 2);
  EXPECT_EQ(r.up_sign, 1);
  EXPECT_EQ(r.unit, LengthUnit::mm);
  EXPECT_TRUE(r.axis_detected && r.sign_detected && r.unit_detected);
  EXPECT_DOUBLE_EQ(r.scale, 1);
  EXPECT_TRUE(r.rotation.isIdentity(1e-15));
  // The soles were at z = 0 already; the lowest seen points lie a little above
  // (the synthetic foot meets the floor at its heel's lowest vertex only). Every
  // height of the pipeline carries this offset: it was -2.8 to -6.7 mm with the
  // 20th lowest point as the sole, -1 to -2.6 mm with the 4th.
  EXPECT_LT(r.offset.z(), 0.5);
  EXPECT_GT(r.offset.z(), -3.0);
  EXPECT_EQ(r.points.rows(), scan.points.rows());
  for (const Eigen::Index i : {Eigen::Index{0}, scan.points.rows() / 3, scan.points.rows() - 1})
    EXPECT_LT((r.points.row(i) - scan.points.row(i) - r.offset.transpose()).norm(), 1e-9);
  const TriMesh mesh = body_mesh(Sex::male, 0);
  EXPECT_NEAR(r.height_mm, mesh.vertices.col(2).maxCoeff(), 20);
}

TEST(NormalizeFrame, detects_units_and_up_axes_and_restores_the_scan) {
  const ScanSimResult& scan = scan_fixture();
  const FrameResult ref = normalize_frame(scan.points);
  struct Axes {
    const char* name;
    int up_axis, up_sign;
    Eigen::Matrix3d to_file;  // proper rotation from our frame to the file's
  };
  Eigen::Matrix3d y_up, x_up, z_down, y_down;
  y_up << 0, 1, 0, 0, 0, 1, 1, 0, 0;    // file (x, y, z) = (y, z, x): up is +y
  x_up << 0, 0, 1, 1, 0, 0, 0, 1, 0;    // file (x, y, z) = (z, x, y): up is +x
  z_down << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // upside down
  y_down << 1, 0, 0, 0, 0, -1, 0, 1, 0;   // file (x, y, z) = (x, -z, y): up is -y
  const std::vector<Axes> axes = {{"z up", 2, 1, Eigen::Matrix3d::Identity()},
                                  {"y up", 1, 1, y_up},
                                  {"x up", 0, 1, x_up},
                                  {"z down", 2, -1, z_down},
                                  {"y down", 1, -1, y_down}};
  for (const auto& ax : axes) {
    ASSERT_NEAR(ax.to_file.determinant(), 1, 1e-12);
    for (const LengthUnit unit : {LengthUnit::mm, LengthUnit::cm, LengthUnit::m, LengthUnit::in}) {
      SCOPED_TRACE(std::string(ax.name) + " in " + to_string(unit));
      const double per = millimetres_per(unit);
      Points file(scan.points.rows(), 3);
      for (Eigen::Index i = 0; i < file.rows(); ++i) file.row(i) = (ax.to_file * scan.points.row(i).transpose() / per).transpose();
      const FrameResult r = normalize_frame(file);
      SCOPED_TRACE(r.brief_report());
      EXPECT_EQ(r.unit, unit);
      EXPECT_DOUBLE_EQ(r.scale, per);
      EXPECT_EQ(r.up_axis, ax.up_axis);
      EXPECT_EQ(r.up_sign, ax.up_sign);
      EXPECT_NEAR(r.rotation.determinant(), 1, 1e-12);
      EXPECT_NEAR(r.height_mm, ref.height_mm, 3.0);
      // Heights come back point by point; horizontal positions up to a turn about z.
      EXPECT_NEAR(r.offset.z(), ref.offset.z(), 1.5);
      for (Eigen::Index i = 0; i < file.rows(); i += 997) {
        EXPECT_NEAR(r.points(i, 2) - r.offset.z(), scan.points(i, 2), 1e-6);
        const Eigen::Index j = (i * 7 + 13) % file.rows();
        EXPECT_NEAR((r.points.row(i) - r.points.row(j)).norm(), (scan.points.row(i) - scan.points.row(j)).norm(), 1e-6);
      }
    }
  }
}

TEST(NormalizeFrame, given_axis_sign_and_unit_are_used) {
  const ScanSimResult& scan = scan_fixture();
  const Points file = scan.points / 10;
  const FrameResult r = normalize_frame(file, {.up_axis = UpAxis::z, .up_sign = 1, .unit = LengthUnit::cm});
  EXPECT_FALSE(r.axis_detected || r.sign_detected || r.unit_detected);
  EXPECT_EQ(r.unit, LengthUnit::cm);
  EXPECT_NEAR(r.height_mm, normalize_frame(scan.points).height_mm, 3.0);
  // A given sign is obeyed even when wrong; a given unit must still be plausible.
  EXPECT_EQ(normalize_frame(file, {.up_sign = -1, .unit = LengthUnit::cm}).up_sign, -1);
  const std::string msg = refusal([&] { normalize_frame(file, {.unit = LengthUnit::mm}); });
  EXPECT_NE(msg.find("(read in mm) is implausible"), std::string::npos) << msg;
}

TEST(NormalizeFrame, refuses_a_30_m_tall_scan) {
  const ScanSimResult& scan = scan_fixture();
  const FrameResult ref = normalize_frame(scan.points);
  const Points giant = scan.points * (30'000 / ref.extents[2]);
  const std::string msg = refusal([&] { normalize_frame(giant); });
  EXPECT_NE(msg.find("normalize_frame: height 30.0 m is implausible in every unit (mm, cm, m, in)"), std::string::npos)
      << msg;
}

TEST(NormalizeFrame, refuses_a_box_a_sphere_and_a_tiny_cloud) {
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0, 1);
  Points sphere(60'000, 3);
  for (Eigen::Index i = 0; i < sphere.rows(); ++i)
    sphere.row(i) = 850 * Vec3(normal(rng), normal(rng), normal(rng)).normalized().transpose();
  // Box surfaces: a 1.8 m tall cabinet and a 1 m cube.
  auto box = [&](double dx, double dy, double dz) {
    Points b(60'000, 3);
    for (Eigen::Index i = 0; i < b.rows(); ++i) {
      const double u = uniform(rng), v = uniform(rng);
      const int face = static_cast<int>(i % 6), side = face % 2;
      const Vec3 p = face < 2 ? Vec3(side, u, v) : face < 4 ? Vec3(u, side, v) : Vec3(u, v, side);
      b.row(i) << dx * p.x(), dy * p.y(), dz * p.z();
    }
    return b;
  };
  std::string msg = refusal([&] { normalize_frame(sphere); });
  EXPECT_NE(msg.find("no clear up axis"), std::string::npos) << msg;
  msg = refusal([&] { normalize_frame(box(1000, 1000, 1000)); });
  EXPECT_NE(msg.find("no clear up axis"), std::string::npos) << msg;
  msg = refusal([&] { normalize_frame(box(500, 300, 1800)); });
  EXPECT_NE(msg.find("cannot tell the head end from the feet end along z"), std::string::npos) << msg;
  const Points ten = Points::Random(10, 3) * 1000;
  msg = refusal([&] { normalize_frame(ten); });
  EXPECT_EQ(msg, "normalize_frame: 10 points; a body scan needs at least 20,000");
  msg = refusal([&] { filter_noise(ten); });
  EXPECT_EQ(msg.rfind("filter_noise: 10 points; a body scan needs at least 20,000", 0), 0u) << msg;
}

TEST(NormalizeFrame, validates_options_and_parses_names) {
  const ScanSimResult& scan = scan_fixture();
  EXPECT_EQ(refusal([&] { normalize_frame(scan.points, {.up_sign = 2}); }),
            "Violated constraint: NormalizeOptions::up_sign in {-1, 0, 1}");
  EXPECT_FALSE(refusal([&] { normalize_frame(scan.points, {.min_height_mm = 2000, .max_height_mm = 1000}); }).empty());
  Points bad = scan.points;
  bad(3, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(normalize_frame(bad), InvalidInputError);
  EXPECT_EQ(parse_length_unit("inch"), LengthUnit::in);
  EXPECT_EQ(parse_length_unit("cm"), LengthUnit::cm);
  EXPECT_EQ(parse_up_axis("y"), UpAxis::y);
  EXPECT_THROW(parse_length_unit("furlong"), InvalidInputError);
  EXPECT_THROW(parse_up_axis("w"), InvalidInputError);
}

TEST(NormalizeFrame, makehuman_scans_are_mm_z_up) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  for (const char* name : {"mh_dev00_female", "mh_dev01_male", "mh_dev02_female", "mh_dev03_male"}) {
    const auto dir = data / "makehuman";
    const ScanData scan = read_scan(dir / (std::string(name) + ".scan.ply"));
    std::ifstream in(dir / (std::string(name) + ".json"));
    const double stature = nlohmann::json::parse(in)["truth_mm"]["stature"].get<double>();
    const FrameResult r = normalize_frame(scan.points);
    SCOPED_TRACE(std::string(name) + ": " + r.brief_report());
    EXPECT_EQ(r.up_axis, 2);
    EXPECT_EQ(r.up_sign, 1);
    EXPECT_EQ(r.unit, LengthUnit::mm);
    EXPECT_NEAR(r.offset.z(), 0, 5);
    EXPECT_NEAR(r.height_mm, stature, 0.02 * stature);
  }
}

}  // namespace
}  // namespace sartor::modeling
