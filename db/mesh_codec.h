#pragma once
/// \file A body's vertex positions as a compact blob: a Draco point cloud (the
/// sequential coder, which keeps the vertex order, so the positions still fit the
/// template connectivity stored once per topology), quantised to a bound on the
/// error, with a SHA-256 of the decoded positions so a damaged blob is caught.
///
///     EncodedPositions e = encode_positions(mesh.vertices, {.max_error_mm = 0.5});
///     Points back = decode_positions(e.blob, e.hash, mesh.vertices.rows(), "body 17");
///     // |back - mesh.vertices| <= e.max_error_mm, vertex by vertex

#include <cstdint>
#include <string>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::db {

/// Options of encode_positions.
struct PositionCodecOptions {
  /// Largest allowed distance (mm) between a vertex and its decoded position; the
  /// fewest quantisation bits that keep every vertex within it are used.
  double max_error_mm = 0.5;
  /// Draco compression level 0 (fastest) to 10 (smallest).
  int compression_level = 10;
};

/// An encoded position array.
struct EncodedPositions {
  std::vector<std::uint8_t> blob{};  ///< Draco point cloud bytes
  int quantization_bits = 0;       ///< Draco position bits used
  double max_error_mm = 0;         ///< measured largest vertex displacement, mm
  std::string hash{};                ///< SHA-256 (hex) of the decoded positions (positions_hash)
};

/// \brief Compress #V by 3 positions (mm) within opts.max_error_mm.
/// \throw InvalidInputError for an empty array, a non-finite coordinate, or a bound
/// below 0.001 mm; IoError when Draco fails.
EncodedPositions encode_positions(const modeling::Points& positions,
                                  const PositionCodecOptions& opts = {});

/// \brief Decode a blob of encode_positions and check it: exactly `expected_vertices`
/// points whose positions_hash is `expected_hash`.
/// \param source names the blob in error messages ("bodies.sartor: body 17")
/// \throw IoError naming `source` when the blob is not Draco, has another vertex count,
/// or its hash differs (a damaged or altered mesh).
modeling::Points decode_positions(const std::vector<std::uint8_t>& blob,
                                  const std::string& expected_hash,
                                  Eigen::Index expected_vertices, const std::string& source);

/// SHA-256 (hex) of positions as little-endian float32 x, y, z per vertex: the
/// precision Draco decodes to.
std::string positions_hash(const modeling::Points& positions);

}  // namespace sartor::db
