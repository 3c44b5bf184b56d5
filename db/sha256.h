#pragma once
/// \file SHA-256 (FIPS 180-4), for content hashes of scans and of decoded meshes.
///
///     Sha256 h;
///     h.update(bytes);
///     std::string hex = h.hex();  // 64 lower-case hex digits

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace sartor::db {

/// An incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  /// Feed bytes; may be called any number of times.
  void update(std::span<const std::uint8_t> bytes);
  void update(std::string_view bytes);
  /// \brief The digest as 64 lower-case hex digits. Finishes the hash: call once.
  std::string hex();

 private:
  void block(const std::uint8_t* p);
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buf_{};
  std::size_t buf_len_ = 0;
  std::uint64_t total_ = 0;
};

/// SHA-256 of `bytes` as 64 lower-case hex digits.
std::string sha256_hex(std::string_view bytes);

}  // namespace sartor::db
