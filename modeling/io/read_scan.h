#pragma once
/// \file Scan readers: a point cloud from PLY (ASCII, binary little/big endian,
/// any scalar types, any extra properties), OBJ (vertices, faces ignored), STL
/// (ASCII, binary; triangle corners, deduplicated), XYZ/ASC/TXT/CSV point lists,
/// Draco .drc (point cloud or mesh) and binary glTF .glb (mesh vertices, plain or
/// KHR_draco_mesh_compression).
///
///     ScanData scan = read_scan("subject_0042.ply");
///     // scan.points: #P by 3, scan.format == "ply-binary-le"

#include <filesystem>
#include <string>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// What was read, with where it came from.
struct ScanData {
  Points points;  ///< #P by 3, in the file's own units and axes
  /// "ply-ascii", "ply-binary-le", "ply-binary-be", "obj", "stl-ascii",
  /// "stl-binary", "xyz" (.xyz/.asc/.txt/.pts), "csv", "drc" or "glb".
  std::string format;
  std::size_t points_in_file = 0;  ///< before deduplication (STL corners)
};

/// Options for read_scan.
struct ReadScanOptions {
  /// Refuse files with more points than this (memory cap: 24 bytes a point).
  std::size_t max_points = 25'000'000;
};

/// \brief Read a scan's points. The format is found from the content (PLY, Draco
/// and glTF magic, ASCII or binary STL) and the extension.
/// \throw IoError for a missing, unreadable, empty, truncated or malformed file,
/// InvalidInputError for NaN/Inf coordinates or too many points; the message
/// names the file and the problem.
ScanData read_scan(const std::filesystem::path& path, const ReadScanOptions& opts = {});

/// \brief Write a point cloud as binary little-endian PLY (float x, y, z), through a
/// temporary file and a rename.
/// \param points #P by 3
/// \param comment written as a PLY comment line (line breaks become spaces)
/// \throw IoError when the file cannot be written, InvalidInputError for a
/// coordinate that is not finite or does not fit a float.
void write_points_ply(const std::filesystem::path& path, const Points& points,
                      const std::string& comment = {});

namespace detail {
/// \brief The vertices and triangles of a mesh file (OBJ, PLY, STL, Draco, GLB),
/// parsed by the same code as read_scan; this is read_mesh's implementation.
/// STL corners are merged where exactly equal; polygons are fan-triangulated.
/// \throw IoError naming the file and the problem, InvalidInputError for NaN/Inf
/// coordinates or more than ReadScanOptions::max_points vertices.
TriMesh read_mesh_file(const std::filesystem::path& path);
}  // namespace detail

}  // namespace sartor::modeling
