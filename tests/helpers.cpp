#include "tests/helpers.h"

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace sartor::test {

std::optional<std::filesystem::path> shared_data() {
  std::filesystem::path p = SARTOR_SHARED_DATA;
  if (std::filesystem::exists(p / "README.md")) return p;
  return std::nullopt;
}

std::string sartor_binary() { return SARTOR_BINARY; }

std::filesystem::path scratch_dir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "x";
  auto dir = std::filesystem::temp_directory_path() /
             ("sartor-test-" + std::to_string(::getpid()) + "-" +
              std::to_string(counter++) + "-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

int run(const std::string& command, std::string* out, std::string* err) {
  auto dir = std::filesystem::temp_directory_path();
  static std::atomic<int> counter{0};
  auto tag = std::to_string(::getpid()) + "-" + std::to_string(counter++);
  auto out_path = dir / ("sartor-run-" + tag + ".out");
  auto err_path = dir / ("sartor-run-" + tag + ".err");
  std::string full = "(" + command + ") >" + out_path.string() + " 2>" + err_path.string();
  int status = std::system(full.c_str());
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  if (out) *out = slurp(out_path);
  if (err) *err = slurp(err_path);
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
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

}  // namespace sartor::test
