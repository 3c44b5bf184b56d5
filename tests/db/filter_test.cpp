#include "db/filter.h"

#include <gtest/gtest.h>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::db {
namespace {

std::string sql_of(const std::string& text, std::vector<double>* params = nullptr) {
  std::vector<double> p;
  const std::string s = parse_where(text).to_sql([](const std::string& n) { return "[" + n + "]"; }, p);
  if (params) *params = p;
  return s;
}

TEST(Where, compiles_to_sql_with_bound_numbers) {
  std::vector<double> p;
  EXPECT_EQ(sql_of("waist_girth > 800 and stature < 1700", &p), "(([waist_girth] > ?) AND ([stature] < ?))");
  EXPECT_EQ(p, (std::vector<double>{800, 1700}));
  EXPECT_EQ(sql_of("not hip_girth <= 1e3 OR (age >= -2.5 AND bust_girth == waist_girth)", &p),
            "((NOT ([hip_girth] <= ?)) OR (([age] >= ?) AND ([bust_girth] = [waist_girth])))");
  EXPECT_EQ(p, (std::vector<double>{1000, -2.5}));
  EXPECT_EQ(sql_of("stature != 1600"), "([stature] <> ?)");
  EXPECT_EQ(sql_of(""), "1");
  // and binds tighter than or
  EXPECT_EQ(sql_of("stature > 1 or stature > 2 and stature > 3"),
            "(([stature] > ?) OR (([stature] > ?) AND ([stature] > ?)))");
  const WhereClause w = parse_where("waist_girth > 1 and age < 3 and stature > waist_girth");
  EXPECT_EQ(w.names(), (std::vector<std::string>{"waist_girth", "stature"}));
}

TEST(Where, refuses_unknown_tokens_naming_them) {
  struct Case {
    const char* text;
    const char* part;
  };
  for (const Case& c : std::vector<Case>{
           {"waist > 800", "'waist'"},
           {"stature < 1700; DROP TABLE subjects", "';'"},
           {"stature < 1700 -- comment", "'-'"},
           {"stature < '1700'", "'''"},
           {"stature < 1700 and", "missing operand"},
           {"(stature < 1700", "missing ')'"},
           {"stature 1700", "expected a comparison"},
           {"stature < 17x", "'17x'"},
           {"stature < 1700 )", "unexpected ')'"},
           {"sqlite_master > 1", "'sqlite_master'"},
           {"stature + 1 > 2", "'+'"},
           {"stature ! 2", "'!'"},
       }) {
    EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { parse_where(c.text); }, {"--where", c.part})) << c.text;
  }
}

TEST(AgeRange, parses_min_max_and_open_ends) {
  BodyFilter f;
  parse_age_range("20:40", f);
  EXPECT_EQ(f.age_min.value_or(-1), 20);
  EXPECT_EQ(f.age_max.value_or(-1), 40);
  parse_age_range(":30", f);
  EXPECT_FALSE(f.age_min);
  EXPECT_EQ(f.age_max.value_or(-1), 30);
  for (const char* bad : {"20", "a:40", "40:20", "-1:3"})
    EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { parse_age_range(bad, f); }, {"--age", bad})) << bad;
}

}  // namespace
}  // namespace sartor::db
