#include "modeling/io/read_scan.h"

#include <draco/compression/config/compression_shared.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>
#include <draco/point_cloud/point_cloud.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::throws_with;
using test::write_file;

// Appends v as the named PLY type in the given byte order.
void append_ply_value(std::string& out, std::string_view type, double v, bool big_endian) {
  const auto put = [&](auto x) {
    char b[sizeof x];
    std::memcpy(b, &x, sizeof x);
    if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof x);
    out.append(b, sizeof x);
  };
  if (type == "char" || type == "int8") return put(static_cast<std::int8_t>(v));
  if (type == "uchar" || type == "uint8") return put(static_cast<std::uint8_t>(v));
  if (type == "short" || type == "int16") return put(static_cast<std::int16_t>(v));
  if (type == "ushort" || type == "uint16") return put(static_cast<std::uint16_t>(v));
  if (type == "int" || type == "int32") return put(static_cast<std::int32_t>(v));
  if (type == "uint" || type == "uint32") return put(static_cast<std::uint32_t>(v));
  if (type == "float" || type == "float32") return put(static_cast<float>(v));
  if (type == "double" || type == "float64") return put(v);
  ADD_FAILURE() << "unknown type " << type;
}

struct Prop {
  std::string type;
  std::string name;
};

// A binary PLY with one vertex element of the given properties and rows.
std::string binary_ply(bool big_endian, const std::vector<Prop>& props,
                       const std::vector<std::vector<double>>& rows) {
  std::string out = fmt::format(
      "ply\nformat {} 1.0\ncomment made by read_scan_test\n"
      "element vertex {}\n",
      big_endian ? "binary_big_endian" : "binary_little_endian", rows.size());
  for (const Prop& p : props) out += "property " + p.type + " " + p.name + "\n";
  out += "end_header\n";
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < props.size(); ++i) {
      append_ply_value(out, props[i].type, row[i], big_endian);
    }
  }
  return out;
}

std::string ply_xyz_float(const std::vector<std::vector<double>>& rows) {
  return binary_ply(false, {{"float", "x"}, {"float", "y"}, {"float", "z"}}, rows);
}

const std::vector<std::vector<double>> kFourPoints = {
    {1.5, -2.25, 3}, {0.125, 1000.5, -7}, {-1, -2, -3}, {12, 0, 1600}};

void expect_points(const Points& p, const std::vector<std::vector<double>>& rows) {
  ASSERT_EQ(p.rows(), static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (int a = 0; a < 3; ++a) EXPECT_EQ(p(i, a), rows[i][a]) << "point " << i << " axis " << a;
  }
}

// ---- PLY -------------------------------------------------------------------

TEST(ReadScan, reads_ascii_ply_with_comments_extra_properties_and_faces) {
  const auto dir = test::scratch_dir();
  write_file(dir / "scan.ply",
             "ply\n"
             "format ascii 1.0\n"
             "comment scanner: four towers\n"
             "obj_info num_cols 4\n"
             "element vertex 4\n"
             "property float nx\nproperty float ny\nproperty float nz\n"
             "property float x\nproperty float y\nproperty float z\n"
             "property uchar red\nproperty uchar green\nproperty uchar blue\n"
             "element face 2\n"
             "property list uchar int vertex_indices\n"
             "element edge 1\n"
             "property int vertex1\nproperty int vertex2\n"
             "end_header\n"
             "0 0 1 1.5 -2.25 3 255 0 0\n"
             "0 0 1 0.125 1000.5 -7 0 255 0\n"
             "0 1 0 -1 -2 -3 0 0 255\n"
             "1 0 0 +12 0e0 1.6e3 10 20 30\n"
             "4 0 1 2 3\n"
             "3 0 2 3\n"
             "0 1\n");
  const ScanData scan = read_scan(dir / "scan.ply");
  EXPECT_EQ(scan.format, "ply-ascii");
  EXPECT_EQ(scan.points_in_file, 4u);
  expect_points(scan.points, kFourPoints);
}

TEST(ReadScan, reads_binary_little_endian_float_ply) {
  const auto dir = test::scratch_dir();
  write_file(dir / "scan.ply", ply_xyz_float(kFourPoints));
  const ScanData scan = read_scan(dir / "scan.ply");
  EXPECT_EQ(scan.format, "ply-binary-le");
  expect_points(scan.points, kFourPoints);
}

TEST(ReadScan, reads_binary_big_endian_double_ply) {
  const auto dir = test::scratch_dir();
  const std::vector<std::vector<double>> rows = {{0.1, 0.2, 0.3}, {-1e-9, 1e6 + 0.5, 1609.1234567}};
  write_file(dir / "scan.ply",
             binary_ply(true, {{"double", "x"}, {"double", "y"}, {"double", "z"}}, rows));
  const ScanData scan = read_scan(dir / "scan.ply");
  EXPECT_EQ(scan.format, "ply-binary-be");
  expect_points(scan.points, rows);
}

TEST(ReadScan, reads_every_ply_scalar_type_and_alias_in_both_byte_orders) {
  const auto dir = test::scratch_dir();
  const std::vector<std::string> types = {"char",  "uchar",  "short",   "ushort", "int",   "uint",
                                          "float", "double", "int8",    "uint8",  "int16", "uint16",
                                          "int32", "uint32", "float32", "float64"};
  for (const std::string& type : types) {
    const bool is_unsigned = type[0] == 'u';
    const std::vector<std::vector<double>> rows = {{1, 2, 3},
                                                   {is_unsigned ? 100.0 : -100.0, 0, 127}};
    for (const bool big : {false, true}) {
      SCOPED_TRACE(type + (big ? " big endian" : " little endian"));
      write_file(dir / "t.ply", binary_ply(big, {{type, "x"}, {type, "y"}, {type, "z"}}, rows));
      expect_points(read_scan(dir / "t.ply").points, rows);
    }
  }
}

TEST(ReadScan, reads_binary_ply_with_mixed_types_and_interleaved_extra_properties) {
  const auto dir = test::scratch_dir();
  const std::vector<Prop> props = {{"uchar", "red"},  {"float", "x"},      {"double", "quality"},
                                   {"short", "y"},    {"ushort", "flags"}, {"double", "z"},
                                   {"uchar", "green"}};
  const std::vector<std::vector<double>> rows = {{255, 1.5, 0.75, -3, 7, 1600.25, 9},
                                                 {0, -0.5, 1e300, 12000, 65535, -1, 255}};
  for (const bool big : {false, true}) {
    write_file(dir / "t.ply", binary_ply(big, props, rows));
    const Points p = read_scan(dir / "t.ply").points;
    expect_points(p, {{1.5, -3, 1600.25}, {-0.5, 12000, -1}});
  }
}

TEST(ReadScan, skips_list_elements_before_and_after_the_vertices_in_binary_ply) {
  const auto dir = test::scratch_dir();
  std::string ply =
      "ply\r\nformat binary_little_endian 1.0\r\n"
      "element face 2\r\nproperty list uchar int vertex_indices\r\nproperty uchar flag\r\n"
      "element vertex 2\r\nproperty float x\r\nproperty float y\r\nproperty list ushort float "
      "extra\r\nproperty float z\r\n"
      "element material 1\r\nproperty list uint uchar name\r\n"
      "end_header\r\n";
  const auto put = [&](std::string_view type, double v) { append_ply_value(ply, type, v, false); };
  put("uchar", 3), put("int", 0), put("int", 1), put("int", 0), put("uchar", 1);  // face 0
  put("uchar", 4);
  for (int i = 0; i < 4; ++i) put("int", 1);
  put("uchar", 0);  // face 1
  put("float", 1), put("float", 2), put("ushort", 2), put("float", 9), put("float", 9),
      put("float", 3);                                                  // vertex 0
  put("float", 4), put("float", 5), put("ushort", 0), put("float", 6);  // vertex 1
  put("uint", 3);
  ply += "abc";
  write_file(dir / "t.ply", ply);
  const ScanData scan = read_scan(dir / "t.ply");
  expect_points(scan.points, {{1, 2, 3}, {4, 5, 6}});
}

TEST(ReadScan, truncated_binary_ply_names_the_file_and_the_shortfall) {
  const auto dir = test::scratch_dir();
  std::string ply = ply_xyz_float(std::vector<std::vector<double>>(1000, {1, 2, 3}));
  ply.resize(ply.size() - 12 * 900 - 5);
  write_file(dir / "scan.ply", ply);
  EXPECT_TRUE(throws_with<IoError>(
      [&] { read_scan(dir / "scan.ply"); },
      {"scan.ply", "truncated", "1000 vertices", "12000 bytes", "only 1195 bytes follow"}));
}

TEST(ReadScan, absurd_vertex_count_is_rejected_before_allocating) {
  const auto dir = test::scratch_dir();
  for (const char* format : {"binary_little_endian", "ascii"}) {
    write_file(dir / "scan.ply",
               fmt::format("ply\nformat {} 1.0\nelement vertex 18446744073709551615\n"
                           "property float x\nproperty float y\nproperty float z\nend_header\n"
                           "0123456789ab",
                           format));
    EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "scan.ply"); },
                                     {"scan.ply", "truncated", "18446744073709551615"}));
  }
}

TEST(ReadScan, malformed_ply_headers_are_io_errors_naming_the_file) {
  const auto dir = test::scratch_dir();
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"ply\nformat ascii 1.0\nelement vertex 1\n" + xyz, "no end_header"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n1\n",
       "unknown property type"},
      {"ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nend_header\n1\n",
       "property before any element"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "end_header\n1 2\n",
       "no 'z' property"},
      {"ply\nformat ascii 1.0\nelement vertex abc\n" + xyz + "end_header\n", "element count"},
      {"ply\nelement vertex 1\n" + xyz + "end_header\n1 2 3\n", "no format line"},
      {"ply\nformat binary_middle_endian 1.0\nelement vertex 1\n" + xyz + "end_header\n",
       "unknown format"},
      {"ply\nformat ascii 1.0\nelemnt vertex 1\n" + xyz + "end_header\n", "unexpected keyword"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
       "end_header\n3 0 1 2\n",
       "no vertex element"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty list float float x\n"
       "property float y\nproperty float z\nend_header\n1 2 3\n",
       "not an integer type"},
  };
  for (const auto& [text, problem] : cases) {
    write_file(dir / "bad.ply", text);
    EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "bad.ply"); },
                                     {"bad.ply", "malformed", problem}));
  }
}

TEST(ReadScan, malformed_ply_data_is_an_io_error) {
  const auto dir = test::scratch_dir();
  write_file(dir / "bad.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n1 2 3\n4 five 6\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "bad.ply"); },
                                   {"bad.ply", "vertex 1", "'five' is not a number"}));
  write_file(dir / "short.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n1 2 3\n4 5 6\n7 8");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "short.ply"); }, {"short.ply", "truncated"}));
}

TEST(ReadScan, non_finite_coordinates_are_invalid_input) {
  const auto dir = test::scratch_dir();
  write_file(dir / "nan.ply",
             ply_xyz_float({{1, 2, 3}, {4, std::numeric_limits<double>::quiet_NaN(), 6}}));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "nan.ply"); },
                                             {"nan.ply", "vertex 1", "non-finite"}));
  write_file(dir / "inf.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n1 inf 3\n");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "inf.ply"); },
                                             {"inf.ply", "non-finite"}));
  write_file(dir / "inf.obj", "v 1 2 3\nv 1e999 0 0\n");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "inf.obj"); },
                                             {"inf.obj", "line 2", "non-finite"}));
  write_file(dir / "nan.xyz", "1 2 3\nnan 0 0\n");
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "nan.xyz"); },
                                             {"nan.xyz", "line 2", "non-finite"}));
}

TEST(ReadScan, more_points_than_max_points_is_invalid_input) {
  const auto dir = test::scratch_dir();
  const std::vector<std::vector<double>> ten(10, {1, 2, 3});
  write_file(dir / "big.ply", ply_xyz_float(ten));
  EXPECT_EQ(read_scan(dir / "big.ply", {.max_points = 10}).points.rows(), 10);
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "big.ply", {.max_points = 5}); },
                                             {"big.ply", "10 points", "max_points"}));
  std::string xyz;
  for (int i = 0; i < 10; ++i) xyz += fmt::format("{} 0 0\n", i);
  write_file(dir / "big.xyz", xyz);
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "big.xyz", {.max_points = 5}); },
                                             {"big.xyz", "max_points"}));
}

// ---- OBJ -------------------------------------------------------------------

TEST(ReadScan, reads_obj_vertices_and_ignores_everything_else) {
  const auto dir = test::scratch_dir();
  write_file(dir / "scan.obj",
             "# exported\r\nmtllib body.mtl\r\no body\r\n"
             "v 1.5 -2.25 3\r\n"
             "vn 0 0 1\r\nvt 0.5 0.5\r\n"
             "  v\t0.125 1000.5 -7 1.0\r\n"
             "v -1 -2 -3 0.5 0.5 0.5\r\n"
             "f 1/1/1 2/1/1 3/1/1\r\n"
             "v 12 0 1600");
  const ScanData scan = read_scan(dir / "scan.obj");
  EXPECT_EQ(scan.format, "obj");
  EXPECT_EQ(scan.points_in_file, 4u);
  expect_points(scan.points, kFourPoints);
}

TEST(ReadScan, obj_vertex_with_too_few_numbers_names_the_line) {
  const auto dir = test::scratch_dir();
  write_file(dir / "bad.obj", "v 1 2 3\n# ok\nv 1 2\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "bad.obj"); }, {"bad.obj", "line 3"}));
}

// ---- STL -------------------------------------------------------------------

// Two triangles sharing the edge (1,0,0)-(0,1,0): six corners, four points.
const std::vector<std::vector<double>> kSquareCorners = {{0, 0, 0}, {1, 0, 0},   {0, 1, 0},
                                                         {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0}};
const std::vector<std::vector<double>> kSquarePoints = {
    {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};

std::string binary_stl(std::string header, const std::vector<std::vector<double>>& corners,
                       std::uint32_t declared) {
  header.resize(80, '\0');
  std::string out = header;
  append_ply_value(out, "uint", declared, false);
  for (std::size_t c = 0; c < corners.size(); c += 3) {
    for (int k = 0; k < 3; ++k) append_ply_value(out, "float", 0, false);  // normal
    for (std::size_t v = c; v < c + 3; ++v) {
      for (int k = 0; k < 3; ++k) append_ply_value(out, "float", corners[v][k], false);
    }
    append_ply_value(out, "ushort", 0, false);
  }
  return out;
}

TEST(ReadScan, reads_ascii_stl_and_merges_shared_corners) {
  const auto dir = test::scratch_dir();
  std::string stl = "solid square\n";
  for (std::size_t c = 0; c < kSquareCorners.size(); c += 3) {
    stl += "  facet normal 0 0 1\n    outer loop\n";
    for (std::size_t v = c; v < c + 3; ++v) {
      stl += fmt::format("      vertex {} {} {}\n", kSquareCorners[v][0], kSquareCorners[v][1],
                         kSquareCorners[v][2]);
    }
    stl += "    endloop\n  endfacet\n";
  }
  stl += "endsolid square\n";
  write_file(dir / "scan.stl", stl);
  const ScanData scan = read_scan(dir / "scan.stl");
  EXPECT_EQ(scan.format, "stl-ascii");
  EXPECT_EQ(scan.points_in_file, 6u);
  expect_points(scan.points, kSquarePoints);

  stl.resize(stl.find("endloop", stl.find("endloop") + 1) - 10);
  write_file(dir / "cut.stl", stl);
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "cut.stl"); }, {"cut.stl", "truncated"}));
}

TEST(ReadScan, reads_binary_stl_even_when_its_header_starts_with_solid) {
  const auto dir = test::scratch_dir();
  for (const std::string header : {"binary exporter", "solid but binary"}) {
    write_file(dir / "scan.stl", binary_stl(header, kSquareCorners, 2));
    const ScanData scan = read_scan(dir / "scan.stl");
    EXPECT_EQ(scan.format, "stl-binary");
    EXPECT_EQ(scan.points_in_file, 6u);
    expect_points(scan.points, kSquarePoints);
  }
}

TEST(ReadScan, merges_negative_and_positive_zero_corners) {
  const auto dir = test::scratch_dir();
  write_file(
      dir / "z.stl",
      binary_stl("x", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-0.0, 0, -0.0}, {0, 1, 0}, {0, 0, 1}}, 2));
  EXPECT_EQ(read_scan(dir / "z.stl").points.rows(), 4);
}

TEST(ReadScan, truncated_binary_stl_names_the_file) {
  const auto dir = test::scratch_dir();
  write_file(dir / "scan.stl", binary_stl("x", kSquareCorners, 10));
  EXPECT_TRUE(throws_with<IoError>(
      [&] { read_scan(dir / "scan.stl"); },
      {"scan.stl", "truncated", "10 triangles", "500 bytes", "only 100 bytes follow"}));
  write_file(dir / "tiny.stl", "not an stl");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "tiny.stl"); }, {"tiny.stl", "too short"}));
}

// ---- point lists -----------------------------------------------------------

TEST(ReadScan, reads_whitespace_comma_and_semicolon_point_lists) {
  const auto dir = test::scratch_dir();
  struct Case {
    std::string name;
    std::string text;
    std::string format;
  };
  const std::vector<Case> cases = {
      {"a.xyz", "# scanner export\n1.5 -2.25 3\n0.125\t1000.5  -7\n\n-1 -2 -3 0 0 1\n12 0 1600",
       "xyz"},
      {"a.asc", "X Y Z\n1.5 -2.25 3\n0.125 1000.5 -7\n-1 -2 -3\n12 0 1.6e3\n", "xyz"},
      {"a.txt",
       "1.5 -2.25 3 255 0 0\r\n0.125 1000.5 -7 0 255 0\r\n-1 -2 -3 1 1 1\r\n"
       "12 0 1600 9 9 9\r\n",
       "xyz"},
      {"a.csv", "x,y,z,intensity\n1.5,-2.25,3,0.5\n0.125, 1000.5, -7, 1\n-1,-2,-3,0\n12,0,1600,0\n",
       "csv"},
      {"b.csv", "x;y;z\n1,5;-2,25;3\n0,125;1000,5;-7\n-1;-2;-3\n12;0;1600\n", "csv"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    write_file(dir / c.name, c.text);
    const ScanData scan = read_scan(dir / c.name);
    EXPECT_EQ(scan.format, c.format);
    expect_points(scan.points, kFourPoints);
  }
}

TEST(ReadScan, bad_point_list_line_names_the_line) {
  const auto dir = test::scratch_dir();
  write_file(dir / "bad.xyz", "x y z\n1 2 3\n4 5\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "bad.xyz"); }, {"bad.xyz", "line 3"}));
  write_file(dir / "text.csv", "a,b,c\nd,e,f\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "text.csv"); }, {"text.csv", "line 2"}));
  write_file(dir / "header_only.csv", "x,y,z\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "header_only.csv"); },
                                   {"header_only.csv", "no points"}));
}

// ---- Draco and glTF --------------------------------------------------------

TriMesh tetrahedron() {
  TriMesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 100, 0, 0, 0, 100, 0, 0, 0, 100;
  m.faces.resize(4, 3);
  m.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

TEST(ReadScan, reads_draco_and_glb_meshes_as_points) {
  const auto dir = test::scratch_dir();
  const TriMesh m = tetrahedron();
  write_mesh(dir / "body.drc", m);
  write_mesh(dir / "body.glb", m);
  const double tol = 0.5 * 100.0 / ((1 << 14) - 1) + 1e-5;
  const ScanData drc = read_scan(dir / "body.drc");
  EXPECT_EQ(drc.format, "drc");
  ASSERT_EQ(drc.points.rows(), 4);
  EXPECT_LE((drc.points - m.vertices).cwiseAbs().maxCoeff(), tol);
  const ScanData glb = read_scan(dir / "body.glb");
  EXPECT_EQ(glb.format, "glb");
  EXPECT_EQ(glb.points.rows(), 4);
}

TEST(ReadScan, reads_draco_point_clouds) {
  const auto dir = test::scratch_dir();
  const Points cloud = test::cylinder_cloud(150, 1600, 500, 1.0);
  draco::PointCloud pc;
  pc.set_num_points(static_cast<std::uint32_t>(cloud.rows()));
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  draco::PointAttribute* attr = pc.attribute(pc.AddAttribute(ga, true, pc.num_points()));
  for (Eigen::Index i = 0; i < cloud.rows(); ++i) {
    const float p[3] = {float(cloud(i, 0)), float(cloud(i, 1)), float(cloud(i, 2))};
    attr->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(i)), p);
  }
  draco::Encoder encoder;
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
  encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  ASSERT_TRUE(encoder.EncodePointCloudToBuffer(pc, &buffer).ok());
  write_file(dir / "cloud.drc", std::string_view(buffer.data(), buffer.size()));

  const ScanData scan = read_scan(dir / "cloud.drc");
  EXPECT_EQ(scan.format, "drc");
  ASSERT_EQ(scan.points.rows(), cloud.rows());
  const double range = (cloud.colwise().maxCoeff() - cloud.colwise().minCoeff()).maxCoeff();
  EXPECT_LE((scan.points - cloud).cwiseAbs().maxCoeff(), 0.5 * range / ((1 << 16) - 1) + 1e-3);
}

TEST(ReadScan, draco_positions_that_are_not_float_are_refused) {
  // Found by fuzz_drc: a POSITION attribute of type bool whose bytes were not 0
  // or 1 went through Draco's ConvertValue, loading them as bool (undefined
  // behaviour); integer positions were read without their normalisation. Only
  // float positions (all Draco's encoder writes) are read now.
  const auto dir = test::scratch_dir();
  for (const auto type : {draco::DT_BOOL, draco::DT_INT16}) {
    SCOPED_TRACE(static_cast<int>(type));
    draco::PointCloud pc;
    pc.set_num_points(4);
    draco::GeometryAttribute ga;
    const int size = type == draco::DT_BOOL ? 1 : 2;
    ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, type, false, 3 * size, 0);
    draco::PointAttribute* attr = pc.attribute(pc.AddAttribute(ga, true, pc.num_points()));
    for (std::uint32_t i = 0; i < 4; ++i) {
      const std::uint8_t raw[6] = {3, 0, 1, 0, 2, 0};  // 3 is no bool
      attr->SetAttributeValue(draco::AttributeValueIndex(i), raw);
    }
    draco::Encoder encoder;
    encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
    draco::EncoderBuffer buffer;
    ASSERT_TRUE(encoder.EncodePointCloudToBuffer(pc, &buffer).ok());
    write_file(dir / "typed.drc", std::string_view(buffer.data(), buffer.size()));
    EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "typed.drc"); },
                                     {"typed.drc", "only float positions are read"}));
  }
}

TEST(ReadScan, draco_header_claiming_billions_of_points_or_faces_is_refused_before_decoding) {
  // Found by fuzz_xyz (54 bytes, 2,147,205,998 points: Draco allocated 8.5 GB),
  // fuzz_drc (a KD-tree cloud claiming 17 million points in 281 bytes) and, in
  // CI, fuzz_drc again (a 121-byte Edgebreaker mesh of bitstream 1.1 claiming
  // 320 million faces: Draco's corner table took 3.8 GB).
  const auto dir = test::scratch_dir();
  std::string header("DRACO\x02\x02\x00\x00\x00\x00", 11);  // point cloud, sequential
  const auto int32 = [](std::int32_t n) {
    return std::string(reinterpret_cast<const char*>(&n), 4);
  };
  const auto with_count = [&](std::int32_t n) { return header + int32(n) + std::string(40, '\x01'); };
  write_file(dir / "billions.drc", with_count(2'147'205'998));
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "billions.drc"); },
                                             {"billions.drc", "max_points"}));
  write_file(dir / "millions.drc", with_count(17'106'755));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "millions.drc"); },
                                   {"millions.drc", "declares 17106755 points", "55 bytes"}));
  write_file(dir / "negative.drc", with_count(-5));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "negative.drc"); },
                                   {"negative.drc", "-5 points"}));

  // With metadata the count follows it: no attribute blocks, then the
  // geometry's block of one entry ("abc" = 2 bytes) and one sub-block ("s",
  // no entries, no sub-blocks).
  header[10] = '\x80';
  const std::string metadata("\x00\x01\x03" "abc\x02xy\x01\x01s\x00\x00", 14);
  write_file(dir / "metadata.drc", header + metadata + int32(17'106'755) + std::string(40, '\x01'));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "metadata.drc"); },
                                   {"metadata.drc", "declares 17106755 points"}));
  write_file(dir / "metadata-cut.drc", header + metadata.substr(0, 6));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "metadata-cut.drc"); },
                                   {"metadata-cut.drc", "truncated Draco header"}));

  // A k-d tree cloud of bitstream 2.0 repeats its count after the attribute
  // descriptors (fuzz_drc: 3 points in the header, 256 GB asked for by the
  // second count): such old files are refused by their version.
  write_file(dir / "kdtree-2.0.drc",
             std::string("DRACO\x02\x00\x00\x01\x01\x01", 11) + int32(3) + std::string(30, '\x01'));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "kdtree-2.0.drc"); },
                                   {"kdtree-2.0.drc", "bitstream 2.0 (before 2.3) are not read"}));

  // Meshes: the CI finding (Edgebreaker, bitstream 1.1, uint32 counts), the
  // same claim at bitstream 2.2 (varints), and a sequential mesh whose faces
  // are few but whose points are four billion.
  const auto uint32 = [](std::uint32_t n) {
    return std::string(reinterpret_cast<const char*>(&n), 4);
  };
  const std::string eb11 = std::string("DRACO\x01\x01\x01\x01\x01\x01\x01", 12) +
                           uint32(0x01010101) + uint32(0x13010102) + uint32(0x13131313) +
                           std::string(97, '\x13');
  write_file(dir / "edgebreaker-1.1.drc", eb11);
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "edgebreaker-1.1.drc"); },
                                   {"edgebreaker-1.1.drc", "declares 16843009 new vertices"}));
  const std::string eb22 = std::string("DRACO\x02\x02\x01\x01\x00\x00\x02", 12) +
                           "\x80\x80\x80\x01" /* 2^21 vertices */ +
                           "\xff\xff\xff\x3f" /* 2^27 - 1 faces */ + std::string(60, '\x05');
  write_file(dir / "edgebreaker-2.2.drc", eb22);
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "edgebreaker-2.2.drc"); },
                                   {"edgebreaker-2.2.drc", "declares 134217727 faces"}));
  const std::string seq22 = std::string("DRACO\x02\x02\x01\x00\x00\x00", 11) + "\x01" +
                            "\xff\xff\xff\xff\x0f" /* 2^32 - 1 points */ + std::string(60, '\x00');
  write_file(dir / "sequential-2.2.drc", seq22);
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { read_scan(dir / "sequential-2.2.drc"); },
                                             {"sequential-2.2.drc", "4294967295 points"}));
}

TEST(ReadScan, draco_files_with_metadata_are_read) {
  // The counts checked before decoding sit after the metadata; reading a mesh
  // and a point cloud that carry some proves the skip lands where Draco does.
  const auto dir = test::scratch_dir();
  const TriMesh m = tetrahedron();
  draco::Mesh dm;
  dm.set_num_points(4);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  draco::PointAttribute* attr = dm.attribute(dm.AddAttribute(ga, true, 4));
  for (std::uint32_t i = 0; i < 4; ++i) {
    const float p[3] = {float(m.vertices(i, 0)), float(m.vertices(i, 1)), float(m.vertices(i, 2))};
    attr->SetAttributeValue(draco::AttributeValueIndex(i), p);
  }
  for (std::uint32_t f = 0; f < 4; ++f) {
    dm.SetFace(draco::FaceIndex(f), {draco::PointIndex(static_cast<std::uint32_t>(m.faces(f, 0))),
                                     draco::PointIndex(static_cast<std::uint32_t>(m.faces(f, 1))),
                                     draco::PointIndex(static_cast<std::uint32_t>(m.faces(f, 2)))});
  }
  auto metadata = std::make_unique<draco::GeometryMetadata>();
  metadata->AddEntryString("scanner", std::string(200, 's'));  // a two-byte varint size
  metadata->AddEntryInt("frames", 12);
  auto sub = std::make_unique<draco::Metadata>();
  sub->AddEntryDouble("temperature", 21.5);
  metadata->AddSubMetadata("session", std::move(sub));
  auto att_metadata = std::make_unique<draco::AttributeMetadata>();
  att_metadata->set_att_unique_id(attr->unique_id());
  att_metadata->AddEntryString("unit", "mm");
  metadata->AddAttributeMetadata(std::move(att_metadata));
  dm.AddMetadata(std::move(metadata));
  for (const int method : {draco::MESH_SEQUENTIAL_ENCODING, draco::MESH_EDGEBREAKER_ENCODING}) {
    SCOPED_TRACE(method);
    draco::Encoder encoder;
    encoder.SetEncodingMethod(method);
    draco::EncoderBuffer buffer;
    ASSERT_TRUE(encoder.EncodeMeshToBuffer(dm, &buffer).ok());
    ASSERT_TRUE(buffer.data()[10] & 0x80) << "the encoder wrote no metadata";
    write_file(dir / "meta.drc", std::string_view(buffer.data(), buffer.size()));
    const ScanData scan = read_scan(dir / "meta.drc");
    ASSERT_EQ(scan.points.rows(), 4);
    EXPECT_LE((scan.points.colwise().sum() - m.vertices.colwise().sum()).cwiseAbs().maxCoeff(), 1.0);
    EXPECT_EQ(read_mesh(dir / "meta.drc").faces.rows(), 4);
  }
  draco::EncoderBuffer buffer;
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  ASSERT_TRUE(encoder.EncodePointCloudToBuffer(dm, &buffer).ok());
  write_file(dir / "meta-cloud.drc", std::string_view(buffer.data(), buffer.size()));
  EXPECT_EQ(read_scan(dir / "meta-cloud.drc").points.rows(), 4);
}

// ---- write_points_ply ------------------------------------------------------

TEST(WritePointsPly, round_trips_through_read_scan_at_float_precision) {
  const auto dir = test::scratch_dir();
  const Points cloud = test::cylinder_cloud(151.3, 1712.9, 1000, 2.0);
  write_points_ply(dir / "cloud.ply", cloud, "simulated\nscan");
  EXPECT_FALSE(fs::exists(dir / "cloud.ply.tmp"));
  const std::string bytes = slurp(dir / "cloud.ply");
  EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\ncomment simulated scan\n", 0), 0u);
  const ScanData scan = read_scan(dir / "cloud.ply");
  EXPECT_EQ(scan.format, "ply-binary-le");
  ASSERT_EQ(scan.points.rows(), cloud.rows());
  const Points as_float = cloud.cast<float>().cast<double>();
  EXPECT_EQ((scan.points - as_float).cwiseAbs().maxCoeff(), 0.0);
}

TEST(WritePointsPly, rejects_non_finite_points_and_unwritable_paths) {
  const auto dir = test::scratch_dir();
  Points p(2, 3);
  p << 1, 2, 3, 4, std::numeric_limits<double>::infinity(), 6;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_points_ply(dir / "inf.ply", p); },
                                             {"inf.ply", "point 1"}));
  EXPECT_FALSE(fs::exists(dir / "inf.ply"));
  p(1, 1) = 5;
  EXPECT_TRUE(throws_with<IoError>([&] { write_points_ply(dir / "missing" / "c.ply", p); },
                                   {"missing/c.ply"}));
}

// ---- files that are not scans ----------------------------------------------

TEST(ReadScan, missing_directory_empty_and_unknown_files_are_io_errors) {
  const auto dir = test::scratch_dir();
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "nothing.ply"); },
                                   {"nothing.ply", "no such file"}));
  fs::create_directory(dir / "folder.ply");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "folder.ply"); }, {"folder.ply", "directory"}));
  write_file(dir / "empty.ply", "");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "empty.ply"); }, {"empty.ply", "empty"}));
  write_file(dir / "scan.foo", "1 2 3\n");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "scan.foo"); }, {"scan.foo", "unknown format"}));
  write_file(dir / "obj_inside.ply", "v 1 2 3\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "obj_inside.ply"); },
                                   {"obj_inside.ply", "not a PLY file"}));
  write_file(dir / "junk.drc", "DRACO\x02\x02\x01\x01garbage");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "junk.drc"); }, {"junk.drc", "Draco"}));
  write_file(dir / "text.drc", "hello");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "text.drc"); }, {"text.drc", "not a Draco file"}));
  write_file(dir / "junk.glb", "glTF\x02\x00\x00\x00garbage");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "junk.glb"); }, {"junk.glb", "GLB"}));
  write_file(dir / "no_points.obj", "# nothing\nf 1 2 3\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "no_points.obj"); },
                                   {"no_points.obj", "no points"}));
}

TEST(ReadScan, unreadable_file_is_an_io_error) {
  const auto dir = test::scratch_dir();
  write_file(dir / "locked.xyz", "1 2 3\n");
  fs::permissions(dir / "locked.xyz", fs::perms::none);
  if (::access((dir / "locked.xyz").c_str(), R_OK) == 0) {
    GTEST_SKIP() << "running with permission to read any file (root)";
  }
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_scan(dir / "locked.xyz"); }, {"locked.xyz", "cannot open"}));
}

// Truncations and byte flips of valid files of every format must end in one of
// the two documented exceptions, never a crash or another exception. A cheap
// stand-in until the readers are fuzzed for real.
TEST(ReadScan, damaged_files_only_ever_raise_documented_errors) {
  const auto dir = test::scratch_dir();
  TriMesh m = tetrahedron();
  write_mesh(dir / "m.ply", m);
  write_mesh(dir / "m.stl", m);
  write_mesh(dir / "m.obj", m);
  write_mesh(dir / "m.drc", m);
  write_mesh(dir / "m.glb", m);
  write_file(dir / "a.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  write_file(dir / "a.stl",
             "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
             "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  write_file(dir / "a.csv", "x,y,z\n1,2,3\n4,5,6\n");
  write_file(dir / "be.ply",
             binary_ply(true, {{"uchar", "r"}, {"double", "x"}, {"short", "y"}, {"float", "z"}},
                        {{1, 2, 3, 4}, {5, 6, 7, 8}}));

  std::mt19937 rng(7);
  int runs = 0;
  for (const char* name :
       {"m.ply", "m.stl", "m.obj", "m.drc", "m.glb", "a.ply", "a.stl", "a.csv", "be.ply"}) {
    const std::string good = slurp(dir / name);
    const std::string ext = fs::path(name).extension().string();
    std::vector<std::string> variants;
    for (std::size_t len = 0; len < good.size(); len += 1 + good.size() / 97) {
      variants.push_back(good.substr(0, len));
    }
    for (int i = 0; i < 300; ++i) {
      std::string bad = good;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) {
        bad[rng() % bad.size()] = static_cast<char>(rng() % 256);
      }
      variants.push_back(std::move(bad));
    }
    for (const std::string& bytes : variants) {
      const fs::path p = dir / ("damaged" + ext);
      fs::remove(p);  // truncating a file in place is far slower on ext4
      write_file(p, bytes);
      for (const bool as_mesh : {false, true}) {
        try {
          if (as_mesh) {
            read_mesh(p);
          } else {
            read_scan(p);
          }
        } catch (const IoError&) {
        } catch (const InvalidInputError&) {
        } catch (const std::exception& e) {
          ADD_FAILURE() << name << " damaged to " << bytes.size() << " bytes: " << e.what();
        }
        ++runs;
      }
    }
  }
  EXPECT_GT(runs, 5000);
}

// ---- shared data -----------------------------------------------------------

TEST(ReadScan, reads_the_shared_makehuman_scan) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const ScanData scan = read_scan(data / "makehuman" / "mh_dev00_female.scan.ply");
  EXPECT_EQ(scan.format, "ply-binary-le");
  EXPECT_EQ(scan.points.rows(), 381606);
  EXPECT_EQ(scan.points_in_file, 381606u);
  // Soles at z = 0 (range noise reaches a little below), the head near 1.6 m, and
  // stray clusters up to 0.9 m away from the body.
  EXPECT_NEAR(scan.points.col(2).minCoeff(), 0.0, 30.0);
  EXPECT_GT(scan.points.col(2).maxCoeff(), 1550.0);
  EXPECT_LT(scan.points.col(2).maxCoeff(), 1800.0);
}

// ---- regressions found by fuzzing and hand probing (tests/fuzz) ----------------

// A glTF binary with one float POSITION accessor over `vertices` (a corner of a
// unit triangle each), an optional uint8 index accessor, and `nodes_json` as its
// node list (node 0 is the scene's root).
std::string small_glb(int vertices, const std::vector<std::uint8_t>& indices,
                      const std::string& nodes_json) {
  std::string bin;
  for (int v = 0; v < vertices; ++v)
    for (int a = 0; a < 3; ++a) {
      const float f = (v % 3 == a) ? 1.0f : 0.0f;
      char b[4];
      std::memcpy(b, &f, 4);
      bin.append(b, 4);
    }
  const std::size_t index_offset = bin.size();
  bin.append(indices.begin(), indices.end());
  while (bin.size() % 4) bin.push_back('\0');
  std::string prim = R"({"attributes":{"POSITION":0})";
  std::string accessors = fmt::format(
      R"({{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3"}})", vertices);
  std::string views = fmt::format(R"({{"buffer":0,"byteLength":{}}})", index_offset);
  if (!indices.empty()) {
    prim += R"(,"indices":1)";
    accessors += fmt::format(R"(,{{"bufferView":1,"componentType":5121,"count":{},"type":"SCALAR"}})",
                             indices.size());
    views += fmt::format(R"(,{{"buffer":0,"byteOffset":{},"byteLength":{}}})", index_offset,
                         indices.size());
  }
  std::string json = fmt::format(
      R"({{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":{},)"
      R"("meshes":[{{"primitives":[{}}}]}}],"buffers":[{{"byteLength":{}}}],)"
      R"("bufferViews":[{}],"accessors":[{}]}})",
      nodes_json, prim, bin.size(), views, accessors);
  while (json.size() % 4) json.push_back(' ');
  auto u32 = [](std::uint32_t u) { return std::string(reinterpret_cast<const char*>(&u), 4); };
  return "glTF" + u32(2) + u32(static_cast<std::uint32_t>(28 + json.size() + bin.size())) +
         u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
         u32(static_cast<std::uint32_t>(bin.size())) + std::string("BIN\0", 4) + bin;
}

TEST(ReadScan, glb_node_graph_that_multiplies_a_mesh_is_refused_without_hanging) {
  // Each node lists the next four times: 4^30 paths through 32 nodes. The reader
  // used to grow its triangle list by exactly one instance per visit, copying it
  // every time: a 3 KB file kept it busy for hours.
  std::string nodes = "[";
  for (int i = 0; i < 31; ++i)
    nodes += fmt::format(R"({{"mesh":0,"children":[{0},{0},{0},{0}]}},)", i + 1);
  nodes += R"({"mesh":0}])";
  const fs::path dir = test::scratch_dir();
  write_file(dir / "dag.glb", small_glb(3, {0, 1, 2}, nodes));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(throws_with<IoError>([&] { read_mesh(dir / "dag.glb"); },
                                   {"dag.glb", "instances its meshes too often"}));
  EXPECT_TRUE(throws_with<IoError>([&] { read_scan(dir / "dag.glb"); }, {"dag.glb", "too often"}));
  // A guard against the hang coming back, not a speed figure: it now takes
  // about 50 ms; it took hours.
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
}

TEST(ReadScan, glb_index_list_far_longer_than_its_vertices_is_refused) {
  // 30,000 triangles over 3 vertices: with instancing this multiplied into
  // gigabytes of indices before any limit was reached.
  std::vector<std::uint8_t> idx;
  for (int t = 0; t < 30000; ++t) idx.insert(idx.end(), {0, 1, 2});
  const fs::path dir = test::scratch_dir();
  write_file(dir / "many.glb", small_glb(3, idx, R"([{"mesh":0}])"));
  EXPECT_TRUE(throws_with<IoError>([&] { read_mesh(dir / "many.glb"); },
                                   {"many.glb", "30000 triangles over 3 vertices"}));
  // The same list at a sane length still reads.
  idx.resize(3 * 10);
  write_file(dir / "ten.glb", small_glb(3, idx, R"([{"mesh":0}])"));
  EXPECT_EQ(read_mesh(dir / "ten.glb").faces.rows(), 10);
}

}  // namespace
}  // namespace sartor::modeling
