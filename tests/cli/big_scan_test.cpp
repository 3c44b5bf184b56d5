// A real 20-million-point body scan (240 MB of binary PLY) through `sartor
// measure`: the readers take up to 25 million points (ReadScanOptions), so it is
// processed, not refused, and must stay under a stated memory cap. The file is
// made from a simulated 200,000-point scan repeated 100 times with sub-millimetre
// jitter (the same body, sampled a hundred times as densely) and deleted
// afterwards. Takes about a minute and 240 MB of disk: label slow.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "modeling/io/read_scan.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;

constexpr std::int64_t kPoints = 20'000'000;
// What `sartor measure` may take for it: the points as read (24 bytes each, 480
// MB) and what the pipeline derives from them (measured: about 1.95 GB).
constexpr long kCapMb = 2500;

// Write `copies` jittered copies of `base` as one binary PLY, streaming, so the
// test itself never holds the 20 million points.
void write_dense_ply(const fs::path& path, const modeling::Points& base, int copies, unsigned seed) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\ncomment " << copies << " jittered copies of a simulated scan\n"
      << "element vertex " << base.rows() * copies
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  std::mt19937 rng(seed);
  std::normal_distribution<float> jitter(0.0f, 0.3f);  // mm
  std::vector<char> chunk(static_cast<std::size_t>(base.rows()) * 12);
  for (int c = 0; c < copies; ++c) {
    char* p = chunk.data();
    for (Eigen::Index i = 0; i < base.rows(); ++i)
      for (int k = 0; k < 3; ++k, p += 4) {
        const float v = static_cast<float>(base(i, k)) + (c ? jitter(rng) : 0.0f);
        std::memcpy(p, &v, 4);
      }
    out.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
  }
  ASSERT_TRUE(out.good()) << path;
}

TEST(BigScan, twenty_million_points_are_processed_within_the_memory_cap) {
  const fs::path dir = test::scratch_dir();
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{dir};
  std::string err;
  ASSERT_EQ(test::run(test::sartor_binary() + " -q synth --count 1 --seed 4 --sex female --points 200000 --out " +
                          test::quote(dir / "synth"),
                      nullptr, &err),
            0)
      << err;
  fs::path small;
  for (const auto& e : fs::directory_iterator(dir / "synth"))
    if (e.path().string().ends_with(".scan.ply")) small = e.path();
  ASSERT_FALSE(small.empty()) << "sartor synth wrote no scan";
  const modeling::Points base = modeling::read_scan(small).points;
  ASSERT_GT(base.rows(), 100'000);
  const int copies = static_cast<int>((kPoints + base.rows() - 1) / base.rows());
  const fs::path big = dir / "twenty-million.ply";
  write_dense_ply(big, base, copies, 9);
  const std::int64_t points = base.rows() * copies;
  ASSERT_GE(points, kPoints);

  const test::Measured m = test::run_measured(
      {"measure", big.string(), "--model", (dir / "big.model.json").string()}, dir / "err.txt");
  std::printf("[ measured ] %lld points (%.0f MB of PLY): exit %d, %.1f s wall, %.1f s CPU, peak %ld MB\n",
              static_cast<long long>(points), double(fs::file_size(big)) / 1e6, m.code, m.seconds,
              m.cpu_seconds, m.max_rss_kb / 1024);
  EXPECT_EQ(m.code, 0) << m.err;
  EXPECT_TRUE(fs::exists(dir / "big.model.json"));
  EXPECT_LT(m.max_rss_kb / 1024, kCapMb) << "peak memory " << m.max_rss_kb / 1024 << " MB";
}

}  // namespace
}  // namespace sartor
