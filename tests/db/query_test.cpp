#include "db/query.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/errors.h"
#include "tests/db/db_fixtures.h"
#include "tests/helpers.h"

namespace sartor::db {
namespace {

using namespace test_fixtures;
namespace fs = std::filesystem;

struct Person {
  std::int64_t id = 0;
  std::string ext, sex;
  double age = 0, bust = 0, hip = 0, waist = 0, stature = 0;
};

// 80 bodies with known random values, in a database file shared by the suite.
class Query : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    people_ = new std::vector<Person>;
    auto db = open_store(*dir_ / "q.sartor", {.create = true});
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0, 1);
    for (int i = 0; i < 80; ++i) {
      Person p;
      p.ext = "q-" + std::to_string(i);
      p.sex = i % 3 == 0 ? "male" : "female";
      p.age = 18 + i % 40;
      p.bust = std::round(920 + 60 * g(rng));
      p.hip = std::round(1000 + 70 * g(rng));
      p.waist = std::round(780 + 80 * g(rng));
      p.stature = std::round(1650 + 70 * g(rng));
      p.id = add_body(db, body_with(p.ext, p.sex, p.age,
                                    {{"bust_girth", p.bust}, {"hip_girth", p.hip}, {"waist_girth", p.waist},
                                     {"stature", p.stature}}));
      people_->push_back(p);
    }
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete people_;
  }
  static Database open() { return open_store(*dir_ / "q.sartor", {.read_only = true}); }
  static std::vector<Person> select(const std::function<bool(const Person&)>& keep) {
    std::vector<Person> out;
    for (const auto& p : *people_)
      if (keep(p)) out.push_back(p);
    return out;
  }
  static fs::path* dir_;
  static std::vector<Person>* people_;
};
fs::path* Query::dir_ = nullptr;
std::vector<Person>* Query::people_ = nullptr;

// Percentile by the textbook definition: position (n-1)p between sorted values.
double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double pos = (double(v.size()) - 1) * p / 100;
  const std::size_t i = std::size_t(pos);
  if (i + 1 >= v.size()) return v.back();
  return v[i] * (1 - (pos - double(i))) + v[i + 1] * (pos - double(i));
}

TEST_F(Query, stats_match_values_computed_here) {
  auto db = open();
  const auto women = select([](const Person& p) { return p.sex == "female" && p.waist > 760; });
  const auto s = stats(db, {"bust_girth"}, {.sex = "female", .where = "waist_girth > 760"}, {5, 50, 95});
  ASSERT_EQ(s.size(), 1u);
  ASSERT_EQ(s[0].n, women.size());
  std::vector<double> v;
  for (const auto& p : women) v.push_back(p.bust);
  double mean = 0;
  for (double x : v) mean += x / double(v.size());
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean) / double(v.size() - 1);
  EXPECT_NEAR(s[0].mean, mean, 1e-9);
  EXPECT_NEAR(s[0].sd, std::sqrt(var), 1e-9);
  EXPECT_EQ(s[0].min, *std::min_element(v.begin(), v.end()));
  EXPECT_EQ(s[0].max, *std::max_element(v.begin(), v.end()));
  ASSERT_EQ(s[0].percentiles.size(), 3u);
  for (const auto& [p, value] : s[0].percentiles) EXPECT_NEAR(value, percentile(v, p), 1e-9) << p;
  // An age range.
  const auto mid = select([](const Person& p) { return p.age >= 30 && p.age <= 40; });
  EXPECT_EQ(stats(db, {"stature"}, {.age_min = 30, .age_max = 40})[0].n, mid.size());
  EXPECT_THROW(stats(db, {"no_such"}, {}), InvalidInputError);
  EXPECT_THROW(stats(db, {"stature"}, {}, {101}), InvalidInputError);
}

TEST_F(Query, histogram_and_crosstab_count_every_body_once) {
  auto db = open();
  const Histogram h = histogram(db, "hip_girth", 25, {});
  ASSERT_EQ(h.n, people_->size());
  std::map<long, std::size_t> want;
  for (const auto& p : *people_) ++want[long(std::floor(p.hip / 25))];
  ASSERT_EQ(h.lo.size(), h.counts.size());
  for (std::size_t i = 0; i < h.lo.size(); ++i) {
    const long key = long(std::lround(h.lo[i] / 25));
    EXPECT_EQ(h.counts[i], want.count(key) ? want[key] : 0) << h.lo[i];
  }
  EXPECT_EQ(h.lo.front(), 25 * double(want.begin()->first));
  EXPECT_THROW(histogram(db, "hip_girth", 0, {}), InvalidInputError);

  const Crosstab c = crosstab(db, "bust_girth", "hip_girth", 40, 50, {.sex = "male"});
  const auto men = select([](const Person& p) { return p.sex == "male"; });
  EXPECT_EQ(c.n, men.size());
  EXPECT_EQ(std::size_t(c.counts.sum()), men.size());
  for (const auto& p : men) {
    const auto a = std::find(c.a_lo.begin(), c.a_lo.end(), 40 * std::floor(p.bust / 40)) - c.a_lo.begin();
    const auto b = std::find(c.b_lo.begin(), c.b_lo.end(), 50 * std::floor(p.hip / 50)) - c.b_lo.begin();
    ASSERT_LT(std::size_t(a), c.a_lo.size());
    ASSERT_LT(std::size_t(b), c.b_lo.size());
    EXPECT_GE(c.counts(a, b), 1);
  }
}

TEST_F(Query, size_chart_counts_sizes_and_covers_with_the_fewest) {
  auto db = open();
  const SizeChart chart = size_chart(db, {.primary = "bust_girth", .primary_interval = 40, .secondary = "hip_girth",
                                          .secondary_interval = 40, .cover = 0.6},
                                     {.sex = "female"});
  const auto women = select([](const Person& p) { return p.sex == "female"; });
  EXPECT_EQ(chart.n, women.size());
  std::map<std::pair<long, long>, std::size_t> want;
  for (const auto& p : women) ++want[{std::lround(p.bust / 40), std::lround(p.hip / 40)}];
  ASSERT_EQ(chart.sizes.size(), want.size());
  std::vector<std::size_t> counts;
  for (const auto& s : chart.sizes) {
    EXPECT_EQ(s.count, (want[{std::lround(s.primary_centre / 40), std::lround(s.secondary_centre / 40)}]));
    EXPECT_EQ(s.members.size(), s.count);
    counts.push_back(s.count);
  }
  // The fewest sizes reaching 60%: the largest first.
  std::sort(counts.rbegin(), counts.rend());
  std::size_t k = 0, covered = 0;
  while (double(covered) < 0.6 * double(women.size())) covered += counts[k++];
  EXPECT_EQ(chart.cover_sizes, k);
  EXPECT_NEAR(chart.covered_share, double(covered) / double(women.size()), 1e-12);
  // Every member has the same model here, so the representative is that model.
  const auto& big = *std::max_element(chart.sizes.begin(), chart.sizes.end(),
                                      [](const Size& a, const Size& b) { return a.count < b.count; });
  const modeling::FeatureModel rep = representative_model(db, big);
  EXPECT_LT((rep.to_vector() - base_body().model.to_vector()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(size_chart(db, {.cover = 1.5}), InvalidInputError);
  EXPECT_THROW(size_chart_preset("kids"), InvalidInputError);
  EXPECT_EQ(size_chart_preset("mens-jacket").second, "male");
}

TEST_F(Query, nearest_uses_standardised_distances) {
  auto db = open();
  const auto r = nearest(db, {{"bust_girth", 920}, {"waist_girth", 740}}, 5, {});
  ASSERT_EQ(r.neighbours.size(), 5u);
  auto sd = [&](auto get) {
    double m = 0;
    for (const auto& p : *people_) m += get(p) / double(people_->size());
    double v = 0;
    for (const auto& p : *people_) v += (get(p) - m) * (get(p) - m) / double(people_->size() - 1);
    return std::sqrt(v);
  };
  const double sb = sd([](const Person& p) { return p.bust; }), sw = sd([](const Person& p) { return p.waist; });
  std::vector<std::pair<double, std::string>> d;
  for (const auto& p : *people_)
    d.emplace_back(std::hypot((p.bust - 920) / sb, (p.waist - 740) / sw), p.ext);
  std::sort(d.begin(), d.end());
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(r.neighbours[i].external_id, d[i].second) << i;
    EXPECT_NEAR(r.neighbours[i].distance, d[i].first, 1e-9);
  }
  EXPECT_THROW(nearest(db, {}, 5, {}), InvalidInputError);
  EXPECT_THROW(nearest(db, {{"stature", 1700}}, 0, {}), InvalidInputError);
}

TEST_F(Query, sql_reads_but_never_writes) {
  auto db = open();
  const SqlResult r = run_readonly_sql(db, "SELECT count(*) AS n, max(stature) FROM measurements_wide WHERE sex = 'male'");
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_EQ(r.columns[0], "n");
  EXPECT_EQ(r.rows[0][0].get<std::int64_t>(), std::int64_t(select([](const Person& p) { return p.sex == "male"; }).size()));
  for (const char* bad : {"DELETE FROM subjects", "INSERT INTO subjects(external_id, sex) VALUES ('x', 'male')",
                          "UPDATE measurements SET value = 0", "DROP TABLE subjects", "CREATE TABLE t(x)",
                          "ATTACH DATABASE 'other.db' AS o", "PRAGMA writable_schema = 1",
                          "SELECT load_extension('evil')", "BEGIN", "SELECT 1; DELETE FROM subjects",
                          "VACUUM INTO 'copy.db'"}) {
    EXPECT_THROW(run_readonly_sql(db, bad), InvalidInputError) << bad;
  }
  Statement n = db.prepare("SELECT count(*) FROM subjects");
  n.step();
  EXPECT_EQ(n.column_int64(0), std::int64_t(people_->size()));
  // A writable connection is refused outright.
  auto rw = open_store(*dir_ / "q.sartor");
  EXPECT_THROW(run_readonly_sql(rw, "SELECT 1"), InvalidInputError);
}

}  // namespace
}  // namespace sartor::db
