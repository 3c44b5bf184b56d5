#include "modeling/core/catalogue.h"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

// The measurements the catalogue must hold (the issue's list).
const std::vector<std::string> kRequired = {"stature",
                                            "cervicale_height",
                                            "acromion_height",
                                            "axilla_height",
                                            "bust_height",
                                            "waist_height",
                                            "omphalion_height",
                                            "hip_height",
                                            "crotch_height",
                                            "knee_height",
                                            "ankle_height",
                                            "head_girth",
                                            "neck_girth",
                                            "neck_base_girth",
                                            "chest_girth",
                                            "bust_girth",
                                            "underbust_girth",
                                            "waist_girth",
                                            "omphalion_waist_girth",
                                            "hip_girth",
                                            "thigh_girth",
                                            "mid_thigh_girth",
                                            "knee_girth",
                                            "calf_girth",
                                            "ankle_girth",
                                            "upper_arm_girth",
                                            "elbow_girth",
                                            "forearm_girth",
                                            "wrist_girth",
                                            "armscye_girth",
                                            "shoulder_breadth",
                                            "bust_breadth",
                                            "bust_depth",
                                            "waist_breadth",
                                            "waist_depth",
                                            "hip_breadth",
                                            "hip_depth",
                                            "shoulder_length",
                                            "back_neck_to_waist",
                                            "front_neck_to_waist",
                                            "across_back",
                                            "across_front",
                                            "arm_length",
                                            "upper_arm_length",
                                            "lower_arm_length",
                                            "inside_leg",
                                            "outside_leg",
                                            "crotch_length",
                                            "vertical_trunk_girth",
                                            "body_attitude_deg"};

// Lower-case words of [a-z0-9] joined by `sep`, starting with a letter:
// "bust_girth" for '_', "bust-girth" for '-'.
bool is_words(const std::string& s, char sep) {
  if (s.empty() || s[0] < 'a' || s[0] > 'z' || s.back() == sep) return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == sep) {
      if (s[i - 1] == sep) return false;
    } else if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'))) {
      return false;
    }
  }
  return true;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

TEST(Catalogue, holds_every_required_measurement) {
  const Catalogue& c = builtin_catalogue();
  EXPECT_GT(c.version, 0);
  EXPECT_GE(c.size(), kRequired.size());
  for (const auto& name : kRequired) {
    EXPECT_GE(c.find(name), 0) << "missing from schema/measurements.json: " << name;
    if (c.find(name) >= 0) {
      EXPECT_EQ(c.measurements[c.index(name)].name, name);
    }
  }
}

TEST(Catalogue, names_are_unique_snake_case) {
  const Catalogue& c = builtin_catalogue();
  std::set<std::string> names;
  for (const auto& m : c.measurements) {
    EXPECT_TRUE(names.insert(m.name).second) << "duplicate " << m.name;
    EXPECT_TRUE(is_words(m.name, '_')) << m.name;
    EXPECT_FALSE(m.definition.empty()) << m.name;
  }
}

TEST(Catalogue, units_and_kinds_agree_with_names) {
  for (const auto& m : builtin_catalogue().measurements) {
    if (m.kind == MeasurementKind::angle) {
      EXPECT_EQ(m.unit, "deg") << m.name;
    } else {
      EXPECT_EQ(m.unit, "mm") << m.name;
    }
    MeasurementKind expected = m.kind;
    if (ends_with(m.name, "_height") || m.name == "stature") expected = MeasurementKind::height;
    if (ends_with(m.name, "_breadth")) expected = MeasurementKind::breadth;
    if (ends_with(m.name, "_depth")) expected = MeasurementKind::depth;
    // vertical_trunk_girth is a surface length over the shoulder and crotch.
    if (ends_with(m.name, "_girth") && m.name != "vertical_trunk_girth")
      expected = MeasurementKind::girth;
    EXPECT_EQ(to_string(m.kind), to_string(expected)) << m.name;
    EXPECT_GE(m.iso_allowance, 0) << m.name;
  }
}

TEST(Catalogue, aliases_are_unique_and_find_their_entry) {
  const Catalogue& c = builtin_catalogue();
  std::map<std::string, std::string> owner;  // alias -> measurement
  for (int i = 0; i < int(c.size()); ++i) {
    const auto& m = c.measurements[i];
    std::set<std::string> own;
    for (const std::string* a : {&m.ansur, &m.seamly2d, &m.freesewing}) {
      if (a->empty()) continue;
      own.insert(*a);
      EXPECT_EQ(c.find_alias(*a), i) << "alias " << *a << " of " << m.name;
    }
    for (const auto& a : own) {
      auto [it, fresh] = owner.emplace(a, m.name);
      EXPECT_TRUE(fresh) << "alias " << a << " used by " << it->second << " and " << m.name;
    }
    if (m.ansur_counterpart) {
      EXPECT_FALSE(m.ansur.empty()) << m.name << ": counterpart without a column";
    }
  }
  EXPECT_EQ(c.find_alias("chestcircumference"), c.find("bust_girth"));
  EXPECT_EQ(c.find_alias("no such alias"), -1);
  EXPECT_EQ(c.find_alias(""), -1) << "an empty alias must not match entries without one";
}

TEST(Catalogue, ansur_aliases_are_real_ansur_columns) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  for (const char* file : {"ansur2_female_train.csv", "ansur2_male_train.csv"}) {
    std::ifstream in(data / "ansur2" / file);
    ASSERT_TRUE(in) << "cannot read " << (data / "ansur2" / file);
    std::string header;
    std::getline(in, header);
    if (!header.empty() && header.back() == '\r') header.pop_back();
    std::set<std::string> columns;
    std::stringstream ss(header);
    for (std::string col; std::getline(ss, col, ',');) columns.insert(col);
    ASSERT_GT(columns.size(), 90u) << file;
    for (const auto& m : builtin_catalogue().measurements)
      if (!m.ansur.empty()) {
        EXPECT_TRUE(columns.count(m.ansur))
            << m.name << ": '" << m.ansur << "' is not a column of " << file;
      }
  }
}

TEST(Catalogue, flags_are_kebab_case_names) {
  const Catalogue& c = builtin_catalogue();
  EXPECT_EQ(c.measurements[c.index("bust_girth")].flag(), "--bust-girth");
  EXPECT_EQ(c.measurements[c.index("stature")].flag(), "--stature");
  EXPECT_EQ(c.measurements[c.index("body_attitude_deg")].flag(), "--body-attitude-deg");
  std::set<std::string> flags;
  for (const auto& m : c.measurements) {
    const std::string f = m.flag();
    EXPECT_TRUE(f.rfind("--", 0) == 0 && is_words(f.substr(2), '-')) << f;
    EXPECT_TRUE(flags.insert(f).second) << "duplicate flag " << f;
    std::string back = f.substr(2);
    for (auto& ch : back)
      if (ch == '-') ch = '_';
    EXPECT_EQ(back, m.name);
  }
}

TEST(Catalogue, index_names_the_unknown_measurement) {
  const Catalogue& c = builtin_catalogue();
  EXPECT_EQ(c.find("bust_grith"), -1);
  try {
    c.index("bust_grith");
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("bust_grith"), std::string::npos) << e.what();
  }
}

TEST(Catalogue, parse_rejects_duplicates_and_unknown_kinds) {
  const std::string entry =
      R"({"name": "x_girth", "kind": "girth", "unit": "mm", "definition": "d"})";
  EXPECT_EQ(parse_catalogue(R"({"version": 1, "measurements": [)" + entry + "]}").size(), 1u);
  EXPECT_THROW(parse_catalogue(R"({"version": 1, "measurements": [)" + entry + "," + entry + "]}"),
               InvalidInputError);
  EXPECT_THROW(
      parse_catalogue(
          R"({"version": 1, "measurements": [{"name": "x", "kind": "volume", "unit": "mm", "definition": "d"}]})"),
      InvalidInputError);
  EXPECT_THROW(parse_catalogue("not json"), InvalidInputError);
}

}  // namespace
}  // namespace sartor::modeling
