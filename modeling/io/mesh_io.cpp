#include "modeling/io/mesh_io.h"

#include <draco/compression/config/compression_shared.h>
#include <draco/compression/draco_compression_options.h>
#include <draco/compression/encode.h>
#include <draco/core/encoder_buffer.h>
#include <draco/io/gltf_encoder.h>
#include <draco/mesh/mesh.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>

#include "modeling/core/errors.h"
#include "modeling/io/read_scan.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;

enum class MeshFormat { kObj, kPly, kStl, kGlb, kDrc };

MeshFormat format_of(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".obj") return MeshFormat::kObj;
  if (ext == ".ply") return MeshFormat::kPly;
  if (ext == ".stl") return MeshFormat::kStl;
  if (ext == ".glb") return MeshFormat::kGlb;
  if (ext == ".drc") return MeshFormat::kDrc;
  throw InvalidInputError(fmt::format(
      "{}: unknown mesh format '{}' (write .obj, .ply, .stl, .glb or .drc)", path.string(), ext));
}

void check_options(const WriteMeshOptions& opts) {
  if (opts.draco_position_bits < 1 || opts.draco_position_bits > 30) {
    throw InvalidInputError(
        fmt::format("Violated constraint: WriteMeshOptions::draco_position_bits in [1, 30] (is {})",
                    opts.draco_position_bits));
  }
  if (opts.draco_compression_level < 0 || opts.draco_compression_level > 10) {
    throw InvalidInputError(fmt::format(
        "Violated constraint: WriteMeshOptions::draco_compression_level in [0, 10] (is {})",
        opts.draco_compression_level));
  }
}

// Every format stores float positions and int indices, so both are checked here
// rather than turning into inf or garbage in the file.
void check_mesh(const fs::path& path, const TriMesh& mesh) {
  const Eigen::Index nv = mesh.vertices.rows();
  if (nv == 0 || mesh.faces.rows() == 0) {
    throw InvalidInputError(
        fmt::format("{}: nothing to write: the mesh has {} vertices and {} "
                    "triangles",
                    path.string(), nv, mesh.faces.rows()));
  }
  constexpr double kFloatMax = std::numeric_limits<float>::max();
  for (Eigen::Index i = 0; i < nv; ++i) {
    if (!mesh.vertices.row(i).allFinite() ||
        mesh.vertices.row(i).cwiseAbs().maxCoeff() > kFloatMax) {
      throw InvalidInputError(fmt::format("{}: vertex {} ({}, {}, {}) is not a finite float",
                                          path.string(), i, mesh.vertices(i, 0),
                                          mesh.vertices(i, 1), mesh.vertices(i, 2)));
    }
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.faces(f, c);
      if (v < 0 || v >= nv) {
        throw InvalidInputError(
            fmt::format("{}: triangle {} refers to vertex {}, but the mesh has {} vertices",
                        path.string(), f, v, nv));
      }
    }
  }
}

template <typename T>
void append_le(std::string& out, T value) {
  static_assert(sizeof(T) == 1 || sizeof(T) == 2 || sizeof(T) == 4);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native != std::endian::little) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

std::string encode_obj(const TriMesh& mesh) {
  fmt::memory_buffer buf;
  fmt::format_to(std::back_inserter(buf), "# written by sartor: {} vertices, {} triangles\n",
                 mesh.vertices.rows(), mesh.faces.rows());
  // fmt's default double format is the shortest text that reads back exactly.
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    fmt::format_to(std::back_inserter(buf), "v {} {} {}\n", mesh.vertices(i, 0),
                   mesh.vertices(i, 1), mesh.vertices(i, 2));
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    fmt::format_to(std::back_inserter(buf), "f {} {} {}\n", mesh.faces(f, 0) + 1,
                   mesh.faces(f, 1) + 1, mesh.faces(f, 2) + 1);
  }
  return fmt::to_string(buf);
}

std::string encode_ply(const TriMesh& mesh) {
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\ncomment written by sartor\n"
      "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n"
      "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
      mesh.vertices.rows(), mesh.faces.rows());
  out.reserve(out.size() + 12 * mesh.vertices.rows() + 13 * mesh.faces.rows());
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    for (int a = 0; a < 3; ++a) append_le(out, static_cast<float>(mesh.vertices(i, a)));
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    append_le(out, std::uint8_t{3});
    for (int c = 0; c < 3; ++c) append_le(out, static_cast<std::int32_t>(mesh.faces(f, c)));
  }
  return out;
}

std::string encode_stl(const TriMesh& mesh) {
  // Readers take a header starting with "solid" for ASCII STL, so it must not.
  std::string out = "binary STL written by sartor";
  out.resize(80, ' ');
  append_le(out, static_cast<std::uint32_t>(mesh.faces.rows()));
  out.reserve(84 + 50 * mesh.faces.rows());
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0));
    const Vec3 b = mesh.vertices.row(mesh.faces(f, 1));
    const Vec3 c = mesh.vertices.row(mesh.faces(f, 2));
    Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    n = len > 0 ? Vec3(n / len) : Vec3::Zero();  // degenerate facets get a zero normal
    for (int k = 0; k < 3; ++k) append_le(out, static_cast<float>(n[k]));
    for (const Vec3* p : {&a, &b, &c}) {
      for (int k = 0; k < 3; ++k) append_le(out, static_cast<float>((*p)[k]));
    }
    append_le(out, std::uint16_t{0});
  }
  return out;
}

// Positions only, one Draco point per vertex, so indices carry over unchanged.
std::unique_ptr<draco::Mesh> to_draco(const TriMesh& mesh) {
  auto dm = std::make_unique<draco::Mesh>();
  const auto nv = static_cast<std::uint32_t>(mesh.vertices.rows());
  dm->set_num_points(nv);
  draco::GeometryAttribute position;
  position.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false,
                3 * sizeof(float), 0);
  draco::PointAttribute* attr = dm->attribute(dm->AddAttribute(position, true, nv));
  for (std::uint32_t i = 0; i < nv; ++i) {
    const float p[3] = {static_cast<float>(mesh.vertices(i, 0)),
                        static_cast<float>(mesh.vertices(i, 1)),
                        static_cast<float>(mesh.vertices(i, 2))};
    attr->SetAttributeValue(draco::AttributeValueIndex(i), p);
  }
  dm->SetNumFaces(static_cast<std::size_t>(mesh.faces.rows()));
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const draco::Mesh::Face face = {
        draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(f, 0))),
        draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(f, 1))),
        draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(f, 2)))};
    dm->SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)), face);
  }
  return dm;
}

// The GLB carries the geometry in a KHR_draco_mesh_compression buffer view; the
// encoder does that for meshes with compression enabled.
std::string encode_glb(const fs::path& path, const TriMesh& mesh, const WriteMeshOptions& opts) {
  auto dm = to_draco(mesh);
  draco::DracoCompressionOptions compression;
  compression.compression_level = opts.draco_compression_level;
  compression.quantization_position.SetQuantizationBits(opts.draco_position_bits);
  dm->SetCompressionEnabled(true);
  dm->SetCompressionOptions(compression);
  draco::GltfEncoder encoder;
  draco::EncoderBuffer buffer;
  // EncodeToBuffer, not EncodeToFile: the latter picks GLB or .gltf from the
  // extension, and the temporary file ends in ".tmp".
  const draco::Status status = encoder.EncodeToBuffer(*dm, &buffer);
  if (!status.ok()) {
    throw IoError(fmt::format("{}: Draco's glTF encoder failed: {}", path.string(),
                              status.error_msg_string()));
  }
  return std::string(buffer.data(), buffer.size());
}

std::string encode_drc(const fs::path& path, const TriMesh& mesh, const WriteMeshOptions& opts) {
  auto dm = to_draco(mesh);
  draco::Encoder encoder;
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, opts.draco_position_bits);
  const int speed = 10 - opts.draco_compression_level;
  encoder.SetSpeedOptions(speed, speed);
  encoder.SetEncodingMethod(opts.draco_keep_order ? draco::MESH_SEQUENTIAL_ENCODING
                                                  : draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(*dm, &buffer);
  if (!status.ok()) {
    throw IoError(
        fmt::format("{}: Draco's encoder failed: {}", path.string(), status.error_msg_string()));
  }
  return std::string(buffer.data(), buffer.size());
}

}  // namespace

namespace detail {

// No fsync: the promise is that a failed or interrupted write leaves no partial
// file under the real name, not durability across a power cut.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  fs::path tmp = path;
  tmp += ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    throw IoError(fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno)));
  }
  const std::size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
  int err = written == bytes.size() ? 0 : errno;
  if (std::fclose(f) != 0 && err == 0) err = errno;
  if (written != bytes.size() || err != 0) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw IoError(fmt::format("{}: write failed after {} of {} bytes: {}", path.string(), written,
                              bytes.size(), err != 0 ? std::strerror(err) : "short write"));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw IoError(fmt::format("{}: cannot replace it with {}: {}", path.string(), tmp.string(),
                              ec.message()));
  }
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot read: {}", path.string(), std::strerror(errno)));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError(path.string() + ": read failed");
  return ss.str();
}

}  // namespace detail

void write_mesh(const std::filesystem::path& path, const TriMesh& mesh,
                const WriteMeshOptions& opts) {
  const MeshFormat format = format_of(path);
  check_options(opts);
  check_mesh(path, mesh);
  std::string bytes;
  switch (format) {
    case MeshFormat::kObj:
      bytes = encode_obj(mesh);
      break;
    case MeshFormat::kPly:
      bytes = encode_ply(mesh);
      break;
    case MeshFormat::kStl:
      bytes = encode_stl(mesh);
      break;
    case MeshFormat::kGlb:
      bytes = encode_glb(path, mesh, opts);
      break;
    case MeshFormat::kDrc:
      bytes = encode_drc(path, mesh, opts);
      break;
  }
  detail::write_file_atomically(path, bytes);
}

TriMesh read_mesh(const std::filesystem::path& path) {
  // The scan readers report NaN coordinates and over-large files as bad input;
  // for a mesh file both are simply a broken file.
  try {
    return detail::read_mesh_file(path);
  } catch (const InvalidInputError& e) {
    throw IoError(e.what());
  }
}

}  // namespace sartor::modeling
