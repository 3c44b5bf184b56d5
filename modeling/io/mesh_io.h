#pragma once
/// \file Mesh files: OBJ, PLY (binary), STL (binary) and Draco-compressed GLB
/// (KHR_draco_mesh_compression, through Draco's glTF encoder) or .drc.
///
///     write_mesh("body.glb", mesh, {.draco_position_bits = 12});
///     TriMesh back = read_mesh("body.glb");

#include <filesystem>
#include <string>
#include <string_view>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// Options for write_mesh.
struct WriteMeshOptions {
  /// Draco position quantisation bits for .glb / .drc, 1 to 30 (14 bits over a 2 m
  /// body is about 0.12 mm of rounding).
  int draco_position_bits = 14;
  /// Draco compression level 0 (fastest) to 10 (smallest).
  int draco_compression_level = 7;
  /// Keep vertex and triangle order in .drc files (Draco's sequential coder), so a
  /// body read back still matches its template vertex by vertex; the file is about
  /// six times larger (207 KB against 33 KB for a 13,380-vertex body). False lets
  /// Edgebreaker reorder them. Draco's glTF encoder always reorders a .glb.
  bool draco_keep_order = true;
};

/// \brief Write a triangle mesh; the format follows the extension
/// (.obj, .ply, .stl, .glb, .drc; any case). Writes to `path`.tmp and renames, so
/// a failed write never leaves a half-written file.
/// \param mesh #V by 3 finite positions (mm) and at least one triangle
/// \throw IoError when the file cannot be written, InvalidInputError for an
/// unknown extension, out-of-range options, or a mesh with no triangles, a
/// non-finite vertex or a face index outside [0, #V).
void write_mesh(const std::filesystem::path& path, const TriMesh& mesh,
                const WriteMeshOptions& opts = {});

/// \brief Read a triangle mesh from OBJ, PLY, STL, binary glTF (.glb, plain or
/// Draco-compressed, node transforms applied) or Draco .drc. Polygons are
/// fan-triangulated; STL corners are merged where exactly equal. Vertex order is
/// the file's (so a .glb from write_mesh comes back reordered). glTF JSON (.gltf)
/// is not read.
/// \throw IoError naming the file and what is wrong (also for a file without
/// faces, or with NaN/Inf coordinates).
TriMesh read_mesh(const std::filesystem::path& path);

namespace detail {
/// \brief Write `bytes` to `path`.tmp, then rename it to `path`; on failure the
/// temporary file is removed. Shared by the mesh and point-cloud writers.
/// \throw IoError naming the path and the system's reason.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

/// \brief The whole file as bytes. Shared by the model and measurement readers.
/// \throw IoError naming the path and the system's reason when it cannot be
/// opened, or when reading fails part way.
std::string read_file(const std::filesystem::path& path);
}  // namespace detail

}  // namespace sartor::modeling
