// The population report (report/report.h) and `sartor report`: the figures the page
// embeds against the database's own counts, what it says when the surrogate is
// missing, what it refuses, and, when Debian's chromium is installed, that a real
// browser draws its plots and 3D views without a console error.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "db/query.h"
#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/errors.h"
#include "report/report.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using test::quote;
using test::RunResult;
using test::sartor;

json embedded_report_data(const std::string& page) {
  const std::string open = "id=\"sartor-report-data\">";
  const std::size_t a = page.find(open);
  if (a == std::string::npos) return nullptr;
  const std::size_t b = page.find("</script>", a);
  return json::parse(page.substr(a + open.size(), b - a - open.size()));
}

// One small database for the suite: 30 synthesised bodies of both sexes stored
// directly (no scan), a copy without a surrogate, then a female surrogate trained
// on the original.
class Report : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    setup_ = new RunResult(sartor("populate --count 30 --seed 11 --direct --jobs 2 --db " + quote(db())));
    if (setup_->code != 0) return;
    fs::copy_file(db(), bare());
    *setup_ = sartor("train --db " + quote(db()) + " --sex female --folds 0 --jobs 2");
  }
  static void TearDownTestSuite() {
    delete setup_;
    delete dir_;
  }
  static fs::path db() { return *dir_ / "trained.sartor"; }
  static fs::path bare() { return *dir_ / "bare.sartor"; }
  static fs::path dir() { return *dir_; }
  void SetUp() override { ASSERT_EQ(setup_->code, 0) << setup_->err; }

  static fs::path* dir_;
  static RunResult* setup_;
};
fs::path* Report::dir_ = nullptr;
RunResult* Report::setup_ = nullptr;

std::int64_t count_of(db::Database& store, const std::string& sql) {
  const db::SqlResult r = db::run_readonly_sql(store, sql);
  return r.rows.empty() ? 0 : r.rows[0][0].get<std::int64_t>();
}

TEST(ReportParse, charts_are_presets_or_specs_and_bad_ones_are_named) {
  const report::ChartChoice dress = report::parse_chart("womens-dress");
  EXPECT_EQ(dress.options.primary, "bust_girth");
  EXPECT_EQ(dress.options.secondary, "hip_girth");
  EXPECT_EQ(dress.sex, "female");
  const report::ChartChoice spec = report::parse_chart("waist_girth:30,hip_girth:50");
  EXPECT_EQ(spec.options.primary, "waist_girth");
  EXPECT_EQ(spec.options.primary_interval, 30);
  EXPECT_EQ(spec.options.secondary_interval, 50);
  EXPECT_EQ(spec.sex, "");
  EXPECT_TRUE(report::parse_chart("stature:50").options.secondary.empty());
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_chart("gowns"); }, {"'gowns'", "preset"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_chart("bust:40"); },
                                                   {"unknown measurement 'bust'"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_chart("bust_girth:-4"); }, {"'-4'"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_chart("bust_girth:40,bust_girth:40"); },
                                                   {"the same"}));
}

TEST(ReportParse, measure_lists_are_name_equals_mm) {
  const auto m = report::parse_measure_list("bust_girth=920, waist_girth=740,hip_girth=1000.5");
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m.at("hip_girth"), 1000.5);
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_measure_list("bust_girth"); },
                                                   {"'bust_girth' is not NAME=MM"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_measure_list("bust=920"); },
                                                   {"unknown measurement 'bust'"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([] { report::parse_measure_list("bust_girth=9x"); },
                                                   {"'9x' is not a number"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [] { report::parse_measure_list("bust_girth=920,bust_girth=930"); }, {"given twice"}));
}

TEST_F(Report, embedded_figures_match_the_database) {
  db::Database store = db::open_store(db(), {.read_only = true});
  const report::Report r = report::build_report(store, "trained.sartor");
  const json& d = r.data;

  // Counts by sex and age band, against SQL of the subjects table.
  const json& pop = d["population"];
  EXPECT_EQ(pop["bodies"].get<std::int64_t>(), count_of(store, "SELECT COUNT(*) FROM subjects"));
  for (const char* sex : {"female", "male"}) {
    const std::int64_t n = count_of(store, fmt::format("SELECT COUNT(*) FROM subjects WHERE sex = '{}'", sex));
    EXPECT_GT(n, 0) << sex;
    EXPECT_EQ(pop["by_sex"][sex].get<std::int64_t>(), n) << sex;
    std::int64_t in_bands = 0;
    for (const auto& [band, c] : pop["by_sex_and_age"][sex].items()) in_bands += c.get<std::int64_t>();
    EXPECT_EQ(in_bands, n) << sex;
    const std::int64_t thirties = count_of(
        store, fmt::format("SELECT COUNT(*) FROM subjects WHERE sex = '{}' AND age >= 30 AND age < 40", sex));
    EXPECT_EQ(pop["by_sex_and_age"][sex]["30-39"].get<std::int64_t>(), thirties) << sex;
  }

  // Histograms: every body of each sex in some bin; the median is the sample's.
  ASSERT_EQ(d["histograms"].size(), 4u);
  for (const auto& h : d["histograms"]) {
    for (const auto& s : h["sexes"]) {
      const std::size_t total = std::accumulate(s["counts"].begin(), s["counts"].end(), std::size_t{0},
                                                [](std::size_t a, const json& c) { return a + c.get<std::size_t>(); });
      EXPECT_EQ(total, s["n"].get<std::size_t>()) << h["name"];
      EXPECT_EQ(s["n"].get<std::int64_t>(), pop["by_sex"][s["sex"].get<std::string>()].get<std::int64_t>());
      const db::ValueTable t = db::fetch_values(store, {h["name"].get<std::string>()},
                                                {.sex = s["sex"].get<std::string>()});
      std::vector<double> v(t.values.data(), t.values.data() + t.values.rows());
      std::sort(v.begin(), v.end());
      const double med = v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
      EXPECT_NEAR(s["median"].get<double>(), med, 1e-9) << h["name"];
    }
  }

  // The chart: women only, shares summing to one, the cumulative cover ending at one.
  const json& c = d["chart"];
  EXPECT_EQ(c["sex"], "female");
  EXPECT_EQ(c["n"].get<std::int64_t>(), pop["by_sex"]["female"].get<std::int64_t>());
  double shares = 0;
  std::size_t counted = 0, in_cover = 0;
  for (const auto& s : c["sizes"]) {
    shares += s["share"].get<double>();
    counted += s["count"].get<std::size_t>();
    in_cover += s["in_cover"].get<bool>();
    const double bust_lo = s["primary_range"][0], bust_hi = s["primary_range"][1];
    EXPECT_NEAR(bust_hi - bust_lo, 40, 1e-9);
  }
  EXPECT_NEAR(shares, 1.0, 1e-9);
  EXPECT_EQ(counted, c["n"].get<std::size_t>());
  EXPECT_EQ(in_cover, c["cover_sizes"].get<std::size_t>());
  const json& last = c["sizes"][c["table_order"].back().get<std::size_t>()];
  EXPECT_NEAR(last["cumulative_share"].get<double>(), 1.0, 1e-9);
  EXPECT_GE(c["covered_share"].get<double>(), 0.9);
  EXPECT_EQ(d["scatter"]["points"].size(), c["n"].get<std::size_t>());

  // One representative body per size of the cover, each with the size's members.
  EXPECT_EQ(r.representatives.size(), std::min<std::size_t>(in_cover, 16));
  EXPECT_EQ(d["representatives"].size(), r.representatives.size());

  // The made-to-measure body from the women's medians, with its dress.
  const json& m = d["made_to_measure"];
  ASSERT_EQ(m["status"], "ok") << m.dump();
  EXPECT_EQ(m["inputs_from"], "medians");
  EXPECT_NEAR(m["given"]["bust_girth"].get<double>(), d["histograms"][1]["sexes"][0]["median"].get<double>(), 1e-9);
  EXPECT_LE(m["max_input_error_mm"].get<double>(), 1.0 + 1e-9);
  EXPECT_EQ(r.made_to_measure.size(), 3u);
  EXPECT_GE(m["garment"]["pieces"].get<int>(), 2);
  EXPECT_TRUE(r.warnings.empty());

  // The page embeds exactly these figures and fetches nothing.
  const std::string page = report::report_html(r);
  EXPECT_EQ(embedded_report_data(page), d);
  EXPECT_NE(page.find("default-src 'none'"), std::string::npos);
  for (const char* fetch : {"http://", "https://", " src=", "<link", "import("})
    EXPECT_EQ(page.find(fetch), std::string::npos) << fetch;
  EXPECT_NE(page.find("id=\"sartor-representatives\""), std::string::npos);
  EXPECT_NE(page.find("id=\"sartor-mtm-view\""), std::string::npos);
  EXPECT_EQ(page.find("function perspective"), page.rfind("function perspective")) << "viewer script twice";
}

TEST_F(Report, given_measurements_make_the_body_and_a_chart_spec_changes_the_grid) {
  db::Database store = db::open_store(db(), {.read_only = true});
  const report::Report r = report::build_report(
      store, "trained.sartor",
      {.chart = "waist_girth:50,hip_girth:50", .measure = {{"bust_girth", 900}, {"hip_girth", 990}}});
  EXPECT_EQ(r.data["chart"]["sex"], "");
  EXPECT_EQ(r.data["chart"]["n"].get<std::int64_t>(), r.data["population"]["bodies"].get<std::int64_t>());
  for (const auto& s : r.data["chart"]["sizes"])
    EXPECT_EQ(std::fmod(s["primary_centre"].get<double>(), 50.0), 0.0);
  const json& m = r.data["made_to_measure"];
  ASSERT_EQ(m["status"], "ok");
  EXPECT_EQ(m["inputs_from"], "given");
  EXPECT_NEAR(m["measured"]["hip_girth"]["value"].get<double>(), 990, 1.0);
}

TEST_F(Report, without_a_surrogate_the_panel_says_so_unless_it_was_asked_for) {
  db::Database store = db::open_store(bare(), {.read_only = true});
  const report::Report r = report::build_report(store, "bare.sartor");
  EXPECT_EQ(r.data["made_to_measure"]["status"], "missing");
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("no female surrogate"), std::string::npos) << r.warnings[0];
  EXPECT_TRUE(r.made_to_measure.empty());
  const std::string page = report::report_html(r);
  EXPECT_NE(page.find("id=\"sartor-mtm-note\""), std::string::npos);
  EXPECT_NE(page.find("id=\"sartor-representatives\""), std::string::npos);
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { report::build_report(store, "bare.sartor", {.measure = {{"bust_girth", 920}}}); },
      {"bare.sartor", "no female surrogate"}));

  // The command: a warning on stderr and a page; asked for, exit 1 and no page.
  const fs::path out = dir() / "bare.html";
  RunResult cmd = sartor("report --db " + quote(bare()) + " -o " + quote(out));
  EXPECT_EQ(cmd.code, 0) << cmd.err;
  EXPECT_NE(cmd.err.find("warning: "), std::string::npos) << cmd.err;
  EXPECT_TRUE(fs::exists(out));
  const fs::path asked = dir() / "asked.html";
  cmd = sartor("report --db " + quote(bare()) + " --measure bust_girth=920 -o " + quote(asked));
  EXPECT_EQ(cmd.code, 1);
  EXPECT_NE(cmd.err.find("bare.sartor"), std::string::npos) << cmd.err;
  EXPECT_FALSE(fs::exists(asked));
}

TEST_F(Report, bad_databases_and_options_fail_naming_them_and_write_nothing) {
  const fs::path out = dir() / "bad.html";
  auto expect_refused = [&](const std::string& args, const std::string& says, int code = 1) {
    const RunResult r = sartor("report " + args + " -o " + quote(out));
    EXPECT_EQ(r.code, code) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  expect_refused("--db " + quote(dir() / "none.sartor"), "none.sartor: no such");
  test::write_file(dir() / "junk.sartor", std::string(4096, 'x'));
  expect_refused("--db " + quote(dir() / "junk.sartor"), "junk.sartor");
  const fs::path newer = dir() / "newer.sartor";
  fs::copy_file(bare(), newer, fs::copy_options::overwrite_existing);
  {
    db::Database store = db::open_store(newer);
    store.exec("INSERT INTO schema_version(version, name) VALUES (99, 'future')");
  }
  expect_refused("--db " + quote(newer), "newer");
  const fs::path empty = dir() / "empty.sartor";
  { db::open_store(empty, {.create = true}); }
  expect_refused("--db " + quote(empty), "empty.sartor: holds no bodies");
  expect_refused("--db " + quote(db()) + " --chart gowns", "--chart 'gowns'");
  expect_refused("--db " + quote(db()) + " --measure bust=9", "unknown measurement 'bust'");
  expect_refused("--db " + quote(db()) + " --measure bust_girth=4000",
                 "trained.sartor: made-to-measure body");
  const RunResult usage = sartor("report --db " + quote(db()));
  EXPECT_EQ(usage.code, 2) << usage.err;
  EXPECT_NE(usage.err.find("--output is required"), std::string::npos) << usage.err;
}

// ---- in a real browser -----------------------------------------------------------

TEST_F(Report, chromium_draws_the_plots_and_both_3d_views_without_console_errors) {
  const std::string chromium = test::find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/test.sh installs it)";
  if (test::run("command -v python3") != 0) GTEST_SKIP() << "python3 is not installed";
  const fs::path page = dir() / "report.html";
  const RunResult r = sartor("report --db " + quote(db()) + " -o " + quote(page) +
                             " --max-bodies 4 --title 'Report test'");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string url = "file://" + fs::absolute(page).string();

  std::string dom, log;
  ASSERT_EQ(test::run(test::chromium_command(chromium, dir() / "profile1") + " --dump-dom " + quote(url), &dom,
                      &log),
            0)
      << log;
  std::size_t ok = 0;
  for (std::size_t at = dom.find("data-status=\"ok\""); at != std::string::npos;
       at = dom.find("data-status=\"ok\"", at + 1))
    ++ok;
  EXPECT_EQ(ok, 2u) << "both viewers (representatives, made to measure) should draw";
  const std::size_t errors = dom.find("<pre id=\"sartor-errors\"");
  EXPECT_EQ(errors, std::string::npos) << dom.substr(errors == std::string::npos ? 0 : errors, 500);
  EXPECT_EQ(dom.find("<title>error"), std::string::npos);
  const auto console = test::console_lines(log);
  EXPECT_TRUE(console.empty()) << console.front();

  // The whole page at half scale: 1000 by 4400 CSS pixels.
  const fs::path shot = dir() / "report.png";
  ASSERT_EQ(test::run(test::chromium_command(chromium, dir() / "profile2", "1000,4400") +
                          " --force-device-scale-factor=0.5 --screenshot=" + quote(shot) + " " +
                          quote(url),
                      nullptr, &log),
            0)
      << log;
  ASSERT_TRUE(fs::exists(shot)) << log;
  const auto& bg = report::kPlotBackground;
  std::string text;
  ASSERT_EQ(test::run("python3 " + quote(fs::path(SARTOR_TEST_SOURCE_DIR) / "cli/png_bands.py") + " " +
                          quote(shot) + " 244,244,244 " + fmt::format("{},{},{}:8", bg[0], bg[1], bg[2]),
                      &text),
            0);
  const json stats = json::parse(text);
  // Two 3D canvases, each showing bodies over a few percent of it but not most.
  const json& canvases = stats["bands"]["244,244,244"];
  ASSERT_EQ(canvases.size(), 2u) << text;
  for (const auto& c : canvases) {
    EXPECT_GT(c["drawn"].get<double>(), 0.02 * c["total"].get<double>()) << text;
    EXPECT_LT(c["drawn"].get<double>(), 0.6 * c["total"].get<double>()) << text;
  }
  // The plots: histogram rows with the women's rose bars, then the scatter with
  // its dark blue points (the last band).
  const json& plots = stats["bands"][fmt::format("{},{},{}", bg[0], bg[1], bg[2])];
  ASSERT_GE(plots.size(), 3u) << text;
  EXPECT_GT(plots[0]["rose"].get<int>(), 50) << text;
  EXPECT_GT(plots.back()["dark_blue"].get<int>(), 30) << text;
}

}  // namespace
}  // namespace sartor
