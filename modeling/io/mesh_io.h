#pragma once
/// \file Mesh files: OBJ, PLY (binary), STL (binary) and Draco-compressed GLB
/// (KHR_draco_mesh_compression, through Draco's glTF encoder).

#include <filesystem>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// Options for write_mesh.
struct WriteMeshOptions {
  /// Draco position quantisation bits for .glb / .drc (14 bits over a 2 m body is
  /// about 0.12 mm of rounding).
  int draco_position_bits = 14;
  /// Draco compression level 0 (fastest) to 10 (smallest).
  int draco_compression_level = 7;
};

/// \brief Write a triangle mesh; the format follows the extension
/// (.obj, .ply, .stl, .glb, .drc). Writes to a temporary file and renames, so a
/// failed write never leaves a half-written file.
/// \throw IoError when the file cannot be written, InvalidInputError for an
/// unknown extension.
void write_mesh(const std::filesystem::path& path, const TriMesh& mesh,
                const WriteMeshOptions& opts = {});

/// \brief Read a triangle mesh from OBJ, PLY, STL, GLB/glTF or Draco .drc.
/// Polygons are fan-triangulated.
/// \throw IoError naming the file and what is wrong.
TriMesh read_mesh(const std::filesystem::path& path);

}  // namespace sartor::modeling
