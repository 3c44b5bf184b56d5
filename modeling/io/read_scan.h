#pragma once
/// \file Scan readers: a point cloud from PLY (ASCII, binary little/big endian,
/// float/double, any extra properties), OBJ (vertices, faces ignored), STL (ASCII,
/// binary; triangle corners, deduplicated), XYZ/ASC/TXT/CSV point lists, Draco .drc.

#include <filesystem>
#include <string>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// What was read, with where it came from.
struct ScanData {
  Points points;       ///< #P by 3, in the file's own units and axes
  std::string format;  ///< "ply-binary-le", "ply-ascii", "obj", "stl-binary", "xyz", "drc", ...
  std::size_t points_in_file = 0;  ///< before deduplication (STL corners)
};

/// Options for read_scan.
struct ReadScanOptions {
  /// Refuse files with more points than this (memory cap: 24 bytes a point).
  std::size_t max_points = 25'000'000;
};

/// \brief Read a scan's points. The format is found from the content (PLY magic,
/// binary STL size) and the extension.
/// \throw IoError for a missing, unreadable, empty, truncated or malformed file,
/// InvalidInputError for NaN/Inf coordinates or too many points; the message
/// names the file and the problem.
ScanData read_scan(const std::filesystem::path& path, const ReadScanOptions& opts = {});

/// \brief Write a point cloud as binary little-endian PLY (float x, y, z).
/// \param comment written as a PLY comment line
/// \throw IoError when the file cannot be written.
void write_points_ply(const std::filesystem::path& path, const Points& points,
                      const std::string& comment = {});

}  // namespace sartor::modeling
