#include "modeling/core/topology.h"

#include <nlohmann/json.hpp>

#include "modeling/core/errors.h"
#include "modeling/core/resources.h"

namespace sartor::modeling {

int Topology::section(const std::string& name) const {
  for (std::size_t i = 0; i < sections.size(); ++i)
    if (sections[i].name == name) return int(i);
  throw InvalidInputError("topology " + this->name + ": no section named '" + name + "'");
}

int Topology::part(const std::string& name) const {
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (parts[i].name == name) return int(i);
  throw InvalidInputError("topology " + this->name + ": no part named '" + name + "'");
}

int Topology::parameter_count() const {
  // Per section: centre (3), normal (3), reference direction (3), radii, tension.
  int n = 0;
  for (const auto& s : sections) n += 9 + parts[s.part].key_points + 1;
  return n;
}

Topology parse_topology(const std::string& json_text) {
  Topology t;
  try {
    auto j = nlohmann::json::parse(json_text);
    t.name = j.at("name").get<std::string>();
    t.version = j.at("version").get<int>();
    t.armhole_lower = j.at("armhole").at("lower_section").get<std::string>();
    t.armhole_upper = j.at("armhole").at("upper_section").get<std::string>();
    t.armhole_half_width = j.at("armhole").at("half_width_columns").get<int>();
    t.crotch_seam_samples = j.at("crotch").at("seam_samples").get<int>();
    for (const auto& jp : j.at("parts")) {
      PartSpec p;
      p.name = jp.at("name").get<std::string>();
      p.parent = jp.at("parent").get<std::string>();
      p.attach = jp.at("attach").get<std::string>();
      p.key_points = jp.at("key_points").get<int>();
      p.ring_samples = jp.at("ring_samples").get<int>();
      p.cap = jp.at("cap").get<bool>();
      p.first_section = int(t.sections.size());
      for (const auto& js : jp.at("sections")) {
        SectionSpec s;
        s.name = js.at("name").get<std::string>();
        s.category = js.at("category").get<std::string>();
        s.assistants_after = js.at("assistants_after").get<int>();
        s.description = js.value("description", "");
        s.part = int(t.parts.size());
        t.sections.push_back(s);
      }
      p.section_count = int(t.sections.size()) - p.first_section;
      if (p.key_points < 4 || p.ring_samples < p.key_points || p.section_count < 1)
        throw InvalidInputError("part " + p.name + ": needs >= 4 key points, ring_samples >= "
                                "key_points and at least one section");
      t.parts.push_back(p);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(std::string("topology JSON: ") + e.what());
  }
  return t;
}

const Topology& builtin_topology() {
  static const Topology t = parse_topology(std::string(resource("schema/topology.json")));
  return t;
}

}  // namespace sartor::modeling
