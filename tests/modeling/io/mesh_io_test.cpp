#include "modeling/io/mesh_io.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/read_scan.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::throws_with;
using test::write_file;

// A closed, body-sized ellipsoid (UV sphere with poles), outward faces, with
// coordinates that are not round numbers so exactness is really tested.
TriMesh ellipsoid(int rings = 12, int segments = 20) {
  TriMesh m;
  const int nv = 2 + (rings - 1) * segments;
  m.vertices.resize(nv, 3);
  m.vertices.row(0) << 3.0001, -1.7, 1612.345678;
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * M_PI * s / segments + 0.01 * r;
      m.vertices.row(1 + (r - 1) * segments + s) << 170.3 * std::sin(theta) * std::cos(phi),
          120.7 * std::sin(theta) * std::sin(phi), 806.1 + 806.2 * std::cos(theta);
    }
  }
  m.vertices.row(nv - 1) << -2.5, 1.25, 0.0123;
  std::vector<std::array<int, 3>> faces;
  const auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) faces.push_back({0, ring(1, s), ring(1, s + 1)});
  for (int r = 1; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      faces.push_back({ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)});
      faces.push_back({ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)});
    }
  }
  for (int s = 0; s < segments; ++s)
    faces.push_back({nv - 1, ring(rings - 1, s + 1), ring(rings - 1, s)});
  m.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    m.faces.row(static_cast<Eigen::Index>(f)) << faces[f][0], faces[f][1], faces[f][2];
  }
  return m;
}

// Draco's quantiser spreads 2^bits - 1 steps over the longest side of the bounding
// box, so a coordinate moves by at most half a step; the rest is float rounding.
double draco_tolerance(const Points& v, int bits) {
  const double range = (v.colwise().maxCoeff() - v.colwise().minCoeff()).maxCoeff();
  const double max_abs = v.cwiseAbs().maxCoeff();
  return 0.5 * range / ((1 << bits) - 1) + 4 * max_abs * std::numeric_limits<float>::epsilon();
}

// For each vertex of `a`, the vertex of `b` within `tol` (max-norm), or -1. A grid
// of cells of size tol keeps it linear for the 13,380-vertex body.
std::vector<int> match_vertices(const Points& a, const Points& b, double tol) {
  using Cell = std::tuple<long, long, long>;
  std::map<Cell, std::vector<int>> grid;
  const auto cell = [&](const Eigen::RowVector3d& p, int axis) {
    return static_cast<long>(std::floor(p[axis] / tol));
  };
  for (Eigen::Index j = 0; j < b.rows(); ++j) {
    grid[{cell(b.row(j), 0), cell(b.row(j), 1), cell(b.row(j), 2)}].push_back(static_cast<int>(j));
  }
  std::vector<int> match(static_cast<std::size_t>(a.rows()), -1);
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    double best = tol;
    const long cx = cell(a.row(i), 0), cy = cell(a.row(i), 1), cz = cell(a.row(i), 2);
    for (long dx = -1; dx <= 1; ++dx) {
      for (long dy = -1; dy <= 1; ++dy) {
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find({cx + dx, cy + dy, cz + dz});
          if (it == grid.end()) continue;
          for (const int j : it->second) {
            const double d = (a.row(i) - b.row(j)).cwiseAbs().maxCoeff();
            if (d <= best) best = d, match[static_cast<std::size_t>(i)] = j;
          }
        }
      }
    }
  }
  return match;
}

// A triangle as its rotation starting at the smallest index, which keeps the
// winding: {2,0,1} and {0,1,2} are the same face, {0,2,1} is not.
std::array<int, 3> canonical(int a, int b, int c) {
  if (b < a && b < c) return {b, c, a};
  if (c < a && c < b) return {c, a, b};
  return {a, b, c};
}

// Expects `back` to hold the same vertices (within tol) and the same triangles
// with the same winding as `mesh`, in any order.
void expect_same_mesh_up_to_order(const TriMesh& mesh, const TriMesh& back, double tol) {
  ASSERT_EQ(back.vertices.rows(), mesh.vertices.rows());
  ASSERT_EQ(back.faces.rows(), mesh.faces.rows());
  const std::vector<int> match = match_vertices(mesh.vertices, back.vertices, tol);
  ASSERT_EQ(std::count(match.begin(), match.end(), -1), 0) << "vertices moved more than " << tol;
  ASSERT_EQ(std::set<int>(match.begin(), match.end()).size(), match.size()) << "not one to one";
  std::set<std::array<int, 3>> faces;
  for (Eigen::Index f = 0; f < back.faces.rows(); ++f) {
    faces.insert(canonical(back.faces(f, 0), back.faces(f, 1), back.faces(f, 2)));
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const auto m = [&](int c) { return match[static_cast<std::size_t>(mesh.faces(f, c))]; };
    EXPECT_TRUE(faces.count(canonical(m(0), m(1), m(2)))) << "triangle " << f << " lost";
  }
}

float read_float_le(const std::string& bytes, std::size_t offset) {
  std::uint32_t u;
  std::memcpy(&u, bytes.data() + offset, 4);
  if constexpr (std::endian::native != std::endian::little) u = __builtin_bswap32(u);
  return std::bit_cast<float>(u);
}

// ---- each format -----------------------------------------------------------

TEST(WriteMesh, obj_round_trip_is_exact) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  write_mesh(dir / "body.obj", m);
  const std::string text = slurp(dir / "body.obj");
  EXPECT_NE(text.find(fmt::format("\nf {} {} {}\n", m.faces(0, 0) + 1, m.faces(0, 1) + 1,
                                  m.faces(0, 2) + 1)),
            std::string::npos);
  EXPECT_NE(text.find("\nv 3.0001 -1.7 1612.345678\n"), std::string::npos);
  const TriMesh back = read_mesh(dir / "body.obj");
  ASSERT_EQ(back.vertices.rows(), m.vertices.rows());
  EXPECT_EQ((back.vertices - m.vertices).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(back.faces, m.faces);
}

TEST(WriteMesh, ply_is_binary_little_endian_and_round_trips_at_float_precision) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  write_mesh(dir / "body.ply", m);
  const std::string bytes = slurp(dir / "body.ply");
  const std::string_view header(bytes.data(), bytes.find("end_header\n") + 11);
  EXPECT_NE(header.find("format binary_little_endian 1.0\n"), std::string::npos);
  EXPECT_NE(header.find("property float x\n"), std::string::npos);
  EXPECT_NE(header.find("property list uchar int vertex_indices\n"), std::string::npos);
  EXPECT_EQ(bytes.size(), header.size() + 12 * m.vertices.rows() + 13 * m.faces.rows());
  EXPECT_EQ(read_float_le(bytes, header.size() + 8), static_cast<float>(m.vertices(0, 2)));

  const TriMesh back = read_mesh(dir / "body.ply");
  ASSERT_EQ(back.vertices.rows(), m.vertices.rows());
  const Points as_float = m.vertices.cast<float>().cast<double>();
  EXPECT_EQ((back.vertices - as_float).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(back.faces, m.faces);
}

TEST(WriteMesh, stl_is_binary_with_unit_facet_normals_and_round_trips) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  write_mesh(dir / "body.stl", m);
  const std::string bytes = slurp(dir / "body.stl");
  ASSERT_EQ(bytes.size(), 84u + 50u * static_cast<std::size_t>(m.faces.rows()));
  EXPECT_NE(bytes.substr(0, 5), "solid");  // or readers would take it for ASCII
  for (const Eigen::Index f : {Eigen::Index{0}, m.faces.rows() / 2}) {
    const Vec3 a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
               c = m.vertices.row(m.faces(f, 2));
    const Vec3 expected = (b - a).cross(c - a).normalized();
    const std::size_t at = 84 + 50 * static_cast<std::size_t>(f);
    const Vec3 normal(read_float_le(bytes, at), read_float_le(bytes, at + 4),
                      read_float_le(bytes, at + 8));
    EXPECT_LT((normal - expected).norm(), 1e-6) << "facet " << f;
  }

  // STL stores corners; they merge back into the same vertices (in first-use
  // order) and the triangles keep their order and winding.
  const TriMesh back = read_mesh(dir / "body.stl");
  ASSERT_EQ(back.vertices.rows(), m.vertices.rows());
  ASSERT_EQ(back.faces.rows(), m.faces.rows());
  const Points as_float = m.vertices.cast<float>().cast<double>();
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(back.vertices.row(back.faces(f, c)), as_float.row(m.faces(f, c)))
          << "triangle " << f << " corner " << c;
    }
  }
}

TEST(WriteMesh, glb_is_draco_compressed_gltf_within_the_quantisation_error) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  write_mesh(dir / "body.glb", m);
  EXPECT_FALSE(fs::exists(dir / "body.glb.tmp"));
  const std::string bytes = slurp(dir / "body.glb");
  ASSERT_GE(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  std::uint32_t version = 0, length = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&length, bytes.data() + 8, 4);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(length, bytes.size());
  EXPECT_NE(bytes.find("KHR_draco_mesh_compression"), std::string::npos);

  expect_same_mesh_up_to_order(m, read_mesh(dir / "body.glb"), draco_tolerance(m.vertices, 14));
}

TEST(WriteMesh, glb_uses_the_requested_quantisation_bits) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  write_mesh(dir / "fine.glb", m, {.draco_position_bits = 14});
  write_mesh(dir / "coarse.glb", m, {.draco_position_bits = 8});
  EXPECT_LT(fs::file_size(dir / "coarse.glb"), fs::file_size(dir / "fine.glb"));
  const TriMesh back = read_mesh(dir / "coarse.glb");
  expect_same_mesh_up_to_order(m, back, draco_tolerance(m.vertices, 8));
  // Coarse enough that some vertex must have moved by more than 14-bit rounding.
  const std::vector<int> fine_match =
      match_vertices(m.vertices, back.vertices, draco_tolerance(m.vertices, 14));
  EXPECT_GT(std::count(fine_match.begin(), fine_match.end(), -1), 0);
}

TEST(WriteMesh, drc_keeps_vertex_and_triangle_order_within_the_quantisation_error) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid();
  for (const int bits : {10, 14, 20}) {
    SCOPED_TRACE(bits);
    write_mesh(dir / "body.drc", m, {.draco_position_bits = bits});
    EXPECT_EQ(slurp(dir / "body.drc").substr(0, 5), "DRACO");
    const TriMesh back = read_mesh(dir / "body.drc");
    ASSERT_EQ(back.vertices.rows(), m.vertices.rows());
    EXPECT_LE((back.vertices - m.vertices).cwiseAbs().maxCoeff(),
              draco_tolerance(m.vertices, bits));
    EXPECT_EQ(back.faces, m.faces);
  }
}

TEST(WriteMesh, drc_with_edgebreaker_is_smaller_and_the_same_mesh) {
  const auto dir = test::scratch_dir();
  const TriMesh m = ellipsoid(30, 40);
  write_mesh(dir / "ordered.drc", m);
  write_mesh(dir / "small.drc", m, {.draco_compression_level = 10, .draco_keep_order = false});
  EXPECT_LT(fs::file_size(dir / "small.drc"), fs::file_size(dir / "ordered.drc"));
  expect_same_mesh_up_to_order(m, read_mesh(dir / "small.drc"), draco_tolerance(m.vertices, 14));
}

TEST(WriteMesh, extension_case_does_not_matter) {
  const auto dir = test::scratch_dir();
  write_mesh(dir / "BODY.OBJ", ellipsoid());
  EXPECT_EQ(slurp(dir / "BODY.OBJ").substr(0, 1), "#");
  write_mesh(dir / "BODY.Glb", ellipsoid());
  EXPECT_EQ(read_mesh(dir / "BODY.Glb").faces.rows(), ellipsoid().faces.rows());
}

// ---- atomic writes and errors ----------------------------------------------

TEST(WriteMesh, replaces_an_existing_file_and_leaves_no_temporary) {
  const auto dir = test::scratch_dir();
  write_file(dir / "body.ply", "old");
  write_mesh(dir / "body.ply", ellipsoid());
  EXPECT_EQ(read_mesh(dir / "body.ply").vertices.rows(), ellipsoid().vertices.rows());
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(WriteMesh, a_failed_write_leaves_the_old_file_alone) {
  const auto dir = test::scratch_dir();
  write_file(dir / "body.obj", "old");
  TriMesh bad = ellipsoid();
  bad.faces(3, 1) = static_cast<int>(bad.vertices.rows());
  EXPECT_THROW(write_mesh(dir / "body.obj", bad), InvalidInputError);
  EXPECT_EQ(slurp(dir / "body.obj"), "old");
  EXPECT_FALSE(fs::exists(dir / "body.obj.tmp"));

  fs::create_directory(dir / "folder.obj");
  EXPECT_TRUE(
      throws_with<IoError>([&] { write_mesh(dir / "folder.obj", ellipsoid()); }, {"folder.obj"}));
  EXPECT_TRUE(fs::is_directory(dir / "folder.obj"));
  EXPECT_FALSE(fs::exists(dir / "folder.obj.tmp"));
}

TEST(WriteMesh, unknown_extension_is_invalid_input_and_writes_nothing) {
  const auto dir = test::scratch_dir();
  for (const char* name : {"body.fbx", "body", "body.obj.bak"}) {
    EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_mesh(dir / name, ellipsoid()); },
                                               {name, "unknown mesh format"}));
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(WriteMesh, unwritable_path_is_an_io_error_naming_it) {
  const auto dir = test::scratch_dir();
  for (const char* ext : {".obj", ".ply", ".stl", ".glb", ".drc"}) {
    const fs::path path = dir / "no_such_dir" / (std::string("body") + ext);
    EXPECT_TRUE(throws_with<IoError>([&] { write_mesh(path, ellipsoid()); },
                                     {path.string(), "cannot write"}));
  }
}

TEST(WriteMesh, rejects_meshes_the_formats_cannot_hold) {
  const auto dir = test::scratch_dir();
  TriMesh empty;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_mesh(dir / "e.obj", empty); },
                                             {"e.obj", "nothing to write"}));
  TriMesh nan = ellipsoid();
  nan.vertices(5, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_mesh(dir / "n.glb", nan); },
                                             {"n.glb", "vertex 5"}));
  TriMesh huge = ellipsoid();
  huge.vertices(0, 0) = 1e300;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_mesh(dir / "h.stl", huge); },
                                             {"h.stl", "vertex 0"}));
  TriMesh bad_index = ellipsoid();
  bad_index.faces(7, 0) = -1;
  EXPECT_TRUE(throws_with<InvalidInputError>([&] { write_mesh(dir / "b.drc", bad_index); },
                                             {"b.drc", "triangle 7", "vertex -1"}));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(WriteMesh, validates_options) {
  const auto dir = test::scratch_dir();
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { write_mesh(dir / "a.glb", ellipsoid(), {.draco_position_bits = 0}); },
      {"draco_position_bits"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { write_mesh(dir / "a.drc", ellipsoid(), {.draco_position_bits = 31}); },
      {"draco_position_bits"}));
  EXPECT_TRUE(throws_with<InvalidInputError>(
      [&] { write_mesh(dir / "a.drc", ellipsoid(), {.draco_compression_level = 11}); },
      {"draco_compression_level"}));
}

// ---- read_mesh -------------------------------------------------------------

TEST(ReadMesh, fan_triangulates_obj_polygons_with_every_index_form) {
  const auto dir = test::scratch_dir();
  write_file(dir / "quads.obj",
             "# a cube's bottom and one side\n"
             "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
             "f 1 4 3 2\n"
             "v 0 0 1\nv 1 0 1\n"
             "f 1/1 2/1 -1/1 -2/1\n"
             "f 1//1 2//1 6//1\n"
             "f 1/1/1 6/1/1 5/1/1\n");
  const TriMesh m = read_mesh(dir / "quads.obj");
  EXPECT_EQ(m.vertices.rows(), 6);
  Faces expected(6, 3);
  expected << 0, 3, 2, 0, 2, 1, 0, 1, 5, 0, 5, 4, 0, 1, 5, 0, 5, 4;
  EXPECT_EQ(m.faces, expected);
}

TEST(ReadMesh, reads_ascii_ply_polygons) {
  const auto dir = test::scratch_dir();
  write_file(dir / "quad.ply",
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
             "property double z\nelement face 1\nproperty list uchar uint vertex_index\n"
             "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  const TriMesh m = read_mesh(dir / "quad.ply");
  Faces expected(2, 3);
  expected << 0, 1, 2, 0, 2, 3;
  EXPECT_EQ(m.faces, expected);
}

TEST(ReadMesh, errors_are_io_errors_naming_the_file) {
  const auto dir = test::scratch_dir();
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_mesh(dir / "none.obj"); }, {"none.obj", "no such file"}));
  write_points_ply(dir / "cloud.ply", ellipsoid().vertices);
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_mesh(dir / "cloud.ply"); }, {"cloud.ply", "no faces"}));
  write_file(dir / "far.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_mesh(dir / "far.obj"); }, {"far.obj", "line 4", "vertex 4"}));
  write_file(dir / "far.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_mesh(dir / "far.ply"); }, {"far.ply", "face 0", "vertex 3"}));
  write_file(dir / "nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_TRUE(throws_with<IoError>([&] { read_mesh(dir / "nan.obj"); }, {"nan.obj", "non-finite"}));
  write_file(dir / "junk.glb", "glTF\x02\x00\x00\x00\x10\x00\x00\x00garbage!");
  EXPECT_TRUE(throws_with<IoError>([&] { read_mesh(dir / "junk.glb"); }, {"junk.glb"}));
  write_file(dir / "points.xyz", "1 2 3\n");
  EXPECT_TRUE(
      throws_with<IoError>([&] { read_mesh(dir / "points.xyz"); }, {"points.xyz", "no faces"}));
}

// A GLB container around `json` and a BIN chunk, both padded to 4 bytes.
std::string make_glb(std::string json, std::string bin) {
  while (json.size() % 4 != 0) json += ' ';
  while (bin.size() % 4 != 0) bin += '\0';
  std::string out = "glTF";
  const auto u32 = [&](std::uint32_t v) {
    char b[4];
    std::memcpy(b, &v, 4);
    if constexpr (std::endian::native != std::endian::little) std::reverse(b, b + 4);
    out.append(b, 4);
  };
  u32(2);
  u32(static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  u32(static_cast<std::uint32_t>(json.size()));
  out += "JSON" + json;
  u32(static_cast<std::uint32_t>(bin.size()));
  out += std::string("BIN\0", 4) + bin;
  return out;
}

// A tetrahedron as plain glTF (JSON and BIN): positions interleaved with 4
// padding bytes (byteStride 16), uint16 indices, and `nodes` placing the mesh.
std::pair<std::string, std::string> plain_tetrahedron(const std::string& nodes,
                                                      const std::string& scene_nodes) {
  const float p[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::string bin;
  for (const auto& v : p) {
    bin.append(reinterpret_cast<const char*>(v), 12);
    bin.append(4, '\x7f');  // padding that must be skipped
  }
  const std::uint16_t idx[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  const std::string json = fmt::format(
      R"({{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{}}}],"nodes":{},)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],)"
      R"("accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}},)"
      R"({{"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}}],)"
      R"("bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":64,"byteStride":16}},)"
      R"({{"buffer":0,"byteOffset":64,"byteLength":24}}],"buffers":[{{"byteLength":88}}]}})",
      scene_nodes, nodes);
  return {json, bin};
}

TEST(ReadMesh, reads_plain_glb_with_strides_and_node_transforms) {
  if constexpr (std::endian::native != std::endian::little) GTEST_SKIP() << "fixture is LE";
  const auto dir = test::scratch_dir();
  // Two instances: one scaled by 2 and moved 10 mm along x, one as it is.
  write_file(
      dir / "two.glb",
      std::apply(make_glb,
                 plain_tetrahedron(
                     R"([{"children":[1,2]},{"mesh":0,"translation":[10,0,0],"scale":[2,2,2]},)"
                     R"({"mesh":0}])",
                     "[0]")));
  const TriMesh m = read_mesh(dir / "two.glb");
  ASSERT_EQ(m.vertices.rows(), 8);
  Points expected(8, 3);
  expected << 10, 0, 0, 12, 0, 0, 10, 2, 0, 10, 0, 2, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  EXPECT_LT((m.vertices - expected).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_EQ(m.faces.rows(), 8);
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.faces.row(5), Eigen::RowVector3i(4, 5, 7));
  EXPECT_EQ(read_scan(dir / "two.glb").points.rows(), 8);
}

TEST(ReadMesh, damaged_glb_structure_is_an_io_error) {
  if constexpr (std::endian::native != std::endian::little) GTEST_SKIP() << "fixture is LE";
  const auto dir = test::scratch_dir();
  // Not a structured binding: clang 14 (the fuzz and sanitizer build) cannot
  // capture one in a lambda.
  const auto tetrahedron = plain_tetrahedron(R"([{"mesh":0}])", "[0]");
  const auto& json = tetrahedron.first;
  const auto& bin = tetrahedron.second;
  const auto damaged = [&](std::string_view from, std::string_view to) {
    std::string s = json;
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return make_glb(s, bin);
  };
  const std::string good = make_glb(json, bin);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {damaged(R"("count":4,)", R"("count":9,)"), "run past its bufferView"},
      {damaged(R"("indices":1)", R"("indices":7)"), "no accessor 7"},
      {damaged(R"("byteLength":24})", R"("byteLength":99})"), "runs past the BIN chunk"},
      {damaged(R"([{"mesh":0}])", R"([{"mesh":0,"children":[0]}])"), "cyclic"},
      {damaged(R"("POSITION":0)", R"("POSITION":"a")"), "no POSITION accessor"},
      {good.substr(0, good.size() - 8), "truncated"},
  };
  for (const auto& [bytes, problem] : cases) {
    write_file(dir / "bad.glb", bytes);
    EXPECT_TRUE(throws_with<IoError>([&] { read_mesh(dir / "bad.glb"); }, {"bad.glb", problem}));
  }
}

// ---- shared data -----------------------------------------------------------

TEST(ReadMesh, reads_the_shared_makehuman_body_and_round_trips_it) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const TriMesh body = read_mesh(data / "makehuman" / "mh_dev00_female.obj");
  EXPECT_EQ(body.vertices.rows(), 13380);
  EXPECT_EQ(body.faces.rows(), 26756);
  EXPECT_NEAR(body.vertices.col(2).minCoeff(), 0.0, 5.0);  // soles at z = 0
  EXPECT_GT(body.vertices.col(2).maxCoeff(), 1400.0);

  const auto dir = test::scratch_dir();
  write_mesh(dir / "body.drc", body);
  const TriMesh drc = read_mesh(dir / "body.drc");
  ASSERT_EQ(drc.vertices.rows(), body.vertices.rows());
  EXPECT_LE((drc.vertices - body.vertices).cwiseAbs().maxCoeff(),
            draco_tolerance(body.vertices, 14));
  EXPECT_EQ(drc.faces, body.faces);
  write_mesh(dir / "body.glb", body);
  expect_same_mesh_up_to_order(body, read_mesh(dir / "body.glb"),
                               draco_tolerance(body.vertices, 14));
}

}  // namespace
}  // namespace sartor::modeling
