#include "modeling/io/read_scan.h"

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>
#include <draco/point_cloud/point_cloud.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <system_error>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;

// Everything a parser needs to know besides the bytes.
struct Request {
  const fs::path& path;
  std::size_t max_points;
  bool want_faces;  // read_mesh wants triangles; read_scan skips them
};

// What a parser produces. Triangles are collected only when asked for.
struct Geometry {
  Points points;
  std::vector<int> triangles;  // 3 vertex indices per triangle
  std::string format;
  std::size_t points_in_file = 0;
};

// ---- errors ----------------------------------------------------------------

[[noreturn]] void fail(const Request& req, std::string_view problem) {
  throw IoError(fmt::format("{}: {}", req.path.string(), problem));
}

[[noreturn]] void fail_input(const Request& req, std::string_view problem) {
  throw InvalidInputError(fmt::format("{}: {}", req.path.string(), problem));
}

// Quotes file content in an error message. The content may be binary garbage, so
// only printable ASCII goes through and the quote stays short.
std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

void check_point_count(const Request& req, std::uint64_t n) {
  if (n > req.max_points) {
    fail_input(req, fmt::format("{} points, more than the limit of {} "
                                "(ReadScanOptions::max_points)",
                                n, req.max_points));
  }
}

// Triangles have no count of their own to check against the file's size when a
// glTF node graph instances one mesh many times (or an index list repeats the
// same few corners), so they are capped by the vertices read: a closed mesh has
// two triangles a vertex, and four is plenty for any real one.
void check_corner_count(const Request& req, std::uint64_t corners, std::uint64_t vertices) {
  const std::uint64_t triangles = corners / 3;
  if (triangles > 4 * vertices + 1000) {
    fail(req, fmt::format("{} triangles over {} vertices: more than 4 a vertex (a malformed or "
                          "endlessly instanced index list)",
                          triangles, vertices));
  }
}

// Room for `extra` more items. Not reserve(size + extra), which reallocates on
// every call and turns many small appends (a mesh instanced by many glTF
// nodes) quadratic.
template <typename T>
void reserve_more(std::vector<T>& v, std::size_t extra) {
  if (v.capacity() - v.size() < extra) v.reserve(std::max(v.size() + extra, 2 * v.capacity()));
}

// Reports the first non-finite row; binary formats have no line numbers.
void check_finite(const Request& req, const Points& points, std::string_view what) {
  if (points.allFinite()) return;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite()) {
      fail_input(req, fmt::format("{} {} has a non-finite coordinate ({}, {}, {})", what, i,
                                  points(i, 0), points(i, 1), points(i, 2)));
    }
  }
}

Points to_points(const std::vector<double>& xyz) {
  Points p(static_cast<Eigen::Index>(xyz.size() / 3), 3);
  if (!xyz.empty()) std::memcpy(p.data(), xyz.data(), xyz.size() * sizeof(double));
  return p;
}

// ---- the file --------------------------------------------------------------

struct FileBytes {
  std::unique_ptr<char[]> data;
  std::size_t size = 0;
  std::string_view view() const { return {data.get(), size}; }
};

// One fread of the whole file: the parsers then work on memory, and every size
// a header claims can be checked against what is really there.
FileBytes read_file(const Request& req) {
  std::error_code ec;
  const fs::file_status status = fs::status(req.path, ec);
  if (status.type() == fs::file_type::not_found) fail(req, "no such file");
  if (ec) fail(req, fmt::format("cannot open: {}", ec.message()));
  if (fs::is_directory(status)) fail(req, "is a directory, not a file");
  if (!fs::is_regular_file(status)) fail(req, "not a regular file");

  std::FILE* f = std::fopen(req.path.c_str(), "rb");
  if (f == nullptr) fail(req, fmt::format("cannot open: {}", std::strerror(errno)));
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};

  const std::uintmax_t size = fs::file_size(req.path, ec);
  if (ec) fail(req, fmt::format("cannot read its size: {}", ec.message()));
  if (size == 0) fail(req, "empty file");

  FileBytes file;
  try {
    file.data = std::make_unique_for_overwrite<char[]>(size);
  } catch (const std::bad_alloc&) {
    fail(req, fmt::format("too large to read into memory ({} bytes)", size));
  }
  file.size = std::fread(file.data.get(), 1, size, f);
  if (file.size != size) {
    fail(req, std::ferror(f) ? fmt::format("read error: {}", std::strerror(errno))
                             : fmt::format("read only {} of its {} bytes", file.size, size));
  }
  return file;
}

// ---- text ------------------------------------------------------------------

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

// Parses a whole token as a number. Overflow gives +-inf and underflow 0, as
// strtod does, so "1e999" is reported as non-finite rather than as "not a number".
bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (end != s.data() + s.size()) return false;
  if (ec == std::errc::result_out_of_range) {
    out = std::strtod(std::string(s).c_str(), nullptr);
    return true;
  }
  return ec == std::errc();
}

// Whitespace-separated tokens over a buffer.
class Tokenizer {
 public:
  Tokenizer(std::string_view text, std::size_t pos) : text_(text), pos_(pos) {}

  // The next token, or empty at the end of the text.
  std::string_view next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }

  // Skips the rest of the current line.
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  }

 private:
  std::string_view text_;
  std::size_t pos_;
};

// Calls fn(line, line_number) for each line, without its line break.
template <typename Fn>
void for_each_line(std::string_view text, Fn&& fn) {
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    fn(line, ++line_no);
    pos = end + 1;
  }
}

// Appends a polygon as a fan of triangles around its first corner.
void add_fan(std::vector<int>& triangles, const std::vector<int>& polygon) {
  for (std::size_t i = 1; i + 1 < polygon.size(); ++i) {
    triangles.insert(triangles.end(), {polygon[0], polygon[i], polygon[i + 1]});
  }
}

// ---- binary values ---------------------------------------------------------

template <typename U>
U byteswap(U u) {
  if constexpr (sizeof(U) == 1) {
    return u;
  } else if constexpr (sizeof(U) == 2) {
    return static_cast<U>(__builtin_bswap16(u));
  } else if constexpr (sizeof(U) == 4) {
    return __builtin_bswap32(u);
  } else {
    return __builtin_bswap64(u);
  }
}

template <std::size_t N>
struct UintOfSize;
template <>
struct UintOfSize<1> {
  using type = std::uint8_t;
};
template <>
struct UintOfSize<2> {
  using type = std::uint16_t;
};
template <>
struct UintOfSize<4> {
  using type = std::uint32_t;
};
template <>
struct UintOfSize<8> {
  using type = std::uint64_t;
};

// Reads a T from possibly unaligned bytes, byte-swapping when the file's
// endianness differs from the machine's.
template <typename T, bool kSwap>
T load(const char* p) {
  using U = typename UintOfSize<sizeof(T)>::type;
  U u;
  std::memcpy(&u, p, sizeof u);
  if constexpr (kSwap) u = byteswap(u);
  return std::bit_cast<T>(u);
}

// ---- PLY -------------------------------------------------------------------

enum class PlyType : std::uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

std::optional<PlyType> ply_type(std::string_view name) {
  struct Entry {
    std::string_view name;
    PlyType type;
  };
  static constexpr Entry kTypes[] = {
      {"char", PlyType::kInt8},       {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},     {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},   {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},     {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},   {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64},
  };
  for (const auto& e : kTypes) {
    if (e.name == name) return e.type;
  }
  return std::nullopt;
}

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

bool is_integer_type(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

template <bool kSwap>
double load_as_double(const char* p, PlyType t) {
  switch (t) {
    case PlyType::kInt8:
      return load<std::int8_t, kSwap>(p);
    case PlyType::kUint8:
      return load<std::uint8_t, kSwap>(p);
    case PlyType::kInt16:
      return load<std::int16_t, kSwap>(p);
    case PlyType::kUint16:
      return load<std::uint16_t, kSwap>(p);
    case PlyType::kInt32:
      return load<std::int32_t, kSwap>(p);
    case PlyType::kUint32:
      return load<std::uint32_t, kSwap>(p);
    case PlyType::kFloat32:
      return load<float, kSwap>(p);
    case PlyType::kFloat64:
      return load<double, kSwap>(p);
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the value type, or a list's item type
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // a list's length type
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;

  bool has_lists() const {
    return std::any_of(properties.begin(), properties.end(),
                       [](const PlyProperty& p) { return p.is_list; });
  }
  // Bytes of one binary item: exact without lists, a lower bound with them
  // (each list holds at least its length).
  std::size_t min_binary_size() const {
    std::size_t n = 0;
    for (const auto& p : properties) n += ply_size(p.is_list ? p.count_type : p.type);
    return n;
  }
  int find(std::string_view prop_name) const {
    for (std::size_t i = 0; i < properties.size(); ++i) {
      if (properties[i].name == prop_name) return static_cast<int>(i);
    }
    return -1;
  }
};

enum class PlyFormat { kAscii, kBinaryLe, kBinaryBe };

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;  // first byte after the end_header line
};

[[noreturn]] void fail_header(const Request& req, std::string_view why, std::size_t line_no,
                              std::string_view line) {
  fail(req, fmt::format("malformed PLY header: {} on line {}: {}", why, line_no, quote(line)));
}

bool has_ply_magic(std::string_view d) {
  return d.size() >= 4 && d.substr(0, 3) == "ply" && (d[3] == '\n' || d[3] == '\r');
}

PlyHeader parse_ply_header(const Request& req, std::string_view data) {
  PlyHeader header;
  bool has_format = false;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  std::vector<std::string_view> tokens;
  while (true) {
    const std::size_t end = data.find('\n', pos);
    if (end == std::string_view::npos) fail(req, "malformed PLY header: no end_header line");
    const std::string_view line = data.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;

    tokens.clear();
    Tokenizer tok(line, 0);
    for (std::string_view t = tok.next(); !t.empty(); t = tok.next()) tokens.push_back(t);
    const auto bad_line = [&](std::string_view why) { fail_header(req, why, line_no, line); };

    if (line_no == 1) {
      if (tokens.size() != 1 || tokens[0] != "ply") bad_line("no 'ply' magic");
      continue;
    }
    if (tokens.empty()) continue;
    const std::string_view key = tokens[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") break;
    if (key == "format") {
      if (tokens.size() < 2) bad_line("format without a value");
      if (tokens[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (tokens[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLe;
      } else if (tokens[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBe;
      } else {
        bad_line("unknown format");
      }
      has_format = true;
    } else if (key == "element") {
      if (tokens.size() != 3) bad_line("expected 'element <name> <count>'");
      PlyElement el;
      el.name = std::string(tokens[1]);
      const auto [p, ec] =
          std::from_chars(tokens[2].data(), tokens[2].data() + tokens[2].size(), el.count);
      if (ec != std::errc() || p != tokens[2].data() + tokens[2].size()) {
        bad_line("element count is not a non-negative integer");
      }
      header.elements.push_back(std::move(el));
    } else if (key == "property") {
      if (header.elements.empty()) bad_line("property before any element");
      PlyProperty prop;
      if (tokens.size() >= 2 && tokens[1] == "list") {
        if (tokens.size() != 5) bad_line("expected 'property list <count type> <type> <name>'");
        const auto count_type = ply_type(tokens[2]);
        const auto item_type = ply_type(tokens[3]);
        if (!count_type || !item_type) fail_header(req, "unknown property type", line_no, line);
        if (!is_integer_type(*count_type)) {
          fail_header(req, "list length type is not an integer type", line_no, line);
        }
        prop.is_list = true;
        prop.count_type = *count_type;
        prop.type = *item_type;
        prop.name = std::string(tokens[4]);
      } else {
        if (tokens.size() != 3) bad_line("expected 'property <type> <name>'");
        const auto type = ply_type(tokens[1]);
        if (!type) fail_header(req, "unknown property type", line_no, line);
        prop.type = *type;
        prop.name = std::string(tokens[2]);
      }
      header.elements.back().properties.push_back(std::move(prop));
    } else {
      bad_line("unexpected keyword");
    }
  }
  if (!has_format) fail(req, "malformed PLY header: no format line");
  header.data_offset = pos;
  return header;
}

// Where x, y, z and the faces' index lists sit in the header.
struct PlyLayout {
  int vertex_element = -1;
  int xyz[3] = {-1, -1, -1};
  int face_element = -1;
  int face_indices = -1;
  std::uint64_t vertex_count = 0;
};

PlyLayout find_ply_layout(const Request& req, const PlyHeader& header) {
  PlyLayout layout;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& el = header.elements[e];
    if (el.name == "vertex" && layout.vertex_element < 0) {
      layout.vertex_element = static_cast<int>(e);
      static constexpr std::string_view kAxes[] = {"x", "y", "z"};
      for (int a = 0; a < 3; ++a) {
        layout.xyz[a] = el.find(kAxes[a]);
        if (layout.xyz[a] < 0) {
          fail(req, fmt::format("malformed PLY header: the vertex element has no '{}' property",
                                kAxes[a]));
        }
        if (el.properties[layout.xyz[a]].is_list) {
          fail(req, fmt::format("malformed PLY header: vertex property '{}' is a list", kAxes[a]));
        }
      }
      layout.vertex_count = el.count;
    } else if (el.name == "face" && layout.face_element < 0) {
      int idx = el.find("vertex_indices");
      if (idx < 0) idx = el.find("vertex_index");
      if (idx >= 0 && el.properties[idx].is_list && is_integer_type(el.properties[idx].type)) {
        layout.face_element = static_cast<int>(e);
        layout.face_indices = idx;
      }
    }
  }
  if (layout.vertex_element < 0) fail(req, "malformed PLY header: no vertex element");
  return layout;
}

std::string element_noun(const PlyElement& el, std::uint64_t n) {
  if (el.name == "vertex") return n == 1 ? "vertex" : "vertices";
  if (el.name == "face") return n == 1 ? "face" : "faces";
  return fmt::format("'{}' elements", el.name);
}

std::string byte_count(std::uint64_t count, std::uint64_t item_size) {
  std::uint64_t bytes = 0;
  if (__builtin_mul_overflow(count, item_size, &bytes)) return "more than 2^64 bytes";
  return fmt::format("{} bytes", bytes);
}

// Checks a polygon's corner against the header's vertex count and adds it.
void add_face_corner(const Request& req, const PlyLayout& layout, double value, std::uint64_t face,
                     std::vector<int>& polygon) {
  // The int limit matters when faces come before the vertices, whose count has
  // not been checked against max_points yet.
  if (!(value >= 0) || value >= static_cast<double>(layout.vertex_count) ||
      value > std::numeric_limits<int>::max() || value != std::floor(value)) {
    fail(req, fmt::format("face {} refers to vertex {}, but the file has {} vertices", face, value,
                          layout.vertex_count));
  }
  polygon.push_back(static_cast<int>(value));
}

// The vertex element of a binary PLY without lists: fixed stride, one loop.
template <typename T, bool kSwap>
void read_fixed_xyz(const char* base, std::size_t count, std::size_t stride,
                    const std::size_t offset[3], double* out) {
  for (std::size_t i = 0; i < count; ++i, base += stride, out += 3) {
    out[0] = static_cast<double>(load<T, kSwap>(base + offset[0]));
    out[1] = static_cast<double>(load<T, kSwap>(base + offset[1]));
    out[2] = static_cast<double>(load<T, kSwap>(base + offset[2]));
  }
}

template <bool kSwap>
void read_fixed_vertices(const PlyElement& el, const PlyLayout& layout, const char* base,
                         double* out) {
  std::size_t offsets[3] = {};
  std::vector<std::size_t> all_offsets(el.properties.size());
  std::size_t stride = 0;
  for (std::size_t i = 0; i < el.properties.size(); ++i) {
    all_offsets[i] = stride;
    stride += ply_size(el.properties[i].type);
  }
  PlyType types[3];
  for (int a = 0; a < 3; ++a) {
    offsets[a] = all_offsets[layout.xyz[a]];
    types[a] = el.properties[layout.xyz[a]].type;
  }
  const std::size_t n = el.count;
  if (types[0] == types[1] && types[1] == types[2]) {
    switch (types[0]) {
      case PlyType::kInt8:
        return read_fixed_xyz<std::int8_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kUint8:
        return read_fixed_xyz<std::uint8_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kInt16:
        return read_fixed_xyz<std::int16_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kUint16:
        return read_fixed_xyz<std::uint16_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kInt32:
        return read_fixed_xyz<std::int32_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kUint32:
        return read_fixed_xyz<std::uint32_t, kSwap>(base, n, stride, offsets, out);
      case PlyType::kFloat32:
        return read_fixed_xyz<float, kSwap>(base, n, stride, offsets, out);
      case PlyType::kFloat64:
        return read_fixed_xyz<double, kSwap>(base, n, stride, offsets, out);
    }
  }
  for (std::size_t i = 0; i < n; ++i, base += stride, out += 3) {
    for (int a = 0; a < 3; ++a) out[a] = load_as_double<kSwap>(base + offsets[a], types[a]);
  }
}

template <bool kSwap>
void read_ply_binary(const Request& req, std::string_view data, const PlyHeader& header,
                     const PlyLayout& layout, Geometry& geom) {
  std::size_t pos = header.data_offset;
  std::vector<int> polygon;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& el = header.elements[e];
    if (el.properties.empty() || el.count == 0) continue;  // takes no bytes
    const bool is_vertex = static_cast<int>(e) == layout.vertex_element;
    const bool is_face = req.want_faces && static_cast<int>(e) == layout.face_element;
    const bool has_lists = el.has_lists();
    const std::size_t item_size = el.min_binary_size();
    const std::size_t remaining = data.size() - pos;
    // Every later loop and allocation is bounded by this check, so a header
    // claiming billions of items in a small file stops here.
    if (el.count > remaining / item_size) {
      fail(req, fmt::format("truncated: header declares {} {} ({}{}) but only {} bytes follow",
                            el.count, element_noun(el, el.count), has_lists ? "at least " : "",
                            byte_count(el.count, item_size), remaining));
    }
    double* out = nullptr;
    if (is_vertex) {
      check_point_count(req, el.count);
      geom.points.resize(static_cast<Eigen::Index>(el.count), 3);
      out = geom.points.data();
    }
    if (!has_lists) {
      if (is_vertex) read_fixed_vertices<kSwap>(el, layout, data.data() + pos, out);
      pos += el.count * item_size;
      continue;
    }
    // Items with lists have no fixed stride: walk them property by property.
    const auto need = [&](std::size_t bytes, std::uint64_t item) {
      if (bytes > data.size() - pos) {
        fail(req, fmt::format("truncated: the file ends in {} {} of {}", element_noun(el, 1), item,
                              el.count));
      }
    };
    for (std::uint64_t item = 0; item < el.count; ++item) {
      polygon.clear();
      for (std::size_t p = 0; p < el.properties.size(); ++p) {
        const PlyProperty& prop = el.properties[p];
        if (!prop.is_list) {
          const std::size_t size = ply_size(prop.type);
          need(size, item);
          if (is_vertex) {
            for (int a = 0; a < 3; ++a) {
              if (layout.xyz[a] == static_cast<int>(p)) {
                out[3 * item + a] = load_as_double<kSwap>(data.data() + pos, prop.type);
              }
            }
          }
          pos += size;
          continue;
        }
        need(ply_size(prop.count_type), item);
        const double length = load_as_double<kSwap>(data.data() + pos, prop.count_type);
        pos += ply_size(prop.count_type);
        const std::size_t size = ply_size(prop.type);
        if (length < 0 || length > static_cast<double>((data.size() - pos) / size)) {
          fail(req,
               fmt::format("{} {}: list '{}' of length {} {}", element_noun(el, 1), item, prop.name,
                           length, length < 0 ? "is negative" : "runs past the end of the file"));
        }
        const auto n = static_cast<std::size_t>(length);
        if (is_face && static_cast<int>(p) == layout.face_indices) {
          for (std::size_t k = 0; k < n; ++k) {
            add_face_corner(req, layout,
                            load_as_double<kSwap>(data.data() + pos + k * size, prop.type), item,
                            polygon);
          }
        }
        pos += n * size;
      }
      if (is_face) add_fan(geom.triangles, polygon);
    }
  }
}

void read_ply_ascii(const Request& req, std::string_view data, const PlyHeader& header,
                    const PlyLayout& layout, Geometry& geom) {
  Tokenizer tok(data, header.data_offset);
  std::vector<int> polygon;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& el = header.elements[e];
    if (el.properties.empty() || el.count == 0) continue;
    const bool is_vertex = static_cast<int>(e) == layout.vertex_element;
    const bool is_face = req.want_faces && static_cast<int>(e) == layout.face_element;
    double* out = nullptr;
    if (is_vertex) {
      // An ASCII item takes at least one character and a separator per property,
      // so the count can be checked before anything is allocated.
      const std::size_t remaining = data.size() - std::min(data.size(), header.data_offset);
      const std::size_t min_chars = 2 * el.properties.size();
      if (el.count > (remaining + 1) / min_chars) {
        fail(req, fmt::format("truncated: header declares {} vertices of {} properties but only "
                              "{} bytes follow",
                              el.count, el.properties.size(), remaining));
      }
      check_point_count(req, el.count);
      geom.points.resize(static_cast<Eigen::Index>(el.count), 3);
      out = geom.points.data();
    }
    const auto next = [&](std::uint64_t item) {
      const std::string_view t = tok.next();
      if (t.empty()) {
        fail(req, fmt::format("truncated: the file ends in {} {} of {}", element_noun(el, 1), item,
                              el.count));
      }
      return t;
    };
    const auto number = [&](std::string_view t, std::uint64_t item) {
      double v = 0;
      if (!parse_double(t, v)) {
        fail(req, fmt::format("malformed {} {}: {} is not a number", element_noun(el, 1), item,
                              quote(t)));
      }
      return v;
    };
    for (std::uint64_t item = 0; item < el.count; ++item) {
      polygon.clear();
      for (std::size_t p = 0; p < el.properties.size(); ++p) {
        const PlyProperty& prop = el.properties[p];
        const std::string_view t = next(item);
        if (!prop.is_list) {
          if (is_vertex) {
            for (int a = 0; a < 3; ++a) {
              if (layout.xyz[a] == static_cast<int>(p)) out[3 * item + a] = number(t, item);
            }
          }
          continue;
        }
        const double length = number(t, item);
        if (!(length >= 0) || length != std::floor(length) || length > 1e9) {
          fail(req,
               fmt::format("malformed {} {}: list length {}", element_noun(el, 1), item, quote(t)));
        }
        const auto n = static_cast<std::size_t>(length);
        const bool keep = is_face && static_cast<int>(p) == layout.face_indices;
        for (std::size_t k = 0; k < n; ++k) {
          const std::string_view v = next(item);
          if (keep) add_face_corner(req, layout, number(v, item), item, polygon);
        }
      }
      if (is_face) add_fan(geom.triangles, polygon);
    }
  }
}

void read_ply(const Request& req, std::string_view data, Geometry& geom) {
  const PlyHeader header = parse_ply_header(req, data);
  const PlyLayout layout = find_ply_layout(req, header);
  switch (header.format) {
    case PlyFormat::kAscii:
      geom.format = "ply-ascii";
      read_ply_ascii(req, data, header, layout, geom);
      break;
    case PlyFormat::kBinaryLe:
    case PlyFormat::kBinaryBe: {
      const bool file_le = header.format == PlyFormat::kBinaryLe;
      geom.format = file_le ? "ply-binary-le" : "ply-binary-be";
      if (file_le == (std::endian::native == std::endian::little)) {
        read_ply_binary<false>(req, data, header, layout, geom);
      } else {
        read_ply_binary<true>(req, data, header, layout, geom);
      }
      break;
    }
  }
  geom.points_in_file = static_cast<std::size_t>(geom.points.rows());
  check_finite(req, geom.points, "vertex");
}

// ---- OBJ -------------------------------------------------------------------

void read_obj(const Request& req, std::string_view data, Geometry& geom) {
  geom.format = "obj";
  std::vector<double> xyz;
  std::vector<int> polygon;
  // Face corners as written (1-based, or negative = relative); checked once all
  // vertices are known, as some writers put faces before the vertices they use.
  struct Corner {
    long long index;
    std::size_t line;
  };
  std::vector<Corner> corners;
  std::vector<std::size_t> polygon_sizes;
  std::size_t vertex_count = 0;

  for_each_line(data, [&](std::string_view line, std::size_t line_no) {
    line = trim(line);
    if (line.size() < 2 || !is_space(line[1])) return;
    if (line[0] == 'v') {
      Tokenizer tok(line, 1);
      double v[3];
      for (double& c : v) {
        const std::string_view t = tok.next();
        if (!parse_double(t, c)) {
          fail(req, fmt::format("line {}: a vertex needs three numbers: {}", line_no, quote(line)));
        }
      }
      if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
        fail_input(req, fmt::format("line {}: vertex has a non-finite coordinate: {}", line_no,
                                    quote(line)));
      }
      if (++vertex_count > req.max_points) {
        fail_input(
            req, fmt::format("more than {} points (ReadScanOptions::max_points)", req.max_points));
      }
      xyz.insert(xyz.end(), v, v + 3);
    } else if (line[0] == 'f' && req.want_faces) {
      Tokenizer tok(line, 1);
      std::size_t n = 0;
      for (std::string_view t = tok.next(); !t.empty(); t = tok.next()) {
        long long index = 0;
        const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), index);
        if (ec != std::errc() || (p != t.data() + t.size() && *p != '/') || index == 0) {
          fail(req, fmt::format("line {}: bad face corner {}", line_no, quote(t)));
        }
        // Negative indices count back from the last vertex read so far.
        if (index < 0) index += static_cast<long long>(vertex_count) + 1;
        corners.push_back({index, line_no});
        ++n;
      }
      if (n < 3) fail(req, fmt::format("line {}: a face needs three corners", line_no));
      polygon_sizes.push_back(n);
    }
  });

  geom.points = to_points(xyz);
  geom.points_in_file = vertex_count;
  std::size_t c = 0;
  for (const std::size_t n : polygon_sizes) {
    polygon.clear();
    for (std::size_t k = 0; k < n; ++k, ++c) {
      const Corner& corner = corners[c];
      if (corner.index < 1 || corner.index > static_cast<long long>(vertex_count)) {
        fail(req, fmt::format("line {}: face refers to vertex {}, but the file has {} vertices",
                              corner.line, corner.index, vertex_count));
      }
      polygon.push_back(static_cast<int>(corner.index - 1));
    }
    add_fan(geom.triangles, polygon);
  }
}

// ---- STL -------------------------------------------------------------------

// Merges exactly equal corners: open addressing over the bit patterns, since an
// STL repeats each shared corner bit for bit.
class CornerMerger {
 public:
  explicit CornerMerger(std::size_t expected_corners) {
    // A closed mesh has about one vertex per six corners.
    rehash(std::min<std::size_t>(expected_corners / 4, 1 << 22));
  }

  int insert(double x, double y, double z) {
    // +0.0 turns -0.0 into +0.0, which compares equal and must hash equal.
    x += 0.0;
    y += 0.0;
    z += 0.0;
    for (std::size_t slot = hash(x, y, z) & mask_;; slot = (slot + 1) & mask_) {
      const int idx = table_[slot];
      if (idx < 0) {
        const std::size_t fresh = xyz_.size() / 3;
        xyz_.insert(xyz_.end(), {x, y, z});
        table_[slot] = static_cast<int>(fresh);
        if (2 * (fresh + 1) > table_.size()) rehash(fresh + 1);
        return static_cast<int>(fresh);
      }
      const double* p = &xyz_[3 * static_cast<std::size_t>(idx)];
      if (p[0] == x && p[1] == y && p[2] == z) return idx;
    }
  }

  const std::vector<double>& xyz() const { return xyz_; }

 private:
  static std::uint64_t hash(double x, double y, double z) {
    std::uint64_t h = std::bit_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull;
    h = (h ^ (h >> 29)) + std::bit_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full;
    h = (h ^ (h >> 32)) + std::bit_cast<std::uint64_t>(z) * 0x165667B19E3779F9ull;
    return h ^ (h >> 31);
  }

  // Keeps the table at most half full, so probes stay short and always end.
  void rehash(std::size_t entries) {
    std::size_t capacity = 16;
    while (capacity < 4 * entries) capacity *= 2;
    table_.assign(capacity, -1);
    mask_ = capacity - 1;
    const std::size_t n = xyz_.size() / 3;
    for (std::size_t i = 0; i < n; ++i) {
      const double* p = &xyz_[3 * i];
      std::size_t slot = hash(p[0], p[1], p[2]) & mask_;
      while (table_[slot] >= 0) slot = (slot + 1) & mask_;
      table_[slot] = static_cast<int>(i);
    }
  }

  std::vector<int> table_;
  std::size_t mask_ = 0;
  std::vector<double> xyz_;
};

bool looks_like_ascii_stl(std::string_view d) {
  if (d.size() < 6 || d.substr(0, 5) != "solid" || !is_space(d[5])) return false;
  // Binary STL headers may start with "solid" too; their facet data is not text.
  const std::string_view head = d.substr(0, std::min<std::size_t>(d.size(), 4096));
  return std::all_of(head.begin(), head.end(), [](char ch) {
    const auto c = static_cast<unsigned char>(ch);
    return c >= 0x20 || is_space(ch);
  });
}

void read_stl_binary(const Request& req, std::string_view data, Geometry& geom) {
  geom.format = "stl-binary";
  constexpr std::size_t kHeader = 84;
  constexpr std::size_t kFacet = 50;
  if (data.size() < kHeader) {
    fail(req, fmt::format("not an STL file: too short for binary STL ({} bytes; the header "
                          "alone takes {})",
                          data.size(), kHeader));
  }
  const std::uint32_t n = std::endian::native == std::endian::little
                              ? load<std::uint32_t, false>(data.data() + 80)
                              : load<std::uint32_t, true>(data.data() + 80);
  const std::uint64_t need = static_cast<std::uint64_t>(n) * kFacet;
  if (need > data.size() - kHeader) {
    fail(req, fmt::format("truncated: binary STL header declares {} triangles ({} bytes) but only "
                          "{} bytes follow",
                          n, need, data.size() - kHeader));
  }
  if (n == 0) fail(req, "binary STL with no triangles");
  CornerMerger merger(3 * static_cast<std::size_t>(n));
  if (req.want_faces) geom.triangles.reserve(3 * static_cast<std::size_t>(n));
  const char* facet = data.data() + kHeader;
  constexpr bool kSwap = std::endian::native != std::endian::little;
  for (std::uint32_t t = 0; t < n; ++t, facet += kFacet) {
    for (int c = 0; c < 3; ++c) {
      const char* p = facet + 12 + 12 * c;  // after the facet normal
      const double x = load<float, kSwap>(p);
      const double y = load<float, kSwap>(p + 4);
      const double z = load<float, kSwap>(p + 8);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        fail_input(req,
                   fmt::format("triangle {} has a non-finite corner ({}, {}, {})", t, x, y, z));
      }
      const int idx = merger.insert(x, y, z);
      if (req.want_faces) geom.triangles.push_back(idx);
    }
  }
  geom.points_in_file = 3 * static_cast<std::size_t>(n);
  check_point_count(req, merger.xyz().size() / 3);
  geom.points = to_points(merger.xyz());
}

void read_stl_ascii(const Request& req, std::string_view data, Geometry& geom) {
  geom.format = "stl-ascii";
  Tokenizer tok(data, 0);
  tok.skip_line();                        // "solid <name>": the name may be anything
  CornerMerger merger(data.size() / 64);  // a facet takes about 250 bytes
  std::vector<int> polygon;
  std::size_t facets = 0;
  std::size_t corners = 0;
  const auto close_polygon = [&]() {
    if (polygon.empty()) return;
    if (polygon.size() < 3) {
      fail(req,
           fmt::format("malformed ASCII STL: facet {} has {} vertices", facets, polygon.size()));
    }
    if (req.want_faces) add_fan(geom.triangles, polygon);
    polygon.clear();
    ++facets;
  };
  for (std::string_view t = tok.next(); !t.empty(); t = tok.next()) {
    if (t == "vertex") {
      double v[3];
      for (double& c : v) {
        const std::string_view num = tok.next();
        if (num.empty()) fail(req, fmt::format("truncated: the file ends inside facet {}", facets));
        if (!parse_double(num, c)) {
          fail(req, fmt::format("malformed ASCII STL: facet {}: vertex coordinate {} is not a "
                                "number",
                                facets, quote(num)));
        }
      }
      if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
        fail_input(req, fmt::format("facet {} has a non-finite corner ({}, {}, {})", facets, v[0],
                                    v[1], v[2]));
      }
      polygon.push_back(merger.insert(v[0], v[1], v[2]));
      ++corners;
    } else if (t == "endloop" || t == "endfacet") {
      close_polygon();
    }
  }
  if (!polygon.empty()) {
    fail(req, fmt::format("truncated: the file ends inside facet {}", facets));
  }
  geom.points_in_file = corners;
  check_point_count(req, merger.xyz().size() / 3);
  geom.points = to_points(merger.xyz());
}

void read_stl(const Request& req, std::string_view data, Geometry& geom) {
  bool binary_size = false;
  if (data.size() >= 84) {
    const std::uint32_t n = std::endian::native == std::endian::little
                                ? load<std::uint32_t, false>(data.data() + 80)
                                : load<std::uint32_t, true>(data.data() + 80);
    binary_size = data.size() == 84 + 50 * static_cast<std::uint64_t>(n);
  }
  if (!binary_size && looks_like_ascii_stl(data)) {
    read_stl_ascii(req, data, geom);
  } else {
    read_stl_binary(req, data, geom);
  }
}

// ---- XYZ / CSV point lists -------------------------------------------------

// Splits a point-list line into fields. A ';' line is European CSV, where ','
// is the decimal mark; otherwise ',' or runs of whitespace separate fields.
void split_fields(std::string_view line, std::vector<std::string>& fields) {
  fields.clear();
  const bool semicolons = line.find(';') != std::string_view::npos;
  const bool commas = !semicolons && line.find(',') != std::string_view::npos;
  if (semicolons || commas) {
    const char sep = semicolons ? ';' : ',';
    std::size_t pos = 0;
    while (true) {
      const std::size_t end = std::min(line.find(sep, pos), line.size());
      std::string field(trim(line.substr(pos, end - pos)));
      if (semicolons) std::replace(field.begin(), field.end(), ',', '.');
      fields.push_back(std::move(field));
      if (end >= line.size()) break;
      pos = end + 1;
    }
    return;
  }
  Tokenizer tok(line, 0);
  for (std::string_view t = tok.next(); !t.empty(); t = tok.next()) fields.emplace_back(t);
}

void read_xyz(const Request& req, std::string_view data, std::string_view format, Geometry& geom) {
  if (req.want_faces) fail(req, "a point list has no faces");
  geom.format = std::string(format);
  std::vector<double> xyz;
  std::vector<std::string> fields;
  bool first_data_line = true;
  for_each_line(data, [&](std::string_view line, std::size_t line_no) {
    line = trim(line);
    if (line.empty() || line.front() == '#' || line.substr(0, 2) == "//") return;
    split_fields(line, fields);
    double v[3];
    bool numeric = fields.size() >= 3;
    for (int a = 0; a < 3 && numeric; ++a) numeric = parse_double(fields[a], v[a]);
    const bool is_header = first_data_line;
    first_data_line = false;
    if (!numeric) {
      if (is_header) return;  // a column header such as "x,y,z"
      fail(req, fmt::format("line {}: expected three numbers, got {}", line_no, quote(line)));
    }
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
      fail_input(req, fmt::format("line {}: non-finite coordinate: {}", line_no, quote(line)));
    }
    if (xyz.size() / 3 >= req.max_points) {
      fail_input(req,
                 fmt::format("more than {} points (ReadScanOptions::max_points)", req.max_points));
    }
    xyz.insert(xyz.end(), v, v + 3);
  });
  geom.points = to_points(xyz);
  geom.points_in_file = static_cast<std::size_t>(geom.points.rows());
}

// ---- Draco ------------------------------------------------------------------

// Appends a decoded Draco geometry. Vertices are the position attribute's values
// and faces index them, so corners that Draco split for other attributes
// (normals, UVs) share one vertex again.
void append_draco(const Request& req, const draco::PointCloud& pc, const draco::Mesh* mesh,
                  const draco::PointAttribute* pos, std::vector<double>& xyz,
                  std::vector<int>& triangles) {
  if (pos == nullptr) fail(req, "Draco geometry without a POSITION attribute");
  if (pos->num_components() < 3) {
    fail(req, fmt::format("Draco POSITION has {} components, not 3", pos->num_components()));
  }
  const std::size_t n = pos->size();
  const std::size_t first = xyz.size() / 3;
  check_point_count(req, first + n);
  // Float positions only, read as they are. ConvertValue would take any data
  // type, bool included, whose bytes from the file need not be 0 or 1 (undefined
  // behaviour; found by fuzz_drc). Draco's own encoder always decodes to float.
  const draco::DataType type = pos->data_type();
  if (type != draco::DT_FLOAT32 && type != draco::DT_FLOAT64) {
    fail(req, fmt::format("Draco POSITION has data type {} (only float positions are read)",
                          static_cast<int>(type)));
  }
  xyz.resize(3 * (first + n));
  for (std::size_t i = 0; i < n; ++i) {
    const draco::AttributeValueIndex avi(static_cast<std::uint32_t>(i));
    double* out = &xyz[3 * (first + i)];
    bool ok = false;
    if (type == draco::DT_FLOAT32) {
      std::array<float, 3> v;
      ok = pos->GetValue<float, 3>(avi, &v);
      if (ok) std::copy(v.begin(), v.end(), out);
    } else {
      std::array<double, 3> v;
      ok = pos->GetValue<double, 3>(avi, &v);
      if (ok) std::copy(v.begin(), v.end(), out);
    }
    if (!ok) fail(req, "Draco POSITION values run past the end of their data");
  }
  if (mesh == nullptr || !req.want_faces) return;
  check_corner_count(req, triangles.size() + 3 * static_cast<std::uint64_t>(mesh->num_faces()),
                     xyz.size() / 3);
  reserve_more(triangles, 3 * static_cast<std::size_t>(mesh->num_faces()));
  for (std::uint32_t f = 0; f < mesh->num_faces(); ++f) {
    for (const draco::PointIndex& p : mesh->face(draco::FaceIndex(f))) {
      if (p.value() >= pc.num_points() || pos->mapped_index(p).value() >= n) {
        fail(req, fmt::format("Draco face {} refers to a point outside the mesh", f));
      }
      triangles.push_back(static_cast<int>(first + pos->mapped_index(p).value()));
    }
  }
}

// Draco's decoder sizes its arrays from the counts in the stream before it reads
// what they count: a 54-byte point cloud claiming two billion points made it
// allocate 8.5 GB, a 121-byte Edgebreaker mesh claiming 320 million faces 3.8 GB
// (found by fuzz_xyz and fuzz_drc). So the counts are read here first, from the
// layout of Draco's bitstream (versions 1.0 to 2.2), and checked against
// max_points and the bytes there are: no encoding packs 64 points or faces a
// byte.
class DracoHeaderReader {
 public:
  DracoHeaderReader(const Request& req, std::string_view data, std::string_view what)
      : req_(req), data_(data), what_(what) {}

  void check() {
    constexpr std::size_t kHeader = 11;  // "DRACO", version, type, method, flags
    if (data_.size() < kHeader || data_.substr(0, 5) != "DRACO") return;  // Draco says why
    const int major = static_cast<unsigned char>(data_[5]);
    const int minor = static_cast<unsigned char>(data_[6]);
    version_ = (major << 8) | minor;
    const int type = static_cast<unsigned char>(data_[7]);
    const int method = static_cast<unsigned char>(data_[8]);
    const auto flags = static_cast<std::uint16_t>(static_cast<unsigned char>(data_[9]) |
                                                  (static_cast<unsigned char>(data_[10]) << 8));
    pos_ = kHeader;
    if (version_ >= kV1_3 && (flags & 0x8000)) skip_metadata();
    // Before bitstream 2.3 a k-d tree point cloud repeats its point count, as a
    // uint32 after the attribute descriptors, and Draco sizes the attribute by
    // that one (found by fuzz_drc: 256 GB for a 44-byte file). Draco has
    // written 2.3 since 2018; older such files are refused rather than parsed.
    if (type == 0 && method == 1 && version_ < kV2_3) {
      bad(fmt::format("Draco k-d tree point clouds of bitstream {}.{} (before 2.3) are not read; "
                      "re-encode it with a current Draco",
                      major, minor));
    }
    if (type == 0) {  // point cloud, sequential or k-d tree: int32 point count
      const auto n = static_cast<std::int32_t>(u32());
      if (n < 0) bad(fmt::format("malformed Draco header: {} points", n));
      check_count(static_cast<std::uint64_t>(n), "points");
    } else if (type == 1 && method == 0) {  // sequential mesh
      const std::uint64_t faces = version_ < kV2_2 ? u32() : varint();
      const std::uint64_t points = version_ < kV2_2 ? u32() : varint();
      check_count(faces, "faces");
      check_count(points, "points");
    } else if (type == 1 && method == 1) {  // Edgebreaker mesh
      u8();  // the traversal decoder's type
      if (version_ < kV2_2) check_count(version_ < kV2_0 ? u32() : varint(), "new vertices");
      const std::uint64_t vertices = version_ < kV2_0 ? u32() : varint();
      const std::uint64_t faces = version_ < kV2_0 ? u32() : varint();
      check_count(faces, "faces");
      check_count(vertices, "vertices");
    }
  }

 private:
  [[noreturn]] void bad(std::string_view problem) const {
    fail(req_, fmt::format("{}{}", what_, problem));
  }
  [[noreturn]] void truncated() const { bad("truncated Draco header"); }

  void check_count(std::uint64_t n, std::string_view of) const {
    if (of == "points") check_point_count(req_, n);
    if (n > 64 * static_cast<std::uint64_t>(data_.size()) + 1000) {
      bad(fmt::format("truncated: Draco header declares {} {} but there are {} bytes", n, of,
                      data_.size()));
    }
  }

  std::uint8_t u8() {
    if (pos_ >= data_.size()) truncated();
    return static_cast<std::uint8_t>(data_[pos_++]);
  }
  std::uint32_t u32() {
    if (data_.size() - pos_ < 4) truncated();
    const auto v = load<std::uint32_t, std::endian::native != std::endian::little>(data_.data() +
                                                                                   pos_);
    pos_ += 4;
    return v;
  }
  // Draco's varint: 7 bits a byte, low groups first, at most 5 bytes for 32 bits
  // (the bits above 32 are dropped, as Draco's decoder does).
  std::uint32_t varint() {
    std::uint64_t v = 0;
    for (int i = 0; i < 5; ++i) {
      const std::uint8_t b = u8();
      v |= static_cast<std::uint64_t>(b & 0x7f) << (7 * i);
      if (!(b & 0x80)) return static_cast<std::uint32_t>(v);
    }
    bad("malformed Draco header: a varint longer than 5 bytes");
  }
  void skip(std::uint64_t n) {
    if (n > data_.size() - pos_) truncated();
    pos_ += static_cast<std::size_t>(n);
  }
  void skip_entries() {
    const std::uint32_t entries = varint();
    if (entries > data_.size() - pos_) truncated();
    for (std::uint32_t i = 0; i < entries; ++i) {
      skip(u8());        // name
      skip(varint());    // value
    }
  }
  // The geometry metadata: per-attribute blocks, then the geometry's own. A block
  // is its entries and then its named sub-blocks, depth first, so the sub-blocks
  // of the whole tree follow one another and a count of those pending suffices.
  void skip_metadata() {
    const std::uint32_t attribute_blocks = varint();
    if (attribute_blocks > data_.size() - pos_) truncated();
    for (std::uint32_t i = 0; i <= attribute_blocks; ++i) {
      if (i < attribute_blocks) varint();  // the attribute's unique id
      std::uint64_t pending = 0;
      skip_entries();
      pending += varint();
      while (pending > 0) {
        if (pending > data_.size() - pos_) truncated();
        --pending;
        skip(u8());  // name
        skip_entries();
        pending += varint();
      }
    }
  }

  static constexpr int kV1_3 = (1 << 8) | 3;  // Draco's bitstream version 1.3
  static constexpr int kV2_0 = 2 << 8;        // 2.0
  static constexpr int kV2_2 = (2 << 8) | 2;  // 2.2
  static constexpr int kV2_3 = (2 << 8) | 3;  // 2.3

  const Request& req_;
  std::string_view data_;
  std::string_view what_;
  std::size_t pos_ = 0;
  int version_ = 0;
};

void check_draco_header(const Request& req, std::string_view data, std::string_view what = {}) {
  DracoHeaderReader(req, data, what).check();
}

void read_draco(const Request& req, std::string_view data, Geometry& geom) {
  geom.format = "drc";
  check_draco_header(req, data);
  draco::DecoderBuffer buffer;
  buffer.Init(data.data(), data.size());
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok()) fail(req, fmt::format("not a valid Draco file: {}", type.status().error_msg()));
  buffer.Init(data.data(), data.size());
  draco::Decoder decoder;
  std::vector<double> xyz;
  if (type.value() == draco::TRIANGULAR_MESH) {
    auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
    if (!mesh.ok()) fail(req, fmt::format("not a valid Draco file: {}", mesh.status().error_msg()));
    const draco::Mesh& m = *mesh.value();
    append_draco(req, m, &m, m.GetNamedAttribute(draco::GeometryAttribute::POSITION), xyz,
                 geom.triangles);
    geom.points_in_file = m.num_points();
  } else {
    if (req.want_faces) fail(req, "a Draco point cloud, not a mesh");
    auto pc = decoder.DecodePointCloudFromBuffer(&buffer);
    if (!pc.ok()) fail(req, fmt::format("not a valid Draco file: {}", pc.status().error_msg()));
    append_draco(req, *pc.value(), nullptr,
                 pc.value()->GetNamedAttribute(draco::GeometryAttribute::POSITION), xyz,
                 geom.triangles);
    geom.points_in_file = pc.value()->num_points();
  }
  geom.points = to_points(xyz);
  check_finite(req, geom.points, "vertex");
}

// ---- GLB ---------------------------------------------------------------------

// Our own reader rather than Draco's glTF decoder: that one (through tinygltf)
// trusts indices and lengths in the JSON and crashes on damaged files. Every
// index and byte range here is checked before use. Reads the binary container
// with its own BIN chunk, triangle and point primitives, plain float positions
// or KHR_draco_mesh_compression, and node transforms.
class GlbReader {
 public:
  GlbReader(const Request& req, std::string_view data) : req_(req), data_(data) {}

  void read(Geometry& geom) {
    read_container();
    const json* scenes = array_member(root_, "scenes");
    const json* nodes = array_member(root_, "nodes");
    if (scenes != nullptr && !scenes->empty() && nodes != nullptr) {
      const std::size_t scene = index_member(root_, "scene").value_or(0);
      const json& s = object_at(*scenes, scene, "scene");
      if (const json* roots = array_member(s, "nodes")) {
        for (const json& n : *roots) {
          visit_node(as_index(n, "scene node"), Eigen::Matrix4d::Identity(), 0);
        }
      }
    } else if (const json* meshes = array_member(root_, "meshes")) {
      // No scene graph: take every mesh as it is.
      for (std::size_t m = 0; m < meshes->size(); ++m) {
        read_gltf_mesh(m, Eigen::Matrix4d::Identity());
      }
    }
    geom.format = "glb";
    geom.points = to_points(xyz_);
    geom.triangles = std::move(triangles_);
    geom.points_in_file = static_cast<std::size_t>(geom.points.rows());
    check_finite(req_, geom.points, "vertex");
  }

 private:
  using json = nlohmann::json;

  [[noreturn]] void bad(std::string_view why) const {
    fail(req_, fmt::format("malformed GLB: {}", why));
  }

  std::uint32_t u32(std::size_t at) const {
    return std::endian::native == std::endian::little
               ? load<std::uint32_t, false>(data_.data() + at)
               : load<std::uint32_t, true>(data_.data() + at);
  }

  void read_container() {
    if (data_.size() < 20) bad("shorter than a GLB header and one chunk");
    if (u32(4) != 2) bad(fmt::format("glTF container version {}, not 2", u32(4)));
    const std::size_t length = u32(8);
    if (length > data_.size()) {
      fail(req_, fmt::format("truncated: GLB header declares {} bytes but the file has {}", length,
                             data_.size()));
    }
    std::size_t pos = 12;
    bool has_json = false;
    while (pos + 8 <= length) {
      const std::size_t chunk = u32(pos);
      const std::uint32_t type = u32(pos + 4);
      pos += 8;
      if (chunk > length - pos) bad("a chunk runs past the end of the file");
      const std::string_view body = data_.substr(pos, chunk);
      if (type == 0x4E4F534Au && !has_json) {  // "JSON"
        root_ = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
        if (root_.is_discarded() || !root_.is_object()) bad("the JSON chunk is not a JSON object");
        has_json = true;
      } else if (type == 0x004E4942u && !has_bin_) {  // "BIN\0"
        bin_ = body;
        has_bin_ = true;
      }
      pos += (chunk + 3) & ~std::size_t{3};  // chunks are 4-byte aligned
    }
    if (!has_json) bad("no JSON chunk");
  }

  // ---- checked JSON access
  static const json* member(const json& j, const char* key) {
    if (!j.is_object()) return nullptr;
    const auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
  }
  static const json* array_member(const json& j, const char* key) {
    const json* m = member(j, key);
    return m != nullptr && m->is_array() ? m : nullptr;
  }
  static std::optional<std::size_t> index_member(const json& j, const char* key) {
    const json* m = member(j, key);
    if (m == nullptr || !m->is_number_unsigned()) return std::nullopt;
    return static_cast<std::size_t>(m->get<std::uint64_t>());
  }
  std::size_t as_index(const json& j, std::string_view what) const {
    if (!j.is_number_unsigned()) bad(fmt::format("{} is not an index", what));
    return static_cast<std::size_t>(j.get<std::uint64_t>());
  }
  std::size_t required_index(const json& j, const char* key, std::string_view what) const {
    const auto v = index_member(j, key);
    if (!v) bad(fmt::format("{} has no valid '{}'", what, key));
    return *v;
  }
  const json& object_at(const json& array, std::size_t i, std::string_view what) const {
    if (i >= array.size() || !array[i].is_object()) bad(fmt::format("no {} {}", what, i));
    return array[i];
  }
  const json& root_object(const char* key, std::size_t i, std::string_view what) const {
    const json* a = array_member(root_, key);
    if (a == nullptr)
      bad(fmt::format("{} {} is referenced but there is no '{}' array", what, i, key));
    return object_at(*a, i, what);
  }
  // n numbers, or nullopt when the member is absent.
  std::optional<std::vector<double>> numbers(const json& j, const char* key, std::size_t n) const {
    const json* m = member(j, key);
    if (m == nullptr) return std::nullopt;
    if (!m->is_array() || m->size() != n) bad(fmt::format("'{}' is not {} numbers", key, n));
    std::vector<double> v;
    for (const json& x : *m) {
      if (!x.is_number()) bad(fmt::format("'{}' is not {} numbers", key, n));
      v.push_back(x.get<double>());
    }
    return v;
  }

  // ---- scene graph
  void visit_node(std::size_t index, const Eigen::Matrix4d& parent, int depth) {
    // A DAG of nodes can multiply visits, and a cycle would never end.
    if (depth > 64) bad("node hierarchy too deep or cyclic");
    if (++visits_ > kMaxVisits) bad(kTooManyVisits);
    const json& node = root_object("nodes", index, "node");
    Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
    if (const auto m = numbers(node, "matrix", 16)) {
      for (int k = 0; k < 16; ++k) local(k % 4, k / 4) = (*m)[k];  // column-major
    } else {
      const auto t = numbers(node, "translation", 3);
      const auto r = numbers(node, "rotation", 4);
      const auto s = numbers(node, "scale", 3);
      Eigen::Matrix3d rs = Eigen::Matrix3d::Identity();
      if (r)
        rs = Eigen::Quaterniond((*r)[3], (*r)[0], (*r)[1], (*r)[2]).normalized().toRotationMatrix();
      if (s) rs = rs * Eigen::Vector3d((*s)[0], (*s)[1], (*s)[2]).asDiagonal();
      local.topLeftCorner<3, 3>() = rs;
      if (t) local.topRightCorner<3, 1>() = Eigen::Vector3d((*t)[0], (*t)[1], (*t)[2]);
    }
    const Eigen::Matrix4d world = parent * local;
    if (const auto mesh = index_member(node, "mesh")) read_gltf_mesh(*mesh, world);
    if (const json* children = array_member(node, "children")) {
      for (const json& c : *children) visit_node(as_index(c, "child node"), world, depth + 1);
    }
  }

  void read_gltf_mesh(std::size_t index, const Eigen::Matrix4d& world) {
    const json& mesh = root_object("meshes", index, "mesh");
    const json* primitives = array_member(mesh, "primitives");
    if (primitives == nullptr) return;
    for (const json& prim : *primitives) {
      // Primitives count against the same budget as nodes: a node graph that
      // multiplies a mesh of many primitives must end too.
      if (++visits_ > kMaxVisits) bad(kTooManyVisits);
      const std::size_t first = xyz_.size() / 3;
      read_primitive(prim);
      for (std::size_t i = first; i < xyz_.size() / 3; ++i) {
        const Eigen::Vector4d p =
            world * Eigen::Vector4d(xyz_[3 * i], xyz_[3 * i + 1], xyz_[3 * i + 2], 1);
        for (int a = 0; a < 3; ++a) xyz_[3 * i + a] = p[a];
      }
    }
  }

  void read_primitive(const json& prim) {
    const std::size_t mode = index_member(prim, "mode").value_or(4);
    if (mode != 4 && mode != 0) {
      bad(fmt::format("primitive mode {} (only triangles and points are read)", mode));
    }
    const json* draco_ext = member(prim, "extensions");
    if (draco_ext != nullptr) draco_ext = member(*draco_ext, "KHR_draco_mesh_compression");
    if (draco_ext != nullptr) return read_draco_primitive(*draco_ext, mode == 4);

    const json* attributes = member(prim, "attributes");
    const auto position = attributes ? index_member(*attributes, "POSITION") : std::nullopt;
    if (!position) bad("a primitive has no POSITION accessor");
    const std::size_t first = xyz_.size() / 3;
    const std::size_t count = read_positions(*position);
    if (mode != 4 || !req_.want_faces) return;
    if (const auto indices = index_member(prim, "indices")) {
      read_indices(*indices, first, count);
    } else {
      if (count % 3 != 0) bad("unindexed triangles with a vertex count not divisible by 3");
      check_corner_count(req_, triangles_.size() + static_cast<std::uint64_t>(count),
                         xyz_.size() / 3);
      for (std::size_t i = 0; i < count; ++i) triangles_.push_back(static_cast<int>(first + i));
    }
  }

  void read_draco_primitive(const json& ext, bool triangles) {
    const std::string_view bytes = view_bytes(required_index(ext, "bufferView", "Draco extension"));
    const json* attributes = member(ext, "attributes");
    const auto id = attributes ? index_member(*attributes, "POSITION") : std::nullopt;
    if (!id || *id > std::numeric_limits<std::uint32_t>::max()) {
      bad("Draco extension without a POSITION attribute id");
    }
    check_draco_header(req_, bytes, "Draco buffer: ");
    draco::DecoderBuffer buffer;
    buffer.Init(bytes.data(), bytes.size());
    draco::Decoder decoder;
    if (triangles) {
      auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
      if (!mesh.ok()) bad(fmt::format("Draco buffer: {}", mesh.status().error_msg()));
      const draco::Mesh& m = *mesh.value();
      append_draco(req_, m, &m, m.GetAttributeByUniqueId(static_cast<std::uint32_t>(*id)), xyz_,
                   triangles_);
    } else {
      auto pc = decoder.DecodePointCloudFromBuffer(&buffer);
      if (!pc.ok()) bad(fmt::format("Draco buffer: {}", pc.status().error_msg()));
      append_draco(req_, *pc.value(), nullptr,
                   pc.value()->GetAttributeByUniqueId(static_cast<std::uint32_t>(*id)), xyz_,
                   triangles_);
    }
  }

  // The bytes of a buffer view; only the GLB's own BIN chunk is a buffer here.
  std::string_view view_bytes(std::size_t index, std::size_t* stride = nullptr) const {
    const json& view = root_object("bufferViews", index, "bufferView");
    const std::size_t buffer = required_index(view, "buffer", "a bufferView");
    const json& buf = root_object("buffers", buffer, "buffer");
    if (buffer != 0 || member(buf, "uri") != nullptr) bad("external buffers are not read");
    if (!has_bin_) bad("a bufferView refers to the BIN chunk, but there is none");
    const std::size_t offset = index_member(view, "byteOffset").value_or(0);
    const std::size_t length = required_index(view, "byteLength", "a bufferView");
    if (offset > bin_.size() || length > bin_.size() - offset) {
      bad(fmt::format("bufferView {} runs past the BIN chunk", index));
    }
    if (stride != nullptr) *stride = index_member(view, "byteStride").value_or(0);
    return bin_.substr(offset, length);
  }

  struct Accessor {
    std::string_view bytes;  // from the accessor's first element to the view's end
    std::size_t count = 0;
    std::size_t stride = 0;
    std::size_t component_type = 0;
  };

  // Checks that `count` elements of `element_size` bytes fit the view.
  Accessor accessor(std::size_t index, std::string_view type, std::size_t element_size) const {
    const json& acc = root_object("accessors", index, "accessor");
    Accessor a;
    a.count = required_index(acc, "count", "an accessor");
    a.component_type = required_index(acc, "componentType", "an accessor");
    const json* t = member(acc, "type");
    if (t == nullptr || !t->is_string() || t->get<std::string>() != type) {
      bad(fmt::format("accessor {} is not of type {}", index, type));
    }
    std::size_t stride = 0;
    const std::string_view view =
        view_bytes(required_index(acc, "bufferView", "an accessor"), &stride);
    const std::size_t offset = index_member(acc, "byteOffset").value_or(0);
    a.stride = stride == 0 ? element_size : stride;
    if (a.stride < element_size)
      bad(fmt::format("accessor {}: byteStride below the element size", index));
    if (offset > view.size()) bad(fmt::format("accessor {} starts past its bufferView", index));
    a.bytes = view.substr(offset);
    // The last element starts (count - 1) strides in and must end inside the view.
    const bool fits = a.count == 0 || (element_size <= a.bytes.size() &&
                                       a.count - 1 <= (a.bytes.size() - element_size) / a.stride);
    if (!fits) bad(fmt::format("accessor {}: {} elements run past its bufferView", index, a.count));
    return a;
  }

  std::size_t read_positions(std::size_t index) {
    const Accessor a = accessor(index, "VEC3", 12);
    if (a.component_type != 5126) bad("POSITION is not float (quantised positions are not read)");
    const std::size_t first = xyz_.size() / 3;
    check_point_count(req_, first + a.count);
    xyz_.resize(3 * (first + a.count));
    constexpr bool kSwap = std::endian::native != std::endian::little;
    for (std::size_t i = 0; i < a.count; ++i) {
      const char* p = a.bytes.data() + i * a.stride;
      for (int k = 0; k < 3; ++k) xyz_[3 * (first + i) + k] = load<float, kSwap>(p + 4 * k);
    }
    return a.count;
  }

  void read_indices(std::size_t index, std::size_t first, std::size_t vertex_count) {
    const json& acc = root_object("accessors", index, "accessor");
    const std::size_t type = required_index(acc, "componentType", "an accessor");
    const std::size_t size = type == 5121 ? 1 : type == 5123 ? 2 : type == 5125 ? 4 : 0;
    if (size == 0) bad(fmt::format("index accessor {} has component type {}", index, type));
    const Accessor a = accessor(index, "SCALAR", size);
    if (a.count % 3 != 0)
      bad(fmt::format("index accessor {}: count {} is not a multiple of 3", index, a.count));
    constexpr bool kSwap = std::endian::native != std::endian::little;
    check_corner_count(req_, triangles_.size() + static_cast<std::uint64_t>(a.count),
                       xyz_.size() / 3);
    reserve_more(triangles_, a.count);
    for (std::size_t i = 0; i < a.count; ++i) {
      const char* p = a.bytes.data() + i * a.stride;
      const std::size_t v = size == 1   ? load<std::uint8_t, kSwap>(p)
                            : size == 2 ? load<std::uint16_t, kSwap>(p)
                                        : load<std::uint32_t, kSwap>(p);
      if (v >= vertex_count)
        bad(fmt::format("index {} is outside the {} vertices", v, vertex_count));
      triangles_.push_back(static_cast<int>(first + v));
    }
  }

  const Request& req_;
  std::string_view data_;
  json root_;
  std::string_view bin_;
  bool has_bin_ = false;
  std::vector<double> xyz_;
  std::vector<int> triangles_;
  // Node and primitive visits. A scan is one mesh or a few; 10,000 leaves room
  // for any scene and bounds the work of a graph that multiplies visits (found
  // by fuzz_glb: 100,000 visits of the 2 KB seed dag-instancing.glb took 11 s
  // under the sanitizers on a loaded machine; 10,000 take 0.4 s).
  static constexpr int kMaxVisits = 10000;
  static constexpr const char* kTooManyVisits =
      "node hierarchy instances its meshes too often (over 10000 node and primitive visits)";
  int visits_ = 0;
};

// ---- dispatch --------------------------------------------------------------

std::string lowercase_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

Geometry read_geometry(const Request& req) {
  const FileBytes file = read_file(req);
  const std::string_view data = file.view();
  const std::string ext = lowercase_extension(req.path);
  Geometry geom;
  if (has_ply_magic(data)) {
    read_ply(req, data, geom);
  } else if (data.substr(0, 5) == "DRACO") {
    read_draco(req, data, geom);
  } else if (data.substr(0, 4) == "glTF") {
    GlbReader(req, data).read(geom);
  } else if (ext == ".glb") {
    fail(req, "not a GLB file: it does not start with 'glTF'");
  } else if (ext == ".gltf") {
    fail(req, "glTF JSON files are not read; convert it to binary glTF (.glb)");
  } else if (ext == ".stl" || looks_like_ascii_stl(data)) {
    read_stl(req, data, geom);
  } else if (ext == ".obj") {
    read_obj(req, data, geom);
  } else if (ext == ".xyz" || ext == ".asc" || ext == ".txt" || ext == ".pts") {
    read_xyz(req, data, "xyz", geom);
  } else if (ext == ".csv") {
    read_xyz(req, data, "csv", geom);
  } else if (ext == ".ply") {
    fail(req, "not a PLY file: it does not start with a 'ply' line");
  } else if (ext == ".drc") {
    fail(req, "not a Draco file: it does not start with 'DRACO'");
  } else {
    fail(req, fmt::format("unknown format{}: expected PLY, OBJ, STL, XYZ/ASC/TXT/CSV, DRC or GLB",
                          ext.empty() ? "" : " " + quote(ext)));
  }
  if (geom.points.rows() == 0) fail(req, "contains no points");
  return geom;
}

void append_float_le(std::string& out, float v) {
  std::uint32_t u = std::bit_cast<std::uint32_t>(v);
  if constexpr (std::endian::native != std::endian::little) u = byteswap(u);
  char bytes[4];
  std::memcpy(bytes, &u, 4);
  out.append(bytes, 4);
}

}  // namespace

ScanData read_scan(const std::filesystem::path& path, const ReadScanOptions& opts) {
  const Request req{path, opts.max_points, false};
  Geometry geom = read_geometry(req);
  return ScanData{std::move(geom.points), std::move(geom.format), geom.points_in_file};
}

void write_points_ply(const std::filesystem::path& path, const Points& points,
                      const std::string& comment) {
  constexpr double kFloatMax = std::numeric_limits<float>::max();
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite() || points.row(i).cwiseAbs().maxCoeff() > kFloatMax) {
      throw InvalidInputError(fmt::format("{}: point {} ({}, {}, {}) is not a finite float",
                                          path.string(), i, points(i, 0), points(i, 1),
                                          points(i, 2)));
    }
  }
  std::string line = comment.empty() ? std::string("written by sartor") : comment;
  std::replace(line.begin(), line.end(), '\n', ' ');
  std::replace(line.begin(), line.end(), '\r', ' ');
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\ncomment {}\nelement vertex {}\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n",
      line, points.rows());
  out.reserve(out.size() + 12 * static_cast<std::size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    for (int a = 0; a < 3; ++a) append_float_le(out, static_cast<float>(points(i, a)));
  }
  detail::write_file_atomically(path, out);
}

namespace detail {

TriMesh read_mesh_file(const std::filesystem::path& path) {
  const Request req{path, ReadScanOptions{}.max_points, true};
  Geometry geom = read_geometry(req);
  if (geom.triangles.empty()) {
    fail(req, "has no faces (for a point cloud use read_scan)");
  }
  TriMesh mesh;
  mesh.vertices = std::move(geom.points);
  mesh.faces = Eigen::Map<const Faces>(geom.triangles.data(),
                                       static_cast<Eigen::Index>(geom.triangles.size() / 3), 3);
  return mesh;
}

}  // namespace detail
}  // namespace sartor::modeling
