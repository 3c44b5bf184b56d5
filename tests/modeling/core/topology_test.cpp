#include "modeling/core/topology.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "modeling/body/template_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/core/feature_model.h"

namespace sartor::modeling {
namespace {

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

TEST(Topology, builtin_has_the_wang_qin_guan_section_categories) {
  const Topology& t = builtin_topology();
  EXPECT_GE(t.sections.size(), 41u) << "Wang-Qin-Guan: 5 + 11 + 25 sections";
  std::map<std::string, int> count;
  for (const auto& s : t.sections) ++count[s.category];
  EXPECT_GE(count["joint"], 5);
  EXPECT_GE(count["primary"], 11);
  EXPECT_GE(count["anthropometric"], 25);
  EXPECT_EQ(count.size(), 3u) << "a category other than joint / primary / anthropometric";
  EXPECT_GT(t.version, 0);
  EXPECT_FALSE(t.name.empty());
}

TEST(Topology, key_points_per_part) {
  const Topology& t = builtin_topology();
  // 12 index-chosen points of the torso ring (and the neck's); 4 extreme points at
  // least on limbs, here 8.
  for (const auto& p : t.parts) {
    if (p.name == "torso" || p.name == "neck") {
      EXPECT_GE(p.key_points, 12) << p.name;
    } else if (starts_with(p.name, "arm_") || starts_with(p.name, "leg_") ||
               starts_with(p.name, "hand_") || starts_with(p.name, "foot_")) {
      EXPECT_GE(p.key_points, 8) << p.name;
    }
    EXPECT_GE(p.ring_samples, p.key_points) << p.name;
  }
  for (const char* name : {"torso", "neck", "head", "arm_left", "arm_right", "leg_left",
                           "leg_right", "hand_left", "hand_right", "foot_left", "foot_right"})
    EXPECT_NO_THROW(t.part(name)) << name;
}

TEST(Topology, parts_own_contiguous_uniquely_named_sections) {
  const Topology& t = builtin_topology();
  std::set<std::string> names;
  for (const auto& s : t.sections)
    EXPECT_TRUE(names.insert(s.name).second) << "duplicate " << s.name;
  int next = 0;
  for (int p = 0; p < int(t.parts.size()); ++p) {
    const auto& part = t.parts[p];
    EXPECT_EQ(part.first_section, next) << part.name;
    EXPECT_GE(part.section_count, 1) << part.name;
    for (int i = 0; i < part.section_count; ++i)
      EXPECT_EQ(t.sections[part.first_section + i].part, p);
    next += part.section_count;
    if (p == 0) {
      EXPECT_TRUE(part.parent.empty());
    } else {
      EXPECT_LT(t.part(part.parent), p) << part.name << ": parents come first";
    }
  }
  EXPECT_EQ(next, int(t.sections.size()));
  for (int i = 0; i < int(t.sections.size()); ++i) EXPECT_EQ(t.section(t.sections[i].name), i);
  EXPECT_THROW(t.section("no_such_section"), InvalidInputError);
  EXPECT_THROW(t.part("tail"), InvalidInputError);
  // The armhole and crotch references name real torso sections.
  EXPECT_EQ(t.sections[t.section(t.armhole_lower)].part, 0);
  EXPECT_EQ(t.sections[t.section(t.armhole_upper)].part, 0);
}

TEST(Topology, parameter_count_matches_the_feature_vector) {
  const Topology& t = builtin_topology();
  int expected = 0;
  for (const auto& s : t.sections) expected += 3 + 3 + 3 + t.parts[s.part].key_points + 1;
  EXPECT_EQ(t.parameter_count(), expected);
  EXPECT_EQ(empty_model(t).to_vector().size(), t.parameter_count());
}

TEST(Topology, parse_rejects_malformed_json) {
  EXPECT_THROW(parse_topology("{"), InvalidInputError);
  EXPECT_THROW(parse_topology("{\"name\": \"x\"}"), InvalidInputError);
  EXPECT_THROW(parse_topology("[]"), InvalidInputError);
}

TEST(BodyTemplate, builds_one_closed_oriented_genus_zero_surface) {
  const Topology& t = builtin_topology();
  const BodyTemplate tmpl(t);  // asserts OpenMesh accepts every face
  const int V = tmpl.vertex_count();
  const Faces& F = tmpl.faces();
  ASSERT_GT(V, 0);
  ASSERT_GT(F.rows(), 0);
  EXPECT_EQ(&BodyTemplate::builtin(), &BodyTemplate::builtin()) << "built once";
  EXPECT_EQ(BodyTemplate::builtin().vertex_count(), V);
  EXPECT_EQ(BodyTemplate::builtin().faces(), F);

  // Every vertex exists and is referenced by a face; no face repeats a vertex.
  std::vector<int> uses(V, 0);
  for (int f = 0; f < F.rows(); ++f) {
    for (int j = 0; j < 3; ++j) {
      ASSERT_GE(F(f, j), 0);
      ASSERT_LT(F(f, j), V);
      ++uses[F(f, j)];
    }
    EXPECT_TRUE(F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2)) << "face " << f;
  }
  for (int v = 0; v < V; ++v) EXPECT_GT(uses[v], 0) << "vertex " << v << " is in no face";

  // Each directed edge once, and its reverse once: closed and consistently
  // oriented; then V - E + F = 2.
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < F.rows(); ++f)
    for (int j = 0; j < 3; ++j) ++directed[{F(f, j), F(f, (j + 1) % 3)}];
  int bad = 0;
  for (const auto& [e, n] : directed) {
    auto rev = directed.find({e.second, e.first});
    if (n != 1 || rev == directed.end() || rev->second != 1) ++bad;
  }
  EXPECT_EQ(bad, 0) << "edges not used exactly once in each direction";
  const long E = long(directed.size()) / 2;
  EXPECT_EQ(V - E + F.rows(), 2);

  // The OpenMesh copy has the same connectivity.
  EXPECT_EQ(int(tmpl.openmesh().n_vertices()), V);
  EXPECT_EQ(int(tmpl.openmesh().n_faces()), int(F.rows()));

  // Every part has its rings; capped parts a pole; every section a ring.
  for (int p = 0; p < int(t.parts.size()); ++p) {
    EXPECT_FALSE(tmpl.parts()[p].rings.empty()) << t.parts[p].name;
    EXPECT_EQ(tmpl.parts()[p].pole >= 0, t.parts[p].cap) << t.parts[p].name;
  }
  for (int s = 0; s < int(t.sections.size()); ++s) EXPECT_GE(tmpl.ring_of(s), 0);
}

}  // namespace
}  // namespace sartor::modeling
