#include "tests/helpers.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <utility>
#include <vector>

namespace sartor::test {

std::optional<std::filesystem::path> shared_data() {
  std::filesystem::path p = SARTOR_SHARED_DATA;
  if (std::filesystem::exists(p / "README.md")) return p;
  return std::nullopt;
}

std::string sartor_binary() { return SARTOR_BINARY; }

namespace {

std::mutex scratch_mutex;
std::vector<std::filesystem::path> scratch_dirs;  // every folder scratch_dir() made

// At the end of a test program in which every test passed, its scratch folders
// go; a run with a failure keeps them, to look at what it wrote (so does any run
// with SARTOR_KEEP_SCRATCH set). A suite may share one folder among its tests,
// so nothing goes earlier.
class ScratchCleaner : public ::testing::EmptyTestEventListener {
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override {
    if (!unit.Passed() || std::getenv("SARTOR_KEEP_SCRATCH")) return;
    const std::lock_guard lock(scratch_mutex);
    for (const auto& dir : scratch_dirs) {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
    scratch_dirs.clear();
  }
};

}  // namespace

std::filesystem::path scratch_dir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "x";
  auto dir = std::filesystem::temp_directory_path() /
             ("sartor-test-" + std::to_string(::getpid()) + "-" +
              std::to_string(counter++) + "-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  static const bool registered = [] {
    ::testing::UnitTest::GetInstance()->listeners().Append(new ScratchCleaner);  // gtest owns it
    return true;
  }();
  (void)registered;
  const std::lock_guard lock(scratch_mutex);
  scratch_dirs.push_back(dir);
  return dir;
}

std::string find_chromium() {
  for (const char* name : {"chromium", "chromium-browser"}) {
    std::string out;
    if (run(std::string("command -v ") + name, &out) == 0 && !out.empty()) {
      while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
      return out;
    }
  }
  return {};
}

std::string chromium_command(const std::string& chromium, const std::filesystem::path& profile,
                             const std::string& window_size) {
  return "timeout 120 " + quote(chromium) +
         " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
         " --disable-background-networking --disable-component-update --disable-sync"
         " --use-angle=swiftshader --enable-unsafe-swiftshader --enable-logging=stderr --v=0"
         " --window-size=" + window_size + " --user-data-dir=" + quote(profile);
}

std::vector<std::string> console_lines(const std::string& log) {
  std::vector<std::string> lines;
  std::size_t a = 0;
  while (a < log.size()) {
    std::size_t b = log.find('\n', a);
    if (b == std::string::npos) b = log.size();
    const std::string line = log.substr(a, b - a);
    // SwiftShader's note that reading pixels back (for the screenshot) stalls
    // the pipeline is a driver performance message, not the page's.
    if (line.find(":CONSOLE") != std::string::npos &&
        line.find("GL Driver Message (OpenGL, Performance") == std::string::npos)
      lines.push_back(line);
    a = b + 1;
  }
  return lines;
}

int run(const std::string& command, std::string* out, std::string* err) {
  auto dir = std::filesystem::temp_directory_path();
  static std::atomic<int> counter{0};
  auto tag = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  auto out_path = dir / ("sartor-run-" + tag + ".out");
  auto err_path = dir / ("sartor-run-" + tag + ".err");
  std::string full = "(" + command + ") >" + out_path.string() + " 2>" + err_path.string();
  int status = std::system(full.c_str());
  if (out) *out = slurp(out_path);
  if (err) *err = slurp(err_path);
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

std::string quote(const std::filesystem::path& p) {
  // Appending, not operator+: GCC 12 gives a false -Wrestrict warning on "'" + s + "'".
  std::string q(1, '\'');
  for (const char c : p.string()) {
    if (c == '\'') q.append("'\\''");
    else q.push_back(c);
  }
  q.push_back('\'');
  return q;
}

RunResult sartor(const std::string& args) {
  RunResult r;
  r.code = run(quote(sartor_binary()) + " " + args, &r.out, &r.err);
  return r;
}

Measured run_measured(const std::vector<std::string>& args, const std::filesystem::path& err_file,
                      int uid) {
  std::vector<std::string> argv_s{sartor_binary()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(fd, 2);
    ::dup2(null, 1);
    if (uid >= 0 && (::setgid(static_cast<gid_t>(uid)) != 0 || ::setuid(static_cast<uid_t>(uid)) != 0))
      ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  Measured m;
  int status = 0;
  rusage usage{};
  ::wait4(pid, &status, 0, &usage);
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  m.max_rss_kb = usage.ru_maxrss;
  m.cpu_seconds = double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                  double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) / 1e6;
  m.err = slurp(err_file);
  return m;
}

modeling::Points ellipse_ring(double a, double b, int n, double z) {
  modeling::Points p(n, 3);
  for (int i = 0; i < n; ++i) {
    double t = 2 * M_PI * i / n;
    p.row(i) << a * std::cos(t), b * std::sin(t), z;
  }
  return p;
}

modeling::Points cylinder_cloud(double r, double h, int n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, noise > 0 ? noise : 1);
  modeling::Points p(n, 3);
  for (int i = 0; i < n; ++i) {
    double t = 2 * M_PI * u(rng);
    double rr = r + (noise > 0 ? g(rng) : 0);
    p.row(i) << rr * std::cos(t), rr * std::sin(t), h * u(rng);
  }
  return p;
}

void write_file(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

modeling::TriMesh make_mesh(const std::vector<modeling::Vec3>& v,
                            const std::vector<std::array<int, 3>>& f) {
  modeling::TriMesh m;
  m.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    m.vertices.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i)
    m.faces.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
  return m;
}

modeling::TriMesh icosphere(double radius, int levels, const modeling::Vec3& centre) {
  using modeling::Vec3;
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    // Each edge's midpoint once, shared by the two faces on it.
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& [a, b, c] : f) {
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      g.push_back({a, ab, ca});
      g.push_back({b, bc, ab});
      g.push_back({c, ca, bc});
      g.push_back({ab, bc, ca});
    }
    f = std::move(g);
  }
  for (auto& p : v) p = centre + radius * p;
  return make_mesh(v, f);
}

modeling::TriMesh box(const modeling::Vec3& lo, const modeling::Vec3& hi) {
  std::vector<modeling::Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  // Two triangles per side: z = lo, z = hi, y = lo, y = hi, x = lo, x = hi.
  return make_mesh(v, {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                       {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}});
}

modeling::TriMesh cylinder(double r, double h, int n, int rings, bool caps) {
  std::vector<modeling::Vec3> v;
  std::vector<std::array<int, 3>> f;
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i < n; ++i)
      v.emplace_back(r * std::cos(2 * M_PI * i / n), r * std::sin(2 * M_PI * i / n), h * j / rings);
  auto at = [&](int i, int j) { return j * n + (i % n); };
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < n; ++i) {
      f.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      f.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  if (caps) {
    const int bottom = static_cast<int>(v.size()), top = bottom + 1;
    v.emplace_back(0, 0, 0);
    v.emplace_back(0, 0, h);
    for (int i = 0; i < n; ++i) {
      f.push_back({bottom, at(i + 1, 0), at(i, 0)});
      f.push_back({top, at(i, rings), at(i + 1, rings)});
    }
  }
  return make_mesh(v, f);
}

modeling::TriMesh torus(double big_r, double small_r, int n, int m) {
  std::vector<modeling::Vec3> v;
  std::vector<std::array<int, 3>> f;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, w = 2 * M_PI * j / m;
      v.emplace_back((big_r + small_r * std::cos(w)) * std::cos(u),
                     (big_r + small_r * std::cos(w)) * std::sin(u), small_r * std::sin(w));
    }
  auto at = [&](int i, int j) { return (i % n) * m + (j % m); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      f.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      f.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return make_mesh(v, f);
}

modeling::TriMesh merge(const modeling::TriMesh& a, const modeling::TriMesh& b) {
  modeling::TriMesh m;
  m.vertices.resize(a.vertices.rows() + b.vertices.rows(), 3);
  m.vertices << a.vertices, b.vertices;
  m.faces.resize(a.faces.rows() + b.faces.rows(), 3);
  m.faces << a.faces, (b.faces.array() + static_cast<int>(a.vertices.rows())).matrix();
  return m;
}

}  // namespace sartor::test
