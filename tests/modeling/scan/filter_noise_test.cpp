#include "modeling/scan/filter_noise.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/normalize_frame.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

TriMesh body_mesh(Sex sex, int index) {
  const auto people = sample_people(builtin_population(), sex, index + 1, 7);
  return build_mesh(synthesize_body(people[static_cast<std::size_t>(index)]).model);
}

// Exact coordinates of a point cloud, to find which points of a noisy scan are the
// body points of the same scan made without noise (the scanner draws the body
// first, from the same seed).
struct PointSet {
  struct Hash {
    std::size_t operator()(const std::array<double, 3>& p) const {
      std::uint64_t h = 1469598103934665603ull;
      for (const double v : p) {
        std::uint64_t b;
        std::memcpy(&b, &v, sizeof b);
        h = (h ^ b) * 1099511628211ull;
      }
      return h;
    }
  };
  std::unordered_set<std::array<double, 3>, Hash> set;
  explicit PointSet(const Points& p) {
    set.reserve(static_cast<std::size_t>(p.rows()));
    for (Eigen::Index i = 0; i < p.rows(); ++i) set.insert({p(i, 0), p(i, 1), p(i, 2)});
  }
  bool has(const Points& p, Eigen::Index i) const { return set.count({p(i, 0), p(i, 1), p(i, 2)}) > 0; }
};

// Shares of body and non-body points kept.
struct Tally {
  std::size_t body = 0, body_kept = 0, other = 0, other_kept = 0;
  double body_share() const { return static_cast<double>(body_kept) / static_cast<double>(body); }
  double other_removed_share() const { return 1 - static_cast<double>(other_kept) / static_cast<double>(other); }
};
Tally tally(const Points& noisy, const std::vector<PointFate>& fate, const PointSet& body) {
  Tally t;
  for (Eigen::Index i = 0; i < noisy.rows(); ++i) {
    const bool kept = fate[static_cast<std::size_t>(i)] == PointFate::kept;
    if (body.has(noisy, i)) {
      ++t.body;
      t.body_kept += kept;
    } else {
      ++t.other;
      t.other_kept += kept;
    }
  }
  return t;
}

void expect_consistent(const FilterNoiseResult& r, const Points& input) {
  EXPECT_EQ(r.input_points, static_cast<std::size_t>(input.rows()));
  EXPECT_EQ(r.fate.size(), r.input_points);
  EXPECT_EQ(r.kept + r.removed_outliers + r.removed_floor + r.removed_isolated + r.removed_clusters,
            r.input_points);
  EXPECT_EQ(static_cast<std::size_t>(r.points.rows()), r.kept);
  std::size_t kept = 0;
  for (const auto f : r.fate) kept += f == PointFate::kept;
  EXPECT_EQ(kept, r.kept);
}

// ---- point-to-mesh distance, for the reference surfaces -------------------------
using detail::closest_on_triangle;

// Per point: whether it lies within `radius` of the mesh (triangles binned in a
// grid of cells of 2 radius, each into every cell its grown box touches).
std::vector<char> within_of_mesh(const TriMesh& m, const Points& pts, double radius) {
  const double cell = 2 * radius;
  const Vec3 lo = m.vertices.colwise().minCoeff().transpose().array() - radius;
  const Vec3 hi = m.vertices.colwise().maxCoeff().transpose().array() + radius;
  const Eigen::Vector3i n = ((hi - lo) / cell).cast<int>().array() + 1;
  auto key = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(x) * static_cast<std::size_t>(n.y()) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(n.z()) +
           static_cast<std::size_t>(z);
  };
  const std::size_t cells = static_cast<std::size_t>(n.x()) * static_cast<std::size_t>(n.y()) * static_cast<std::size_t>(n.z());
  std::vector<std::uint32_t> start(cells + 1, 0), tri, fill;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (std::size_t c = 1; c <= cells; ++c) start[c] += start[c - 1];
      tri.resize(start[cells]);
      fill.assign(start.begin(), start.end() - 1);
    }
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
      const Vec3 a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)), c = m.vertices.row(m.faces(f, 2));
      const Eigen::Vector3i il = ((a.cwiseMin(b).cwiseMin(c).array() - radius - lo.array()) / cell).cast<int>();
      const Eigen::Vector3i ih = ((a.cwiseMax(b).cwiseMax(c).array() + radius - lo.array()) / cell).cast<int>();
      for (int x = il.x(); x <= std::min(ih.x(), n.x() - 1); ++x)
        for (int y = il.y(); y <= std::min(ih.y(), n.y() - 1); ++y)
          for (int z = il.z(); z <= std::min(ih.z(), n.z() - 1); ++z) {
            if (pass == 0)
              ++start[key(x, y, z) + 1];
            else
              tri[fill[key(x, y, z)]++] = static_cast<std::uint32_t>(f);
          }
    }
  }
  std::vector<char> out(static_cast<std::size_t>(pts.rows()), 0);
  for (Eigen::Index i = 0; i < pts.rows(); ++i) {
    const Vec3 p = pts.row(i);
    const Vec3 t = (p - lo) / cell;
    if ((t.array() < 0).any() || t.x() >= n.x() || t.y() >= n.y() || t.z() >= n.z()) continue;
    const std::size_t k = key(static_cast<int>(t.x()), static_cast<int>(t.y()), static_cast<int>(t.z()));
    for (std::uint32_t j = start[k]; j < start[k + 1]; ++j) {
      const auto f = static_cast<Eigen::Index>(tri[j]);
      const Vec3 q = closest_on_triangle(p, m.vertices.row(m.faces(f, 0)), m.vertices.row(m.faces(f, 1)),
                                         m.vertices.row(m.faces(f, 2)));
      if ((q - p).squaredNorm() <= radius * radius) {
        out[static_cast<std::size_t>(i)] = 1;
        break;
      }
    }
  }
  return out;
}

TEST(FilterNoise, keeps_the_body_and_removes_strays_and_clusters) {
  for (const auto& [sex, index] : {std::pair{Sex::female, 0}, std::pair{Sex::male, 1}}) {
    const TriMesh mesh = body_mesh(sex, index);
    const std::uint64_t seed = 11 + static_cast<std::uint64_t>(index);
    const ScanSimResult noisy = simulate_scan(mesh, {}, seed);
    const ScanSimResult clean = simulate_scan(mesh, {.stray_fraction = 0, .noise_clusters = 0}, seed);
    ASSERT_EQ(clean.body_points, noisy.body_points);
    const FilterNoiseResult r = filter_noise(noisy.points);
    SCOPED_TRACE(r.brief_report());
    expect_consistent(r, noisy.points);
    const Tally t = tally(noisy.points, r.fate, PointSet(clean.points));
    EXPECT_EQ(t.body, noisy.body_points);
    EXPECT_EQ(t.other, noisy.stray_points + noisy.cluster_points);
    EXPECT_GE(t.body_share(), 0.995);
    EXPECT_GE(t.other_removed_share(), 0.99);
    EXPECT_FALSE(r.has_floor);
    EXPECT_EQ(r.removed_floor, 0u);
    EXPECT_GT(r.spacing_mm, 0.5);
    EXPECT_LT(r.spacing_mm, 10);
  }
}

TEST(FilterNoise, removes_a_floor_patch) {
  const TriMesh mesh = body_mesh(Sex::female, 2);
  const std::uint64_t seed = 5;
  // The floor is drawn before the stray points and clusters, so a scan with the
  // floor only has the same floor points.
  const ScanSimResult noisy = simulate_scan(mesh, {.floor_patch = true}, seed);
  const ScanSimResult body = simulate_scan(mesh, {.stray_fraction = 0, .noise_clusters = 0}, seed);
  const ScanSimResult with_floor =
      simulate_scan(mesh, {.stray_fraction = 0, .noise_clusters = 0, .floor_patch = true}, seed);
  const PointSet body_set(body.points), floor_or_body(with_floor.points);
  const FilterNoiseResult r = filter_noise(noisy.points);
  SCOPED_TRACE(r.brief_report());
  expect_consistent(r, noisy.points);
  EXPECT_TRUE(r.has_floor);
  EXPECT_NEAR(r.floor_z_mm, 0, 3);
  std::size_t floor = 0, floor_removed = 0, b = 0, b_kept = 0;
  for (Eigen::Index i = 0; i < noisy.points.rows(); ++i) {
    const bool kept = r.fate[static_cast<std::size_t>(i)] == PointFate::kept;
    if (body_set.has(noisy.points, i)) {
      ++b;
      b_kept += kept;
    } else if (floor_or_body.has(noisy.points, i)) {
      ++floor;
      floor_removed += !kept;
    }
  }
  EXPECT_EQ(floor, noisy.floor_points);
  EXPECT_GE(static_cast<double>(b_kept) / static_cast<double>(b), 0.995);
  EXPECT_GE(static_cast<double>(floor_removed) / static_cast<double>(floor), 0.98);
  EXPECT_GE(static_cast<double>(r.removed_floor), 0.95 * static_cast<double>(floor));
}

TEST(FilterNoise, keeps_a_clean_scan_whole) {
  const TriMesh mesh = body_mesh(Sex::male, 0);
  const ScanSimResult clean =
      simulate_scan(mesh, {.target_points = 150'000, .stray_fraction = 0, .noise_clusters = 0}, 3);
  const FilterNoiseResult r = filter_noise(clean.points);
  SCOPED_TRACE(r.brief_report());
  EXPECT_GE(static_cast<double>(r.kept), 0.998 * static_cast<double>(clean.points.rows()));
  EXPECT_EQ(r.noise_clusters, 0);
  EXPECT_FALSE(r.has_floor);
}

TEST(FilterNoise, refuses_too_few_points_naming_the_count) {
  // 15,000 points on a cylinder among 10,000 stray points: too few are left.
  const Points cylinder = test::cylinder_cloud(150, 1700, 15'000, 1.0);
  Points cloud(25'000, 3);
  cloud.topRows(15'000) = cylinder;
  cloud.bottomRows(10'000) = (Points::Random(10'000, 3).array() + 1) * 1000;
  try {
    filter_noise(cloud);
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("points after noise filtering (of 25,000)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at least 20,000"), std::string::npos) << e.what();
  }
  Points ten = Points::Random(10, 3) * 100;
  try {
    filter_noise(ten);
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("filter_noise: 10 points; a body scan needs at least 20,000", 0), 0u) << e.what();
  }
  const FilterNoiseResult r = filter_noise(cloud, {.min_points = 1000});
  EXPECT_GE(r.kept, 14'900u);
  EXPECT_LE(r.kept, 15'100u);
}

TEST(FilterNoise, validates_options_and_input) {
  const Points p = test::cylinder_cloud(150, 1700, 30'000);
  try {
    filter_noise(p, {.neighbours = 1});
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_STREQ(e.what(), "Violated constraint: FilterNoiseOptions::neighbours in [3, 16]");
  }
  EXPECT_THROW(filter_noise(p, {.near_full_spacing = 3, .near_zero_spacing = 2}), InvalidInputError);
  EXPECT_THROW(filter_noise(p, {.max_link_mm = 0}), InvalidInputError);
  Points bad = p;
  bad(5, 1) = std::nan("");
  EXPECT_THROW(filter_noise(bad), InvalidInputError);
}

TEST(FilterNoise, a_distant_copy_of_the_body_is_a_cluster) {
  // Two bodies 1.5 m apart: the larger set is kept whole, the other removed.
  const TriMesh mesh = body_mesh(Sex::female, 1);
  const ScanSimResult a =
      simulate_scan(mesh, {.target_points = 120'000, .stray_fraction = 0, .noise_clusters = 0}, 1);
  const ScanSimResult b =
      simulate_scan(mesh, {.target_points = 60'000, .stray_fraction = 0, .noise_clusters = 0}, 2);
  Points both(a.points.rows() + b.points.rows(), 3);
  both.topRows(a.points.rows()) = a.points;
  both.bottomRows(b.points.rows()) = b.points.rowwise() + Eigen::RowVector3d(1500, 0, 0);
  const FilterNoiseResult r = filter_noise(both);
  SCOPED_TRACE(r.brief_report());
  std::size_t a_kept = 0, b_kept = 0;
  for (Eigen::Index i = 0; i < both.rows(); ++i)
    (i < a.points.rows() ? a_kept : b_kept) += r.fate[static_cast<std::size_t>(i)] == PointFate::kept;
  EXPECT_GE(static_cast<double>(a_kept), 0.998 * static_cast<double>(a.points.rows()));
  EXPECT_EQ(b_kept, 0u);
  EXPECT_GE(r.noise_clusters, 1);
}

TEST(FilterNoise, makehuman_scans_keep_the_body_surface) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  for (const char* name : {"mh_dev00_female", "mh_dev01_male", "mh_dev02_female", "mh_dev03_male"}) {
    SCOPED_TRACE(name);
    const auto dir = data / "makehuman";
    const ScanData scan = read_scan(dir / (std::string(name) + ".scan.ply"));
    const TriMesh surface = read_mesh(dir / (std::string(name) + ".obj"));
    std::ifstream in(dir / (std::string(name) + ".json"));
    const auto meta = nlohmann::json::parse(in);
    // The file's pose: p_scan = Rz(yaw) p_body + shift; undo it.
    const double yaw = meta["scan"]["yaw_deg"].get<double>() * M_PI / 180;
    const Vec3 shift(meta["scan"]["shift"][0].get<double>(), meta["scan"]["shift"][1].get<double>(),
                     meta["scan"]["shift"][2].get<double>());
    const Eigen::Matrix3d back = Eigen::AngleAxisd(-yaw, Vec3::UnitZ()).toRotationMatrix();
    Points body_frame(scan.points.rows(), 3);
    for (Eigen::Index i = 0; i < scan.points.rows(); ++i)
      body_frame.row(i) = (back * (scan.points.row(i).transpose() - shift)).transpose();
    const std::vector<char> on_surface = within_of_mesh(surface, body_frame, 5.0);
    const std::vector<char> near_surface = within_of_mesh(surface, body_frame, 30.0);

    const FrameResult frame = normalize_frame(scan.points);
    const FilterNoiseResult r = filter_noise(frame.points);
    SCOPED_TRACE(r.brief_report());
    expect_consistent(r, scan.points);
    std::size_t on = 0, on_kept = 0, far = 0, far_removed = 0;
    for (std::size_t i = 0; i < on_surface.size(); ++i) {
      const bool kept = r.fate[i] == PointFate::kept;
      if (on_surface[i]) {
        ++on;
        on_kept += kept;
      } else if (!near_surface[i]) {
        ++far;
        far_removed += !kept;
      }
    }
    ASSERT_GT(on, 300'000u);
    EXPECT_GE(static_cast<double>(on_kept) / static_cast<double>(on), 0.995);
    ASSERT_GT(far, 500u);
    EXPECT_GE(static_cast<double>(far_removed) / static_cast<double>(far), 0.99);
  }
}

}  // namespace
}  // namespace sartor::modeling
