#include "modeling/io/model_io.h"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"

namespace sartor::modeling {
namespace {

using ordered_json = nlohmann::ordered_json;
using json = nlohmann::json;

constexpr const char* kFormat = "sartor-feature-model";

ordered_json vec3_json(const Vec3& v) { return ordered_json::array({v.x(), v.y(), v.z()}); }

// Everything that can go wrong in one file is reported as "<source>: <what>", so
// every check below throws through this.
struct Reader {
  const std::string& source;

  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInputError(source + ": " + what);
  }

  double number(const json& j, const std::string& where) const {
    if (!j.is_number()) {
      fail(fmt::format("{} is {}, expected a number{}", where, j.is_null() ? "null" : j.dump(),
                       j.is_null() ? " (a non-finite value was written as null?)" : ""));
    }
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where + " is not finite");
    return v;
  }

  Vec3 vec3(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 3) fail(where + " must be an array of 3 numbers");
    return Vec3(number(j[0], where + "[0]"), number(j[1], where + "[1]"),
                number(j[2], where + "[2]"));
  }
};

Section read_section(const Reader& rd, const json& js, const std::string& name, int key_points,
                     const Topology& topology) {
  const std::string where = "section '" + name + "'";
  if (!js.is_object()) rd.fail(where + " must be an object");
  static const std::set<std::string> kFields{"centre", "normal", "reference", "radii", "tension"};
  for (const auto& [key, value] : js.items()) {
    (void)value;
    if (!kFields.count(key)) {
      rd.fail(fmt::format("{} has an unknown field '{}' (fields: centre, normal, reference, "
                          "radii, tension)",
                          where, key));
    }
  }
  for (const auto& field : kFields)
    if (!js.contains(field)) rd.fail(where + " has no '" + field + "'");

  const json& jr = js["radii"];
  if (!jr.is_array()) rd.fail(where + ": radii must be an array of numbers");
  if (static_cast<int>(jr.size()) != key_points) {
    rd.fail(fmt::format("{} has {} radii; topology {} v{} needs {}", where, jr.size(),
                        topology.name, topology.version, key_points));
  }
  Section s;
  s.centre = rd.vec3(js["centre"], where + ": centre");
  s.normal = rd.vec3(js["normal"], where + ": normal");
  s.reference = rd.vec3(js["reference"], where + ": reference");
  s.radii.resize(key_points);
  for (int k = 0; k < key_points; ++k)
    s.radii[k] = rd.number(jr[static_cast<std::size_t>(k)], fmt::format("{}: radii[{}]", where, k));
  s.tension = rd.number(js["tension"], where + ": tension");
  return s;
}

}  // namespace

std::string model_to_json(const FeatureModel& model, const Topology& topology) {
  if (model.topology_version != topology.version) {
    throw InvalidInputError(fmt::format("feature model has topology version {}; topology {} is v{}",
                                        model.topology_version, topology.name, topology.version));
  }
  validate_model(topology, model);
  for (const auto& [name, p] : model.landmarks)
    if (!p.allFinite()) throw InvalidInputError("feature model landmark '" + name + "' is not finite");

  ordered_json doc;
  doc["format"] = kFormat;
  doc["topology"] = {{"name", topology.name}, {"version", topology.version}};
  ordered_json sections = ordered_json::object();
  for (std::size_t k = 0; k < topology.sections.size(); ++k) {
    const Section& s = model.sections[k];
    ordered_json js;
    js["centre"] = vec3_json(s.centre);
    js["normal"] = vec3_json(s.normal);
    js["reference"] = vec3_json(s.reference);
    js["radii"] = ordered_json::array();
    for (Eigen::Index i = 0; i < s.radii.size(); ++i) js["radii"].push_back(s.radii[i]);
    js["tension"] = s.tension;
    sections[topology.sections[k].name] = std::move(js);
  }
  doc["sections"] = std::move(sections);
  ordered_json landmarks = ordered_json::object();
  for (const auto& [name, p] : model.landmarks) landmarks[name] = vec3_json(p);
  doc["landmarks"] = std::move(landmarks);
  return doc.dump(1) + "\n";
}

FeatureModel model_from_json(const std::string& text, const std::string& source_name,
                             const Topology& topology) {
  const Reader rd{source_name};
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    rd.fail(std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) rd.fail("a feature model must be a JSON object");
  if (doc.contains("format") && doc["format"] != kFormat) {
    rd.fail(fmt::format("format is {}, expected \"{}\"", doc["format"].dump(), kFormat));
  }

  // The topology first: a model of another topology is not a malformed file but
  // a file this sartor cannot read, and the message should say so.
  if (!doc.contains("topology") || !doc["topology"].is_object())
    rd.fail("no \"topology\" object (is this a sartor feature model?)");
  const json& jt = doc["topology"];
  if (!jt.contains("name") || !jt["name"].is_string() || !jt.contains("version") ||
      !jt["version"].is_number_integer())
    rd.fail("\"topology\" needs a string \"name\" and an integer \"version\"");
  const auto file_name = jt["name"].get<std::string>();
  const auto file_version = jt["version"].get<long long>();
  if (file_name != topology.name || file_version != topology.version) {
    rd.fail(fmt::format("feature model of topology '{}' version {}; this sartor reads topology "
                        "'{}' version {}",
                        file_name, file_version, topology.name, topology.version));
  }

  if (!doc.contains("sections") || !doc["sections"].is_object())
    rd.fail("no \"sections\" object");
  const json& jsecs = doc["sections"];
  for (const auto& [name, value] : jsecs.items()) {
    (void)value;
    bool known = false;
    for (const auto& spec : topology.sections) known = known || spec.name == name;
    if (!known) {
      rd.fail(fmt::format("unknown section '{}' (topology {} v{} has no such section)", name,
                          topology.name, topology.version));
    }
  }
  for (const auto& spec : topology.sections)
    if (!jsecs.contains(spec.name)) rd.fail("section '" + spec.name + "' is missing");

  FeatureModel model;
  model.topology_version = topology.version;
  model.sections.reserve(topology.sections.size());
  for (const auto& spec : topology.sections) {
    model.sections.push_back(read_section(rd, jsecs[spec.name], spec.name,
                                          topology.parts[spec.part].key_points, topology));
  }

  if (doc.contains("landmarks")) {
    if (!doc["landmarks"].is_object()) rd.fail("\"landmarks\" must be an object");
    for (const auto& [name, value] : doc["landmarks"].items())
      model.landmarks[name] = rd.vec3(value, "landmark '" + name + "'");
  }

  try {
    validate_model(topology, model);
  } catch (const InvalidInputError& e) {
    rd.fail(e.what());
  }
  return model;
}

void write_model(const std::filesystem::path& path, const FeatureModel& model,
                 const Topology& topology) {
  detail::write_file_atomically(path, model_to_json(model, topology));
}

FeatureModel read_model(const std::filesystem::path& path, const Topology& topology) {
  if (!std::filesystem::exists(path)) throw IoError(path.string() + ": no such file");
  if (std::filesystem::is_directory(path)) throw IoError(path.string() + ": is a folder, not a model file");
  return model_from_json(detail::read_file(path), path.string(), topology);
}

}  // namespace sartor::modeling
