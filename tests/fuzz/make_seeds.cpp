// Writes the mesh seeds of the fuzz corpus (tests/fuzz/corpus/<format>/) with
// sartor's own writers: a box and a small sphere in every mesh format, a point
// cloud PLY, and a plain (uncompressed) GLB assembled here. The hand-written text
// seeds (ASCII PLY/STL, OBJ with quads, XYZ, CSV) and the measurement and model
// seeds are committed beside them.
//
// Usage: fuzz_make_seeds CORPUS_DIR
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "modeling/core/types.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

TriMesh box() {
  TriMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << (i & 1 ? 300.0 : 0.0), (i & 2 ? 200.0 : 0.0), (i & 4 ? 1700.0 : 0.0);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  m.faces.resize(12, 3);
  for (int i = 0; i < 12; ++i) m.faces.row(i) << f[i][0], f[i][1], f[i][2];
  return m;
}

// An octahedron pushed out once: 18 vertices, 32 faces, on a 100 mm sphere.
TriMesh ball() {
  std::vector<Vec3> v{{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<std::array<int, 3>> f{{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                    {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::vector<std::array<int, 3>> out;
  auto mid = [&](int a, int b) {
    v.push_back((v[a] + v[b]).normalized());
    return static_cast<int>(v.size()) - 1;
  };
  for (const auto& t : f) {
    const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
    out.push_back({t[0], ab, ca});
    out.push_back({t[1], bc, ab});
    out.push_back({t[2], ca, bc});
    out.push_back({ab, bc, ca});
  }
  TriMesh m;
  m.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.vertices.row(static_cast<Eigen::Index>(i)) = 100 * v[i];
  m.faces.resize(static_cast<Eigen::Index>(out.size()), 3);
  for (std::size_t i = 0; i < out.size(); ++i)
    m.faces.row(static_cast<Eigen::Index>(i)) << out[i][0], out[i][1], out[i][2];
  return m;
}

void put_u32(std::string& s, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}

// A glTF 2.0 binary with one uncompressed triangle mesh (float positions,
// uint16 indices) and a node translation.
std::string plain_glb(const TriMesh& m) {
  std::string bin;
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
    for (int a = 0; a < 3; ++a) {
      const float f = static_cast<float>(m.vertices(i, a));
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      put_u32(bin, u);
    }
  const std::size_t index_offset = bin.size();
  for (Eigen::Index i = 0; i < m.faces.rows(); ++i)
    for (int a = 0; a < 3; ++a) {
      const auto u = static_cast<std::uint16_t>(m.faces(i, a));
      bin.push_back(static_cast<char>(u & 0xff));
      bin.push_back(static_cast<char>(u >> 8));
    }
  const std::size_t index_bytes = bin.size() - index_offset;
  while (bin.size() % 4) bin.push_back('\0');
  const auto nv = m.vertices.rows();
  const Eigen::Vector3d lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
  std::string json =
      "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
      "\"nodes\":[{\"mesh\":0,\"translation\":[0,0,10]}],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}],"
      "\"buffers\":[{\"byteLength\":" + std::to_string(bin.size()) + "}],"
      "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" +
      std::to_string(index_offset) + "},{\"buffer\":0,\"byteOffset\":" +
      std::to_string(index_offset) + ",\"byteLength\":" + std::to_string(index_bytes) + "}],"
      "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":" +
      std::to_string(nv) + ",\"type\":\"VEC3\",\"min\":[" + std::to_string(lo.x()) + "," +
      std::to_string(lo.y()) + "," + std::to_string(lo.z()) + "],\"max\":[" +
      std::to_string(hi.x()) + "," + std::to_string(hi.y()) + "," + std::to_string(hi.z()) +
      "]},{\"bufferView\":1,\"componentType\":5123,\"count\":" +
      std::to_string(m.faces.rows() * 3) + ",\"type\":\"SCALAR\"}]}";
  while (json.size() % 4) json.push_back(' ');
  std::string out = "glTF";
  put_u32(out, 2);
  put_u32(out, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  put_u32(out, static_cast<std::uint32_t>(json.size()));
  out += "JSON";
  out += json;
  put_u32(out, static_cast<std::uint32_t>(bin.size()));
  out.append("BIN\0", 4);
  out += bin;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds CORPUS_DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  const TriMesh meshes[] = {box(), ball()};
  const char* names[] = {"box", "ball"};
  for (const char* fmt : {"ply", "obj", "stl", "drc", "glb"}) {
    fs::create_directories(dir / fmt);
    for (int i = 0; i < 2; ++i)
      write_mesh(dir / fmt / (std::string(names[i]) + "." + fmt), meshes[i],
                 {.draco_position_bits = 11});
  }
  write_mesh(dir / "drc" / "ball-edgebreaker.drc", meshes[1], {.draco_keep_order = false});
  write_points_ply(dir / "ply" / "ten-points.ply", meshes[1].vertices.topRows(10), "ten points");
  detail::write_file_atomically(dir / "glb" / "box-plain.glb", plain_glb(meshes[0]));
  std::printf("wrote the mesh seeds into %s\n", dir.c_str());
  return 0;
}
