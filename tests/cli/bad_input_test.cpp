// The bad-input corpus: broken files fed to the readers (read_scan, read_mesh,
// read_model) and to the commands that read them (`sartor scan-sim`, `sartor
// view`, `sartor export`). Each case must end in a clear message that names the
// file, exit code 1 and no output file, half-written or whole. Headers that claim
// 20 million points over a tiny body must be refused at once, without the
// allocation they ask for.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "modeling/io/read_scan.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

// ---- building broken files -----------------------------------------------------

void put_u32(std::string& s, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
void put_f32(std::string& s, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put_u32(s, u);
}

std::string binary_ply_header(std::uint64_t vertices) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
}

// Binary STL: 80-byte header, the triangle count it claims, then `real` triangles.
std::string binary_stl(std::uint32_t claimed, int real, float first = 0) {
  std::string s(80, ' ');
  s.replace(0, 10, "binary stl");
  put_u32(s, claimed);
  for (int t = 0; t < real; ++t) {
    for (int k = 0; k < 12; ++k) put_f32(s, k == 3 ? first : static_cast<float>(k + t));
    s += std::string(2, '\0');
  }
  return s;
}

// A glTF binary whose position accessor claims `count` vertices over a 36-byte
// buffer (one triangle).
std::string glb_claiming(std::uint64_t count) {
  std::string bin;
  for (int k = 0; k < 9; ++k) put_f32(bin, static_cast<float>(k));
  std::string json =
      "{\"asset\":{\"version\":\"2.0\"},\"meshes\":[{\"primitives\":[{\"attributes\":"
      "{\"POSITION\":0}}]}],\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"scene\":0,"
      "\"buffers\":[{\"byteLength\":36}],\"bufferViews\":[{\"buffer\":0,\"byteLength\":36}],"
      "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":" +
      std::to_string(count) + ",\"type\":\"VEC3\"}]}";
  while (json.size() % 4) json.push_back(' ');
  std::string out = "glTF";
  put_u32(out, 2);
  put_u32(out, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  put_u32(out, static_cast<std::uint32_t>(json.size()));
  out += "JSON" + json;
  put_u32(out, static_cast<std::uint32_t>(bin.size()));
  out.append("BIN\0", 4);
  return out + bin;
}

std::string ten_points_xyz() {
  std::string s;
  for (int i = 0; i < 10; ++i) s += std::to_string(i) + " " + std::to_string(2 * i) + " 100\n";
  return s;
}

struct Case {
  std::string file;     // name in the scratch folder
  std::string bytes;    // its content
  std::string problem;  // a phrase the message must hold (besides the file name)
};

// Every case is broken for every reader of meshes and scans.
std::vector<Case> broken_files(const fs::path& dir) {
  std::vector<Case> cases{
      {"empty.ply", "", "empty file"},
      {"empty.obj", "", "empty file"},
      {"empty.stl", "", "empty file"},
      {"empty.glb", "", "empty file"},
      {"empty.xyz", "", "empty file"},
      {"truncated.ply", binary_ply_header(100) + std::string(12 * 50, '\0'), "truncated"},
      {"truncated.stl", binary_stl(10, 4), "truncated"},
      {"wrong-magic.ply", "plx\nformat ascii 1.0\nelement vertex 1\nend_header\n1 2 3\n",
       "not a PLY file"},
      {"wrong-magic.glb", "glTX" + std::string(40, '\0'), "not a GLB file"},
      {"wrong-magic.drc", "DRACX" + std::string(40, '\1'), "not a Draco file"},
      {"nan.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
       "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
       "non-finite"},
      {"inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite"},
      {"nan.stl", binary_stl(1, 1, std::nanf("")), "non-finite"},
      {"inf.xyz", "0 0 0\n1e999 0 0\n", ""},  // read_mesh: "no faces" comes first
      {"huge-header.ply", binary_ply_header(20'000'000) + std::string(120, '\0'), "truncated"},
      {"huge-header-ascii.ply",
       "ply\nformat ascii 1.0\nelement vertex 20000000\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n1 1 1\n",
       "20000000"},
      {"huge-count.stl", binary_stl(20'000'000, 2), "truncated"},
      {"huge-accessor.glb", glb_claiming(20'000'000), "20000000"},
      {"unknown.dat", "hello\n", "unknown format"},
  };
  // Half of a valid Draco file and of a valid GLB.
  write_mesh(dir / "whole.drc", test::icosphere(100, 2));
  write_mesh(dir / "whole.glb", test::icosphere(100, 2));
  const std::string drc = test::slurp(dir / "whole.drc"), glb = test::slurp(dir / "whole.glb");
  cases.push_back({"half.drc", drc.substr(0, drc.size() / 2), ""});
  cases.push_back({"half.glb", glb.substr(0, glb.size() / 2), ""});
  for (const Case& c : cases) test::write_file(dir / c.file, c.bytes);
  return cases;
}

bool is_root() { return ::geteuid() == 0; }

// ---- the readers -----------------------------------------------------------------

TEST(BadInput, readers_name_the_file_and_the_problem) {
  const fs::path dir = test::scratch_dir();
  for (const Case& c : broken_files(dir)) {
    const std::string path = (dir / c.file).string();
    SCOPED_TRACE(c.file);
    bool thrown = false;
    try {
      read_scan(dir / c.file);
    } catch (const IoError& e) {
      thrown = true;
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.problem), std::string::npos) << e.what();
    } catch (const InvalidInputError& e) {
      thrown = true;
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.problem), std::string::npos) << e.what();
    }
    EXPECT_TRUE(thrown) << "read_scan accepted it";
    EXPECT_TRUE(test::throws_with<IoError>([&] { read_mesh(dir / c.file); }, {path, c.problem}));
  }
}

TEST(BadInput, a_directory_and_a_fifo_are_not_files) {
  const fs::path dir = test::scratch_dir();
  fs::create_directories(dir / "folder.ply");
  EXPECT_TRUE(test::throws_with<IoError>([&] { read_scan(dir / "folder.ply"); },
                                         {(dir / "folder.ply").string(), "is a directory"}));
  ASSERT_EQ(::mkfifo((dir / "pipe.ply").c_str(), 0600), 0);
  EXPECT_TRUE(test::throws_with<IoError>([&] { read_scan(dir / "pipe.ply"); },
                                         {(dir / "pipe.ply").string(), "not a regular file"}));
  EXPECT_TRUE(test::throws_with<IoError>([&] { read_model(dir / "folder.ply"); },
                                         {(dir / "folder.ply").string()}));
}

TEST(BadInput, a_non_finite_point_in_a_list_is_named_by_its_line) {
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "inf.xyz", "0 0 0\n1e999 0 0\n");
  test::write_file(dir / "nan.csv", "x,y,z\n0,0,0\n1,2,3\n0,nan,0\n");
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { read_scan(dir / "inf.xyz"); },
                                                   {(dir / "inf.xyz").string(), "line 2"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { read_scan(dir / "nan.csv"); },
                                                   {(dir / "nan.csv").string(), "line 4"}));
}

TEST(BadInput, ten_points_are_read_as_ten_points) {
  // Ten points are a valid file; refusing them as a scan is the pipeline's job
  // (too few points for a body), not the reader's.
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "ten.xyz", ten_points_xyz());
  EXPECT_EQ(read_scan(dir / "ten.xyz").points.rows(), 10);
  EXPECT_TRUE(test::throws_with<IoError>([&] { read_mesh(dir / "ten.xyz"); },
                                         {(dir / "ten.xyz").string(), "no faces"}));
}

// ---- the commands ----------------------------------------------------------------

using test::Measured;

TEST(BadInput, scan_sim_and_view_fail_with_exit_1_naming_the_file_and_write_nothing) {
  const fs::path dir = test::scratch_dir();
  std::vector<Case> cases = broken_files(dir);
  test::write_file(dir / "ten.xyz", ten_points_xyz());
  cases.push_back({"ten.xyz", "", "no faces"});
  fs::create_directories(dir / "folder.obj");
  cases.push_back({"folder.obj", "", "is a directory"});
  cases.push_back({"missing.stl", "", "no such file"});
  const fs::path out = dir / "out";
  fs::create_directories(out);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = (dir / c.file).string();
    const Measured scan = test::run_measured({"scan-sim", path, "-o", (out / "scan.ply").string()},
                                     dir / "err.txt");
    EXPECT_EQ(scan.code, 1) << scan.err;
    EXPECT_NE(scan.err.find(path), std::string::npos) << scan.err;
    EXPECT_NE(scan.err.find(c.problem), std::string::npos) << scan.err;
    const Measured view = test::run_measured({"view", path, "-o", (out / "view.html").string()},
                                     dir / "err.txt");
    EXPECT_EQ(view.code, 1) << view.err;
    EXPECT_NE(view.err.find(path), std::string::npos) << view.err;
    EXPECT_TRUE(fs::is_empty(out)) << "something was written into " << out;
  }
}

TEST(BadInput, an_unreadable_file_is_refused_by_name) {
  const fs::path dir = test::scratch_dir();
  write_mesh(dir / "locked.ply", test::box({0, 0, 0}, {1, 1, 1}));
  fs::permissions(dir / "locked.ply", fs::perms::none);
  // As root, run as nobody (65534), who can still reach the scratch folder.
  const int uid = is_root() ? 65534 : -1;
  if (is_root()) fs::permissions(dir, fs::perms::all);  // nobody writes err.txt
  const std::string path = (dir / "locked.ply").string();
  for (const char* cmd : {"scan-sim", "view"}) {
    SCOPED_TRACE(cmd);
    const Measured m =
        test::run_measured({cmd, path, "-o", (dir / "out.ply").string()}, dir / "err.txt", uid);
    ASSERT_NE(m.code, 126) << "cannot switch to user " << uid;
    EXPECT_EQ(m.code, 1) << m.err;
    EXPECT_NE(m.err.find(path + ": cannot open: Permission denied"), std::string::npos) << m.err;
    EXPECT_FALSE(fs::exists(dir / "out.ply"));
  }
}

TEST(BadInput, headers_claiming_20_million_points_are_refused_at_once) {
  const fs::path dir = test::scratch_dir();
  broken_files(dir);
  // Peak memory above what the same command takes to refuse an empty file (the
  // program's own baseline: under AddressSanitizer its runtime alone holds some
  // 340 MB); honouring any of these headers would take 240-480 MB more.
  test::write_file(dir / "empty-baseline.ply", "");
  const Measured base = test::run_measured({"scan-sim", (dir / "empty-baseline.ply").string(), "-o",
                                    (dir / "scan.ply").string()},
                                   dir / "err.txt");
  const long kCapKb = base.max_rss_kb + 100 * 1024;
  for (const char* file : {"huge-header.ply", "huge-header-ascii.ply", "huge-count.stl",
                           "huge-accessor.glb"}) {
    SCOPED_TRACE(file);
    const Measured m = test::run_measured({"scan-sim", (dir / file).string(), "-o",
                                   (dir / "scan.ply").string()},
                                  dir / "err.txt");
    EXPECT_EQ(m.code, 1) << m.err;
    EXPECT_NE(m.err.find((dir / file).string()), std::string::npos) << m.err;
    EXPECT_LT(m.max_rss_kb, kCapKb) << "peak memory " << m.max_rss_kb / 1024 << " MB";
    EXPECT_LT(m.seconds, 10.0);
    EXPECT_FALSE(fs::exists(dir / "scan.ply"));
  }
}

TEST(BadInput, export_refuses_broken_model_files_by_name) {
  const fs::path dir = test::scratch_dir();
  const std::vector<Case> cases{
      {"empty.model.json", "", "not valid JSON"},
      {"truncated.model.json", "{\"format\": \"sartor-feature-model\", \"sections\": {",
       "not valid JSON"},
      {"wrong-format.model.json", "{\"format\": \"something-else\"}", "format"},
      {"array.model.json", "[1, 2, 3]", "JSON object"},
      {"nan.model.json", "{\"format\": \"sartor-feature-model\", \"x\": NaN}", "not valid JSON"},
  };
  for (const Case& c : cases) test::write_file(dir / c.file, c.bytes);
  fs::create_directories(dir / "folder.model.json");
  fs::create_directories(dir / "out");
  for (const std::string file : {"empty.model.json", "truncated.model.json",
                                 "wrong-format.model.json", "array.model.json", "nan.model.json",
                                 "folder.model.json", "missing.model.json"}) {
    SCOPED_TRACE(file);
    const std::string path = (dir / file).string();
    for (const char* target : {"body.glb", "body.smis"}) {
      const Measured m =
          test::run_measured({"export", path, "-o", (dir / "out" / target).string()}, dir / "err.txt");
      EXPECT_EQ(m.code, 1) << m.err;
      EXPECT_NE(m.err.find(path), std::string::npos) << m.err;
    }
    for (const Case& c : cases)
      if (c.file == file) {
        const Measured m = test::run_measured({"export", path, "-o", (dir / "out" / "b.stl").string()},
                                      dir / "err.txt");
        EXPECT_NE(m.err.find(c.problem), std::string::npos) << m.err;
      }
    EXPECT_TRUE(fs::is_empty(dir / "out"));
  }
}

}  // namespace
}  // namespace sartor
