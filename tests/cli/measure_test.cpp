// `sartor measure` end to end: every kind of bad scan is refused with exit code 1
// and a message naming the file and the problem, and leaves no output file behind;
// good simulated scans in other units and axes measure.
//
// Several refusals belong to the fitting stage of process_scan (two people, a
// partial scan that still has a plausible height, shapes that pass frame
// normalisation); the message of a stage that is not there yet does not count as a
// refusal, so those tests fail until it is.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/io/read_scan.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace sartor::modeling;

using test::quote;
using test::RunResult;
using test::sartor;

// One synthesised woman and one man, and a default (~400,000-point) scan of each,
// each made the first time a test of the process asks for it (ctest runs every
// test in its own process; most need neither).
class Measure : public ::testing::Test {
 protected:
  struct Subject {
    double stature = 0;  // the synthesised body's own stature (truth), mm
    TriMesh mesh;
    Points scan;         // mm, z up, random yaw and offset
  };

  static void SetUpTestSuite() { dir_ = new fs::path(test::scratch_dir()); }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete subjects_[0];
    delete subjects_[1];
    subjects_[0] = subjects_[1] = nullptr;
  }

  static const Subject& subject(int i) {
    if (subjects_[i] == nullptr) {
      const Sex sex = i == 0 ? Sex::female : Sex::male;
      const Person p = sample_people(builtin_population(), sex, 1, 31 + std::uint64_t(i))[0];
      auto* s = new Subject;
      const SynthesisResult body = synthesize_body(p, {.arm_abduction_deg = 25});
      s->stature = measure(body.model).values["stature"];
      s->mesh = build_mesh(body.model);
      s->scan = simulate_scan(s->mesh, {}, 5 + std::uint64_t(i)).points;
      subjects_[i] = s;
    }
    return *subjects_[i];
  }
  static const Subject& woman() { return subject(0); }
  static const Subject& man() { return subject(1); }
  static fs::path dir() { return *dir_; }

  // Writes `points` as a binary PLY in the scratch folder.
  static fs::path write_scan(const std::string& name, const Points& points) {
    const fs::path p = dir() / name;
    write_points_ply(p, points);
    return p;
  }

  // Asserts that `sartor measure FILE ARGS` is refused: exit code 1, nothing on
  // stdout, a message that names the file and holds every `problem` part, and a
  // refusal by a stage that exists (not the stand-in of the fit to come).
  static void expect_refused(const fs::path& file, std::initializer_list<std::string> problem,
                             const std::string& args = "") {
    const RunResult r = sartor("measure " + quote(file) + " " + args);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_NE(r.err.find(file.string()), std::string::npos) << "message does not name the file: " << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
    for (const std::string& part : problem)
      EXPECT_NE(r.err.find(part), std::string::npos) << "message lacks \"" << part << "\": " << r.err;
    // The refusal, for whoever reads the test log.
    std::cout << "    " << r.err.substr(r.err.rfind("sartor: error:") == std::string::npos ? 0 : r.err.rfind("sartor: error:"));
    EXPECT_EQ(r.err.find("not implemented"), std::string::npos)
        << "refused only because the fitting stage is missing: " << r.err;
  }

  // Runs `sartor measure FILE --json ARGS` and checks it measured the body: exit
  // code 0, every catalogue measurement present, stature within 10 mm of the truth (a
  // sanity check: accuracy is bench_scan's business).
  static json expect_measured(const fs::path& file, double true_stature, const std::string& args = "") {
    const RunResult r = sartor("measure " + quote(file) + " --json " + args);
    EXPECT_EQ(r.code, 0) << r.err;
    if (r.code != 0) return {};
    const json doc = json::parse(r.out);
    const Catalogue& cat = builtin_catalogue();
    EXPECT_EQ(doc["measurements"].size(), cat.size());
    const json& stature = doc["measurements"]["stature"]["value"];
    EXPECT_TRUE(stature.is_number()) << stature;
    if (stature.is_number()) {
      EXPECT_NEAR(stature.get<double>(), true_stature, 10.0);
    }
    return doc;
  }

  static fs::path* dir_;
  static Subject* subjects_[2];
};
fs::path* Measure::dir_ = nullptr;
Measure::Subject* Measure::subjects_[2] = {nullptr, nullptr};

// Points spread over the surface of a mesh, area-weighted, with 1 mm noise.
Points sample_surface(const TriMesh& mesh, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<double> cumulative;
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 1);
  Points p(n, 3);
  for (int i = 0; i < n; ++i) {
    const auto it = std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total);
    const Eigen::Index f = std::min<Eigen::Index>(it - cumulative.begin(), mesh.faces.rows() - 1);
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    const Vec3 q = a + s * (b - a) + t * (c - a) + Vec3::Constant(noise(rng) * 0.577);
    p.row(i) = q.transpose();
  }
  return p;
}

Points concat(const std::vector<Points>& parts) {
  Eigen::Index n = 0;
  for (const Points& p : parts) n += p.rows();
  Points out(n, 3);
  Eigen::Index at = 0;
  for (const Points& p : parts) {
    out.middleRows(at, p.rows()) = p;
    at += p.rows();
  }
  return out;
}

// A binary little-endian PLY of float x, y, z written by hand (write_points_ply
// refuses non-finite values, which is what these tests need).
std::string raw_ply(const std::vector<std::array<float, 3>>& pts) {
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(pts.size()) +
                  "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : pts) s.append(reinterpret_cast<const char*>(p.data()), sizeof(float) * 3);
  return s;
}

// ---- unreadable files ----------------------------------------------------------

TEST_F(Measure, empty_file_is_refused) {
  const fs::path p = dir() / "empty.ply";
  test::write_file(p, "");
  expect_refused(p, {"empty"});
}

TEST_F(Measure, truncated_ply_is_refused) {
  const fs::path whole = write_scan("whole.ply", woman().scan);
  const std::string bytes = test::slurp(whole);
  const fs::path p = dir() / "truncated.ply";
  test::write_file(p, bytes.substr(0, bytes.size() / 2));
  expect_refused(p, {"truncated"});
}

TEST_F(Measure, unknown_extension_is_refused) {
  const fs::path p = dir() / "scan.dat";
  test::write_file(p, std::string("\x01\x02\x03 some bytes that are no scan\n", 31));
  expect_refused(p, {"unknown format"});
}

TEST_F(Measure, wrong_magic_is_refused) {
  const fs::path p = dir() / "not_a_ply.ply";
  // A PNG signature and some bytes under a .ply name.
  test::write_file(p, std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  expect_refused(p, {"not a PLY file"});
}

TEST_F(Measure, nan_coordinate_is_refused) {
  std::vector<std::array<float, 3>> pts;
  for (Eigen::Index i = 0; i < 30'000; ++i)
    pts.push_back({float(woman().scan(i, 0)), float(woman().scan(i, 1)), float(woman().scan(i, 2))});
  pts[1234][1] = std::nanf("");
  const fs::path p = dir() / "nan.ply";
  test::write_file(p, raw_ply(pts));
  expect_refused(p, {"finite"});
}

TEST_F(Measure, infinite_coordinate_in_a_point_list_is_refused) {
  std::string text;
  for (Eigen::Index i = 0; i < 25'000; ++i)
    text += fmt::format("{:.1f} {:.1f} {:.1f}\n", woman().scan(i, 0), woman().scan(i, 1),
                        i == 777 ? INFINITY : woman().scan(i, 2));
  const fs::path p = dir() / "inf.xyz";
  test::write_file(p, text);
  expect_refused(p, {"finite"});
}

// ---- clouds that are no (whole, single) person ---------------------------------

TEST_F(Measure, too_few_points_after_filtering_is_refused) {
  // 15,000 body points and 15,000 stray points: enough to read, too few once the
  // strays are gone.
  const Points body = sample_surface(woman().mesh, 15'000, 3);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> xy(-1000, 1000), z(0, 2200);
  Points strays(15'000, 3);
  for (Eigen::Index i = 0; i < strays.rows(); ++i) strays.row(i) << xy(rng), xy(rng), z(rng);
  const fs::path p = write_scan("sparse.ply", concat({body, strays}));
  expect_refused(p, {"20,000"});
}

TEST_F(Measure, box_is_refused) {
  const Points p = sample_surface(test::box(Vec3(-150, -250, 0), Vec3(150, 250, 1700)), 200'000, 5);
  expect_refused(write_scan("box.ply", p), {});
}

TEST_F(Measure, sphere_is_refused) {
  const Points p = sample_surface(test::icosphere(900, 4, Vec3(0, 0, 900)), 200'000, 6);
  expect_refused(write_scan("sphere.ply", p), {"up axis"});
}

TEST_F(Measure, chair_is_refused) {
  // A seat at knee height on four legs, with a tall back: as tall as a short
  // person, so only the shape can refuse it.
  const TriMesh seat = test::box(Vec3(-225, -225, 420), Vec3(225, 225, 450));
  const TriMesh back = test::box(Vec3(-225, -225, 450), Vec3(-195, 225, 1300));
  TriMesh chair = test::merge(seat, back);
  for (const double x : {-205.0, 205.0})
    for (const double y : {-205.0, 205.0}) {
      TriMesh leg = test::cylinder(18, 420, 16, 8, true);
      leg.vertices.col(0).array() += x;
      leg.vertices.col(1).array() += y;
      chair = test::merge(chair, leg);
    }
  expect_refused(write_scan("chair.ply", sample_surface(chair, 200'000, 7)), {});
}

TEST_F(Measure, two_people_side_by_side_are_refused) {
  // Two scans merged, the second person a metre to the side (fitting stage).
  Points second = man().scan;
  second.col(1).array() += 1000;
  expect_refused(write_scan("two_people.ply", concat({woman().scan, second})), {});
}

TEST_F(Measure, upper_half_of_a_body_is_refused) {
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < woman().scan.rows(); ++i)
    if (woman().scan(i, 2) > 0.5 * woman().stature) keep.push_back(i);
  Points upper(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) upper.row(Eigen::Index(k)) = woman().scan.row(keep[k]);
  expect_refused(write_scan("upper_half.ply", upper), {});
}

TEST_F(Measure, body_cut_off_at_the_knees_is_refused) {
  // Partial but with a plausible height (about 1.2-1.3 m): the fitting stage
  // has to see that the legs end above the knees.
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < man().scan.rows(); ++i)
    if (man().scan(i, 2) > 0.3 * man().stature) keep.push_back(i);
  Points cut(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) cut.row(Eigen::Index(k)) = man().scan.row(keep[k]);
  expect_refused(write_scan("no_lower_legs.ply", cut), {});
}

TEST_F(Measure, thirty_metre_body_is_refused) {
  const Points giant = woman().scan * (30'000.0 / woman().stature);
  expect_refused(write_scan("giant.ply", giant), {"implausible in every unit"});
}

// ---- outputs ----------------------------------------------------------------------

TEST_F(Measure, refused_scan_writes_no_output) {
  const Points p = sample_surface(test::icosphere(900, 3, Vec3(0, 0, 900)), 50'000, 8);
  const fs::path scan = write_scan("ball.ply", p);
  const fs::path out = dir() / "refused";
  fs::create_directories(out);
  const RunResult r = sartor("measure " + quote(scan) + " --model " + quote(out / "b.model.json") +
                             " --mesh " + quote(out / "b.glb"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_TRUE(fs::is_empty(out)) << "a refused scan left files in " << out;
}

TEST_F(Measure, unknown_mesh_extension_is_refused_before_reading) {
  const fs::path missing = dir() / "never_read.ply";
  const RunResult r = sartor("measure " + quote(missing) + " --mesh " + quote(dir() / "body.xyz"));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("body.xyz"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mesh format"), std::string::npos) << r.err;
}

TEST_F(Measure, help_lists_every_option) {
  const RunResult r = sartor("measure --help");
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* opt : {"--json", "--units", "--up", "--model", "--mesh", "--report"})
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
}

TEST_F(Measure, bad_units_is_a_usage_error) {
  const RunResult r = sartor("measure " + quote(dir() / "x.ply") + " --units furlong");
  EXPECT_EQ(r.code, 2) << r.err;
}

// ---- good scans (these need the fitting stage) ---------------------------------------

TEST_F(Measure, scan_in_metres_measures) {
  const fs::path p = write_scan("metres.ply", woman().scan / 1000.0);
  const fs::path out = dir() / "metres_out";
  fs::create_directories(out);
  const json doc = expect_measured(p, woman().stature,
                                   "--report --model " + quote(out / "m.model.json") + " --mesh " +
                                       quote(out / "m.glb"));
  if (doc.is_null()) return;
  EXPECT_EQ(doc["report"]["unit"], "m");
  EXPECT_TRUE(doc["report"]["unit_detected"].get<bool>());
  EXPECT_TRUE(fs::is_regular_file(out / "m.model.json"));
  EXPECT_TRUE(fs::is_regular_file(out / "m.glb"));
  // The units given agree with the units detected.
  expect_measured(p, woman().stature, "--units m");
}

TEST_F(Measure, scan_with_y_up_measures) {
  // (x, y, z) -> (y, z, x) is a rotation that puts the body's height on y.
  const Points& s = man().scan;
  Points yup(s.rows(), 3);
  yup.col(0) = s.col(1);
  yup.col(1) = s.col(2);
  yup.col(2) = s.col(0);
  const fs::path p = write_scan("y_up.ply", yup);
  const json doc = expect_measured(p, man().stature, "--report");
  if (!doc.is_null()) {
    EXPECT_EQ(doc["report"]["up_axis"], "y");
    EXPECT_TRUE(doc["report"]["up_detected"].get<bool>());
  }
  expect_measured(p, man().stature, "--up y");
}

TEST_F(Measure, table_output_lists_every_measurement) {
  const fs::path p = write_scan("table.ply", woman().scan);
  const RunResult r = sartor("measure " + quote(p) + " --report");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const MeasurementSpec& spec : builtin_catalogue().measurements)
    EXPECT_NE(r.out.find(spec.name), std::string::npos) << spec.name;
  EXPECT_NE(r.out.find("quality report"), std::string::npos);
}

}  // namespace
}  // namespace sartor
