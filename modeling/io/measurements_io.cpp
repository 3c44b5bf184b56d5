#include "modeling/io/measurements_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <optional>
#include <set>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"

namespace sartor::modeling {
namespace {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;

// ---- a small XML reader --------------------------------------------------------
// Enough XML for measurement files: the declaration, comments, processing
// instructions, a DOCTYPE, CDATA, elements with quoted attributes, character and
// the five predefined entity references. No namespaces or DTD entities.

struct XmlNode {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string text;  // character data directly inside, entities decoded
  std::vector<XmlNode> children;

  const std::string* attribute(const std::string& key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
  const XmlNode* child(const std::string& key) const {
    for (const auto& c : children)
      if (c.name == key) return &c;
    return nullptr;
  }
};

class XmlParser {
 public:
  XmlParser(const std::string& text, const std::string& source) : s_(text), source_(source) {}

  XmlNode parse_document() {
    skip_misc();
    if (!peek('<')) fail("no root element");
    XmlNode root = parse_element();
    skip_misc();
    if (pos_ != s_.size()) fail("content after the root element </" + root.name + ">");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    const auto line = 1 + std::count(s_.begin(), s_.begin() + static_cast<long>(std::min(pos_, s_.size())), '\n');
    throw InvalidInputError(fmt::format("{}: not a valid XML file: line {}: {}", source_, line, what));
  }
  bool peek(char c) const { return pos_ < s_.size() && s_[pos_] == c; }
  bool starts(std::string_view t) const { return s_.compare(pos_, t.size(), t) == 0; }
  void skip_space() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  void skip_past(std::string_view end, const char* what) {
    const auto at = s_.find(end, pos_);
    if (at == std::string::npos) fail(std::string("unterminated ") + what);
    pos_ = at + end.size();
  }
  // Whitespace, comments, processing instructions and a DOCTYPE outside the root.
  void skip_misc() {
    if (starts("\xEF\xBB\xBF")) pos_ += 3;  // UTF-8 byte-order mark
    for (;;) {
      skip_space();
      if (starts("<?")) skip_past("?>", "processing instruction");
      else if (starts("<!--")) skip_past("-->", "comment");
      else if (starts("<!DOCTYPE")) skip_past(">", "DOCTYPE");
      else return;
    }
  }
  static bool name_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
           c == ':' || static_cast<unsigned char>(c) >= 0x80;
  }
  std::string parse_name() {
    const auto start = pos_;
    while (pos_ < s_.size() && name_char(s_[pos_])) ++pos_;
    if (pos_ == start) fail("expected a name");
    return s_.substr(start, pos_ - start);
  }
  void append_utf8(std::string& out, unsigned long cp) {
    if (cp == 0 || cp > 0x10FFFF) fail("bad character reference");
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  // At '&': decode one reference into `out`.
  void parse_reference(std::string& out) {
    const auto semi = s_.find(';', pos_);
    if (semi == std::string::npos || semi - pos_ > 12) fail("bad entity reference");
    const std::string ref = s_.substr(pos_ + 1, semi - pos_ - 1);
    pos_ = semi + 1;
    if (ref == "amp") out += '&';
    else if (ref == "lt") out += '<';
    else if (ref == "gt") out += '>';
    else if (ref == "quot") out += '"';
    else if (ref == "apos") out += '\'';
    else if (ref.size() > 1 && ref[0] == '#') {
      const bool hex = ref[1] == 'x' || ref[1] == 'X';
      const std::string digits = ref.substr(hex ? 2 : 1);
      unsigned long cp = 0;
      const auto [end, ec] =
          std::from_chars(digits.data(), digits.data() + digits.size(), cp, hex ? 16 : 10);
      if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty())
        fail("bad character reference &" + ref + ";");
      append_utf8(out, cp);
    } else {
      fail("unknown entity &" + ref + ";");
    }
  }
  XmlNode parse_element() {
    ++pos_;  // '<'
    XmlNode node;
    node.name = parse_name();
    for (;;) {
      skip_space();
      if (starts("/>")) {
        pos_ += 2;
        return node;
      }
      if (peek('>')) {
        ++pos_;
        break;
      }
      std::string key = parse_name();
      skip_space();
      if (!peek('=')) fail("attribute '" + key + "' of <" + node.name + "> has no value");
      ++pos_;
      skip_space();
      if (!peek('"') && !peek('\'')) fail("attribute '" + key + "' value must be quoted");
      const char quote = s_[pos_++];
      std::string value;
      while (pos_ < s_.size() && s_[pos_] != quote) {
        if (s_[pos_] == '<') fail("'<' inside attribute '" + key + "'");
        if (s_[pos_] == '&') parse_reference(value);
        else value += s_[pos_++];
      }
      if (pos_ >= s_.size()) fail("unterminated attribute '" + key + "'");
      ++pos_;
      node.attributes.emplace_back(std::move(key), std::move(value));
    }
    // Content up to the matching end tag.
    for (;;) {
      if (pos_ >= s_.size()) fail("<" + node.name + "> is not closed");
      if (starts("</")) {
        pos_ += 2;
        const std::string end = parse_name();
        if (end != node.name) fail("</" + end + "> closes <" + node.name + ">");
        skip_space();
        if (!peek('>')) fail("bad end tag </" + end);
        ++pos_;
        return node;
      }
      if (starts("<!--")) {
        skip_past("-->", "comment");
      } else if (starts("<![CDATA[")) {
        const auto start = pos_ + 9;
        skip_past("]]>", "CDATA section");
        node.text += s_.substr(start, pos_ - 3 - start);
      } else if (starts("<?")) {
        skip_past("?>", "processing instruction");
      } else if (peek('<')) {
        node.children.push_back(parse_element());
      } else if (peek('&')) {
        parse_reference(node.text);
      } else {
        node.text += s_[pos_++];
      }
    }
  }

  const std::string& s_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// ---- units ------------------------------------------------------------------------

// Millimetres per file unit, and the decimals that keep 0.01 mm.
struct LengthUnit {
  double mm;
  int decimals;
};

std::optional<LengthUnit> length_unit(const std::string& unit) {
  if (unit == "mm") return LengthUnit{1.0, 2};
  if (unit == "cm") return LengthUnit{10.0, 3};
  if (unit == "inch") return LengthUnit{25.4, 4};
  return std::nullopt;
}

// Fixed decimals without trailing zeros: 912.40 -> "912.4", 88.000 -> "88".
std::string format_number(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

bool parse_double(const std::string& text, double& out) {
  const std::string t = trim(text);
  if (t.empty()) return false;
  const char* first = t.data();
  if (*first == '+') ++first;
  const auto [end, ec] = std::from_chars(first, t.data() + t.size(), out);
  return ec == std::errc() && end == t.data() + t.size();
}

void check_options(const MeasurementFileOptions& opts) {
  if (!length_unit(opts.unit)) {
    throw InvalidInputError(fmt::format(
        "Violated constraint: MeasurementFileOptions::unit is mm, cm or inch (is '{}')", opts.unit));
  }
  if (opts.gender != "unknown" && opts.gender != "male" && opts.gender != "female") {
    throw InvalidInputError(fmt::format(
        "Violated constraint: MeasurementFileOptions::gender is unknown, male or female (is '{}')",
        opts.gender));
  }
}

void check_size(const Measurements& m, const Catalogue& catalogue) {
  if (m.values.size() != catalogue.size()) {
    throw InvalidInputError(fmt::format("measurements have {} values; the catalogue has {} entries",
                                        m.values.size(), catalogue.size()));
  }
}

// Seamly2D and Valentina share one individual-file layout; only the root element
// and the format version differ.
std::string seamly_xml(const char* root, const char* version, const Measurements& m,
                       const MeasurementFileOptions& opts, const Catalogue& catalogue) {
  check_options(opts);
  check_size(m, catalogue);
  const LengthUnit unit = *length_unit(opts.unit);
  std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += fmt::format("<{}>\n", root);
  out += "    <!--Measurements created with sartor.-->\n";
  out += fmt::format("    <version>{}</version>\n", version);
  out += "    <read-only>false</read-only>\n";
  out += opts.notes.empty() ? "    <notes/>\n"
                            : fmt::format("    <notes>{}</notes>\n", xml_escape(opts.notes));
  out += fmt::format("    <unit>{}</unit>\n", opts.unit);
  out += "    <pm_system>998</pm_system>\n";
  out += "    <personal>\n";
  out += "        <family-name/>\n";
  out += opts.given_name.empty()
             ? "        <given-name/>\n"
             : fmt::format("        <given-name>{}</given-name>\n", xml_escape(opts.given_name));
  out += "        <birth-date>1800-01-01</birth-date>\n";
  out += fmt::format("        <gender>{}</gender>\n", opts.gender);
  out += "        <email/>\n";
  out += "    </personal>\n";
  out += "    <body-measurements>\n";
  for (std::size_t i = 0; i < catalogue.size(); ++i) {
    const auto& spec = catalogue.measurements[i];
    const double v = m.values[i];
    if (spec.seamly2d.empty() || !std::isfinite(v) || v <= 0) continue;
    // Angles stay in degrees whatever the file's length unit.
    const std::string text = spec.unit == "deg" ? format_number(v, 2)
                                                : format_number(v / unit.mm, unit.decimals);
    out += fmt::format("        <m name=\"{}\" value=\"{}\"/>\n", xml_escape(spec.seamly2d), text);
  }
  out += "    </body-measurements>\n";
  out += fmt::format("</{}>\n", root);
  return out;
}

// FreeSewing keeps every measurement in millimetres except these, in degrees
// (FreeSewing's config: degreeMeasurements).
const std::set<std::string>& freesewing_degree_names() {
  static const std::set<std::string> names{"shoulderSlope"};
  return names;
}

bool freesewing_unit_matches(const MeasurementSpec& spec) {
  return freesewing_degree_names().count(spec.freesewing) ? spec.unit == "deg" : spec.unit != "deg";
}

std::string read_text(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError(path.string() + ": no such file");
  if (std::filesystem::is_directory(path))
    throw IoError(path.string() + ": is a folder, not a measurement file");
  return detail::read_file(path);
}

std::map<std::string, double> read_seamly_file(const std::filesystem::path& path,
                                               const char* expected_root, const char* program) {
  const std::string text = read_text(path);
  // The root is checked here, before the values, so a .vit handed to read_smis
  // says what it is rather than failing later.
  XmlParser parser(text, path.string());
  const XmlNode root = parser.parse_document();
  if (root.name != expected_root) {
    throw InvalidInputError(fmt::format(
        "{}: the root element is <{}>; a {} individual measurement file has <{}>", path.string(),
        root.name, program, expected_root));
  }
  return parse_seamly_measurements(text, path.string());
}

}  // namespace

// ---- sartor JSON ------------------------------------------------------------------

nlohmann::json measurements_to_json(const BodyMeasurement& m, const Catalogue& catalogue) {
  check_size(m.values, catalogue);
  json doc;
  doc["catalogue_version"] = catalogue.version;
  json values = json::object();
  for (std::size_t i = 0; i < catalogue.size(); ++i) {
    const auto& spec = catalogue.measurements[i];
    const double v = m.values.values[i];
    values[spec.name] = {{"value", std::isfinite(v) ? json(v) : json(nullptr)}, {"unit", spec.unit}};
  }
  doc["measurements"] = std::move(values);
  json landmarks = json::object();
  for (const auto& [name, p] : m.landmarks) {
    landmarks[name] = p.allFinite() ? json::array({p.x(), p.y(), p.z()}) : json(nullptr);
  }
  doc["landmarks"] = std::move(landmarks);
  json levels = json::object();
  for (const auto& [name, z] : m.levels) levels[name] = std::isfinite(z) ? json(z) : json(nullptr);
  doc["levels"] = std::move(levels);
  return doc;
}

std::map<std::string, double> measurement_values_from_json(const nlohmann::json& doc,
                                                           const std::string& source_name,
                                                           const Catalogue& catalogue) {
  auto fail = [&](const std::string& what) -> void {
    throw InvalidInputError(source_name + ": " + what);
  };
  if (!doc.is_object() || !doc.contains("measurements") || !doc["measurements"].is_object())
    fail("no \"measurements\" object");
  std::map<std::string, double> out;
  for (const auto& [name, entry] : doc["measurements"].items()) {
    const int i = catalogue.find(name);
    if (i < 0) fail("unknown measurement '" + name + "' (see `sartor catalogue`)");
    const auto& spec = catalogue.measurements[static_cast<std::size_t>(i)];
    const json* value = &entry;
    if (entry.is_object()) {
      if (entry.contains("unit") && entry["unit"] != spec.unit) {
        fail(fmt::format("measurement '{}' is in {}; sartor takes it in {}", name,
                         entry["unit"].dump(), spec.unit));
      }
      if (!entry.contains("value")) fail("measurement '" + name + "' has no \"value\"");
      value = &entry["value"];
    }
    if (value->is_null()) continue;
    if (!value->is_number() || !std::isfinite(value->get<double>()))
      fail(fmt::format("measurement '{}' is {}, expected a finite number", name, value->dump()));
    out[name] = value->get<double>();
  }
  return out;
}

// ---- Seamly2D / Valentina ----------------------------------------------------------

std::string measurements_to_smis(const Measurements& m, const MeasurementFileOptions& opts,
                                 const Catalogue& catalogue) {
  return seamly_xml("smis", "0.3.4", m, opts, catalogue);
}

std::string measurements_to_vit(const Measurements& m, const MeasurementFileOptions& opts,
                                const Catalogue& catalogue) {
  return seamly_xml("vit", "0.3.3", m, opts, catalogue);
}

std::map<std::string, double> parse_seamly_measurements(const std::string& text,
                                                        const std::string& source_name,
                                                        const Catalogue& catalogue) {
  auto fail = [&](const std::string& what) -> void {
    throw InvalidInputError(source_name + ": " + what);
  };
  XmlParser parser(text, source_name);
  const XmlNode root = parser.parse_document();
  if (root.name == "smms" || root.name == "vst") {
    fail(fmt::format("<{}> is a multisize measurement table; sartor reads individual "
                     "measurements (<smis> or <vit>)",
                     root.name));
  }
  if (root.name != "smis" && root.name != "vit") {
    fail(fmt::format("the root element is <{}>; expected <smis> (Seamly2D) or <vit> (Valentina) "
                     "individual measurements",
                     root.name));
  }
  const XmlNode* unit_node = root.child("unit");
  if (!unit_node) fail("no <unit> element");
  const std::string unit_name = trim(unit_node->text);
  const auto unit = length_unit(unit_name);
  if (!unit) fail(fmt::format("unknown <unit> '{}' (expected mm, cm or inch)", unit_name));
  const XmlNode* body = root.child("body-measurements");
  if (!body) fail("no <body-measurements> element");

  std::map<std::string, double> out;
  std::map<std::string, std::string> seen;  // catalogue name -> file name, for duplicates
  int index = 0;
  for (const XmlNode& m : body->children) {
    ++index;
    if (m.name != "m") continue;
    const std::string* name = m.attribute("name");
    if (!name || name->empty()) fail(fmt::format("<m> number {} has no name", index));
    const std::string* value = m.attribute("value");
    if (!value) fail(fmt::format("measurement '{}' has no value", *name));
    if ((*name)[0] == '@') continue;  // the user's own measurements
    int i = -1;
    for (std::size_t k = 0; k < catalogue.size() && i < 0; ++k)
      if (catalogue.measurements[k].seamly2d == *name) i = static_cast<int>(k);
    if (i < 0) continue;  // a Seamly2D measurement sartor does not take
    const auto& spec = catalogue.measurements[static_cast<std::size_t>(i)];
    double v = 0;
    if (!parse_double(*value, v)) {
      fail(fmt::format("measurement '{}' has the value '{}', which is not a number (formulas are "
                       "not read; enter the number)",
                       *name, *value));
    }
    if (!std::isfinite(v)) fail(fmt::format("measurement '{}' is not finite", *name));
    if (v < 0) fail(fmt::format("measurement '{}' is negative ({})", *name, *value));
    if (auto it = seen.find(spec.name); it != seen.end())
      fail(fmt::format("measurement '{}' is given twice", *name));
    seen[spec.name] = *name;
    if (v == 0) continue;  // Seamly2D's "not measured"
    out[spec.name] = spec.unit == "deg" ? v : v * unit->mm;
  }
  return out;
}

// ---- FreeSewing ------------------------------------------------------------------

std::string measurements_to_freesewing(const Measurements& m, const MeasurementFileOptions& opts,
                                       const Catalogue& catalogue) {
  check_size(m, catalogue);
  ordered_json doc;
  doc["name"] = opts.given_name;
  doc["units"] = "metric";
  if (!opts.notes.empty()) doc["notes"] = opts.notes;
  ordered_json measies = ordered_json::object();
  for (std::size_t i = 0; i < catalogue.size(); ++i) {
    const auto& spec = catalogue.measurements[i];
    const double v = m.values[i];
    if (spec.freesewing.empty() || !std::isfinite(v) || v <= 0) continue;
    if (!freesewing_unit_matches(spec)) continue;
    // A tenth of a millimetre is finer than any tape; FreeSewing rounds further.
    measies[spec.freesewing] = std::round(v * 100) / 100;
  }
  doc["measies"] = std::move(measies);
  return doc.dump(2) + "\n";
}

std::map<std::string, double> parse_freesewing_measurements(const std::string& text,
                                                            const std::string& source_name,
                                                            const Catalogue& catalogue) {
  auto fail = [&](const std::string& what) -> void {
    throw InvalidInputError(source_name + ": " + what);
  };
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    fail(std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) fail("FreeSewing measurements must be a JSON object");
  const json* set = &doc;
  for (const char* key : {"measies", "measurements"}) {
    if (doc.contains(key)) {
      if (!doc[key].is_object()) fail(std::string("\"") + key + "\" must be an object");
      set = &doc[key];
      break;
    }
  }
  std::map<std::string, double> out;
  for (const auto& [name, value] : set->items()) {
    int i = -1;
    for (std::size_t k = 0; k < catalogue.size() && i < 0; ++k)
      if (catalogue.measurements[k].freesewing == name) i = static_cast<int>(k);
    if (i < 0) continue;
    const auto& spec = catalogue.measurements[static_cast<std::size_t>(i)];
    if (!freesewing_unit_matches(spec)) continue;
    if (value.is_null()) continue;
    if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() <= 0) {
      fail(fmt::format("measurement '{}' is {}; expected a positive number of millimetres", name,
                       value.dump()));
    }
    if (out.count(spec.name)) fail(fmt::format("measurement '{}' is given twice", name));
    out[spec.name] = value.get<double>();
  }
  return out;
}

// ---- files --------------------------------------------------------------------------

void write_smis(const std::filesystem::path& path, const Measurements& m,
                const MeasurementFileOptions& opts) {
  detail::write_file_atomically(path, measurements_to_smis(m, opts));
}

void write_vit(const std::filesystem::path& path, const Measurements& m,
               const MeasurementFileOptions& opts) {
  detail::write_file_atomically(path, measurements_to_vit(m, opts));
}

void write_freesewing(const std::filesystem::path& path, const Measurements& m,
                      const MeasurementFileOptions& opts) {
  detail::write_file_atomically(path, measurements_to_freesewing(m, opts));
}

std::map<std::string, double> read_smis(const std::filesystem::path& path) {
  return read_seamly_file(path, "smis", "Seamly2D");
}

std::map<std::string, double> read_vit(const std::filesystem::path& path) {
  return read_seamly_file(path, "vit", "Valentina");
}

std::map<std::string, double> read_freesewing(const std::filesystem::path& path) {
  return parse_freesewing_measurements(read_text(path), path.string());
}

std::map<std::string, double> read_measurement_file(const std::filesystem::path& path) {
  const std::string text = read_text(path);
  const std::string source = path.string();
  std::size_t first = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) first = 3;
  while (first < text.size() && std::isspace(static_cast<unsigned char>(text[first]))) ++first;
  if (first < text.size() && text[first] == '<') return parse_seamly_measurements(text, source);
  if (first < text.size() && text[first] == '{') {
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::exception& e) {
      throw InvalidInputError(source + ": not valid JSON: " + e.what());
    }
    // sartor's own documents hold {"value", "unit"} objects; FreeSewing's hold numbers.
    if (doc.is_object() && doc.contains("measurements") && doc["measurements"].is_object() &&
        !doc["measurements"].empty() && doc["measurements"].begin()->is_object())
      return measurement_values_from_json(doc, source);
    return parse_freesewing_measurements(text, source);
  }
  throw InvalidInputError(source +
                          ": not a measurement file (expected Seamly2D .smis or Valentina .vit "
                          "XML, sartor measurement JSON or FreeSewing JSON)");
}

}  // namespace sartor::modeling
