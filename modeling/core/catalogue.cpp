#include "modeling/core/catalogue.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "modeling/core/errors.h"
#include "modeling/core/resources.h"

namespace sartor::modeling {

std::string MeasurementSpec::flag() const {
  std::string f = "--" + name;
  std::replace(f.begin() + 2, f.end(), '_', '-');
  return f;
}

int Catalogue::find(const std::string& name) const {
  for (std::size_t i = 0; i < measurements.size(); ++i)
    if (measurements[i].name == name) return int(i);
  return -1;
}

int Catalogue::index(const std::string& name) const {
  int i = find(name);
  if (i < 0) throw InvalidInputError("unknown measurement '" + name + "' (see `sartor catalogue`)");
  return i;
}

int Catalogue::find_alias(const std::string& alias) const {
  if (alias.empty()) return -1;  // "" is every missing alias, not a name
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    const auto& m = measurements[i];
    if (alias == m.ansur || alias == m.seamly2d || alias == m.freesewing) return int(i);
  }
  return -1;
}

std::string to_string(MeasurementKind kind) {
  switch (kind) {
    case MeasurementKind::height: return "height";
    case MeasurementKind::girth: return "girth";
    case MeasurementKind::breadth: return "breadth";
    case MeasurementKind::depth: return "depth";
    case MeasurementKind::length: return "length";
    case MeasurementKind::angle: return "angle";
  }
  return "?";
}

namespace {
MeasurementKind parse_kind(const std::string& s) {
  for (auto k : {MeasurementKind::height, MeasurementKind::girth, MeasurementKind::breadth,
                 MeasurementKind::depth, MeasurementKind::length, MeasurementKind::angle})
    if (to_string(k) == s) return k;
  throw InvalidInputError("catalogue: unknown measurement kind '" + s + "'");
}
std::string opt_string(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}
}  // namespace

Catalogue parse_catalogue(const std::string& json_text) {
  Catalogue c;
  try {
    auto j = nlohmann::json::parse(json_text);
    c.version = j.at("version").get<int>();
    for (const auto& jm : j.at("measurements")) {
      MeasurementSpec m;
      m.name = jm.at("name").get<std::string>();
      m.kind = parse_kind(jm.at("kind").get<std::string>());
      m.unit = jm.at("unit").get<std::string>();
      m.definition = jm.at("definition").get<std::string>();
      m.ansur = opt_string(jm, "ansur");
      m.ansur_counterpart = jm.value("ansur_counterpart", false);
      m.seamly2d = opt_string(jm, "seamly2d");
      m.freesewing = opt_string(jm, "freesewing");
      m.wcy_table2 = jm.value("wcy_table2", false);
      m.iso_allowance = jm.contains("iso_allowance") && jm["iso_allowance"].is_number()
                            ? jm["iso_allowance"].get<double>() : 0.0;
      if (c.find(m.name) >= 0) throw InvalidInputError("catalogue: duplicate name " + m.name);
      c.measurements.push_back(std::move(m));
    }
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(std::string("catalogue JSON: ") + e.what());
  }
  return c;
}

const Catalogue& builtin_catalogue() {
  static const Catalogue c = parse_catalogue(std::string(resource("schema/measurements.json")));
  return c;
}

}  // namespace sartor::modeling
