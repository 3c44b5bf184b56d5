#include "db/mesh_codec.h"

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/encoder_buffer.h>
#include <draco/point_cloud/point_cloud.h>
#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <memory>

#include "db/sha256.h"
#include "modeling/core/errors.h"

namespace sartor::db {

using modeling::Points;

namespace {

std::vector<std::uint8_t> encode_bits(const Points& p, int bits, int level) {
  draco::PointCloud pc;
  const auto n = static_cast<std::uint32_t>(p.rows());
  pc.set_num_points(n);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false,
          3 * sizeof(float), 0);
  draco::PointAttribute* attr = pc.attribute(pc.AddAttribute(ga, true, n));
  for (std::uint32_t i = 0; i < n; ++i) {
    const float v[3] = {float(p(i, 0)), float(p(i, 1)), float(p(i, 2))};
    attr->SetAttributeValue(draco::AttributeValueIndex(i), v);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
  const int speed = 10 - level;
  enc.SetSpeedOptions(speed, speed);
  // The sequential coder keeps point order; the kd-tree coder would reorder.
  enc.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buf;
  const draco::Status st = enc.EncodePointCloudToBuffer(pc, &buf);
  if (!st.ok()) throw IoError("Draco's point-cloud encoder failed: " + st.error_msg_string());
  return std::vector<std::uint8_t>(buf.data(), buf.data() + buf.size());
}

// Decoded points, or an error text.
bool decode(const std::vector<std::uint8_t>& blob, Points& out, std::string& error) {
  draco::DecoderBuffer buf;
  buf.Init(reinterpret_cast<const char*>(blob.data()), blob.size());
  draco::Decoder dec;
  auto res = dec.DecodePointCloudFromBuffer(&buf);
  if (!res.ok()) {
    error = "not a Draco point cloud: " + res.status().error_msg_string();
    return false;
  }
  const std::unique_ptr<draco::PointCloud> pc = std::move(res).value();
  const draco::PointAttribute* pos = pc->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (pos == nullptr || pos->num_components() != 3) {
    error = "Draco blob without 3-component positions";
    return false;
  }
  out.resize(pc->num_points(), 3);
  for (std::uint32_t i = 0; i < pc->num_points(); ++i) {
    float v[3];
    if (!pos->ConvertValue<float>(pos->mapped_index(draco::PointIndex(i)), 3, v)) {
      error = "Draco positions cannot be read as numbers";
      return false;
    }
    out(i, 0) = v[0];
    out(i, 1) = v[1];
    out(i, 2) = v[2];
  }
  return true;
}

}  // namespace

std::string positions_hash(const Points& positions) {
  static_assert(std::endian::native == std::endian::little, "the hash assumes little-endian floats");
  std::vector<float> f(static_cast<std::size_t>(positions.size()));
  for (Eigen::Index i = 0; i < positions.rows(); ++i)
    for (int k = 0; k < 3; ++k) f[std::size_t(3 * i + k)] = float(positions(i, k));
  Sha256 h;
  h.update(std::span(reinterpret_cast<const std::uint8_t*>(f.data()), f.size() * sizeof(float)));
  return h.hex();
}

EncodedPositions encode_positions(const Points& positions, const PositionCodecOptions& opts) {
  if (positions.rows() == 0) throw InvalidInputError("encode_positions: no vertices");
  if (!positions.allFinite()) throw InvalidInputError("encode_positions: a vertex is not finite");
  if (!(opts.max_error_mm >= 0.001))
    throw InvalidInputError("Violated constraint: PositionCodecOptions::max_error_mm >= 0.001");
  if (opts.compression_level < 0 || opts.compression_level > 10)
    throw InvalidInputError("Violated constraint: 0 <= PositionCodecOptions::compression_level <= 10");
  // Draco quantises every axis on one grid over the largest extent: per axis the
  // rounding is at most half a step, so the displacement is at most sqrt(3)/2 steps.
  const double extent = (positions.colwise().maxCoeff() - positions.colwise().minCoeff()).maxCoeff();
  int bits = 1;
  while (bits < 30 && std::sqrt(3.0) / 2 * extent / double((1u << bits) - 1) > opts.max_error_mm) ++bits;
  for (;; ++bits) {
    EncodedPositions e;
    e.blob = encode_bits(positions, bits, opts.compression_level);
    e.quantization_bits = bits;
    Points back;
    std::string error;
    if (!decode(e.blob, back, error)) throw IoError("encode_positions: " + error);
    SARTOR_ASSERT(back.rows() == positions.rows(), "Draco changed the vertex count");
    e.max_error_mm = (back - positions).rowwise().norm().maxCoeff();
    // float32 rounding on top of the grid may add a hair; then one more bit.
    if (e.max_error_mm <= opts.max_error_mm || bits >= 30) {
      e.hash = positions_hash(back);
      return e;
    }
  }
}

Points decode_positions(const std::vector<std::uint8_t>& blob, const std::string& expected_hash,
                        Eigen::Index expected_vertices, const std::string& source) {
  Points out;
  std::string error;
  if (!decode(blob, out, error)) throw IoError(source + ": mesh " + error);
  if (out.rows() != expected_vertices)
    throw IoError(fmt::format("{}: mesh has {} vertices, the template {}", source, out.rows(),
                              expected_vertices));
  if (positions_hash(out) != expected_hash)
    throw IoError(source + ": decoded mesh does not match its stored hash (damaged or altered)");
  return out;
}

}  // namespace sartor::db
