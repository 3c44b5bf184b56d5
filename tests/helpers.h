#pragma once
/// \file Fixtures shared by the test suites.

#include <gtest/gtest.h>

#include <array>
#include <exception>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::test {

/// ../shared/data beside the repository, or nullopt when it is absent.
std::optional<std::filesystem::path> shared_data();

/// The built sartor executable.
std::string sartor_binary();

/// A fresh empty folder under the system temp dir, unique per call. The test
/// program removes its folders at its end when every test passed; after a failure,
/// or with SARTOR_KEEP_SCRATCH set in the environment, they stay.
std::filesystem::path scratch_dir();

/// Run a shell command; returns its exit code and fills `out` with stdout
/// (stderr goes to `err` when given).
int run(const std::string& command, std::string* out = nullptr, std::string* err = nullptr);

// ---- headless chromium (the browser tests) -------------------------------------

/// The path of Debian's chromium ("" when it is not installed).
std::string find_chromium();

/// A headless chromium command line, offline: no network services, a fresh
/// profile in `profile`, WebGL on SwiftShader (the software renderer; there is no
/// GPU), console messages logged on stderr; add --dump-dom or --screenshot and a URL.
std::string chromium_command(const std::string& chromium, const std::filesystem::path& profile,
                             const std::string& window_size = "1000,760");

/// The console messages in chromium's stderr (lines with ":CONSOLE"), leaving out
/// SwiftShader's performance note about reading pixels back for a screenshot.
std::vector<std::string> console_lines(const std::string& log);
/// `p` single-quoted for the shell (a quote inside it escaped), for the command
/// lines of run() and sartor().
std::string quote(const std::filesystem::path& p);

/// What one run of the sartor program gave: its exit code, stdout and stderr.
struct RunResult {
  int code = -1;
  std::string out, err;
};

/// Run `sartor ARGS` through the shell (so quote() every path in `args`).
RunResult sartor(const std::string& args);

/// A run of the sartor program with its cost.
struct Measured {
  int code = -1;         ///< exit code, or 128 + the signal that ended it
  std::string err;       ///< its stderr
  double seconds = 0;    ///< wall time
  double cpu_seconds = 0;  ///< user + system time of the child
  long max_rss_kb = 0;   ///< peak resident memory of the child
};

/// Run the sartor program with `args` (no shell), stderr into `err_file`, stdout
/// discarded. With `uid` >= 0 the child drops to that user first (root reads any
/// file, so an unreadable file needs an ordinary user); exit code 126 means it
/// could not.
Measured run_measured(const std::vector<std::string>& args, const std::filesystem::path& err_file,
                      int uid = -1);

/// #n by 3 points on an ellipse in the z = `z` plane, semi-axes a (x) and b (y).
modeling::Points ellipse_ring(double a, double b, int n, double z = 0);

/// #n by 3 points on the side of a vertical cylinder (radius r, height h),
/// with Gaussian noise of sd `noise` (mm) along the normal.
modeling::Points cylinder_cloud(double r, double h, int n, double noise = 0,
                                unsigned seed = 1);

/// Write `bytes` to `path` as they are (binary); fails the test when it cannot.
void write_file(const std::filesystem::path& path, std::string_view bytes);

/// The whole file as bytes ("" when it cannot be read).
std::string slurp(const std::filesystem::path& path);

/// Passes when fn throws exactly E (or a subclass) and its message holds every
/// part; use as EXPECT_TRUE(throws_with<IoError>([&] { ... }, {"a.ply", "line 3"})).
template <typename E, typename Fn>
::testing::AssertionResult throws_with(Fn&& fn, std::initializer_list<std::string_view> parts) {
  try {
    fn();
  } catch (const E& e) {
    const std::string msg = e.what();
    for (const std::string_view part : parts) {
      if (msg.find(part) == std::string::npos)
        return ::testing::AssertionFailure() << "message \"" << msg << "\" lacks \"" << part << "\"";
    }
    return ::testing::AssertionSuccess() << msg;
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "wrong exception type: " << e.what();
  }
  return ::testing::AssertionFailure() << "no exception";
}

// ---- analytic meshes (mm) ----------------------------------------------------

/// A mesh from a vertex list and triangles (indices into `v`).
modeling::TriMesh make_mesh(const std::vector<modeling::Vec3>& v,
                            const std::vector<std::array<int, 3>>& f);

/// The icosahedron subdivided `levels` times onto a sphere of `radius` about
/// `centre`, outward faces: 20 * 4^levels faces.
modeling::TriMesh icosphere(double radius, int levels,
                            const modeling::Vec3& centre = modeling::Vec3::Zero());

/// The axis-aligned box [lo, hi], 8 vertices and 12 outward triangles.
modeling::TriMesh box(const modeling::Vec3& lo, const modeling::Vec3& hi);

/// A z-axis cylinder of radius r from z = 0 to h, n segments round and `rings`
/// rows of quads (two triangles each), outward faces; with caps (centre fans) it
/// is closed.
modeling::TriMesh cylinder(double r, double h, int n, int rings, bool caps);

/// A torus about the z axis (tube centre radius big_r, tube radius small_r), n
/// segments round the axis and m round the tube; closed, genus one.
modeling::TriMesh torus(double big_r, double small_r, int n, int m);

/// Both meshes as one (b's vertices after a's), connectivity left apart.
modeling::TriMesh merge(const modeling::TriMesh& a, const modeling::TriMesh& b);

}  // namespace sartor::test

/// Skips the test when ../shared/data is absent; defines `data` (a path).
#define SARTOR_REQUIRE_SHARED_DATA(data)                              \
  const auto data##_opt = ::sartor::test::shared_data();               \
  if (!data##_opt) GTEST_SKIP() << "../shared/data is absent";          \
  const std::filesystem::path data = *data##_opt
