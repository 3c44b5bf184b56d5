// sartor report --db FILE -o report.html [--chart PRESET|SPEC] [--cover F]
// [--measure NAME=MM,...] [--body-sex S] [--title T]: one self-contained HTML page
// (works offline) about a body database: counts by sex and age, histograms, the
// size chart over a scatter plot, representative bodies and a made-to-measure body
// in a dress, in 3D.
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/common.h"
#include "db/schema.h"
#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "report/report.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct ReportArgs {
  std::string db;        // database to report on
  std::string output;    // the page
  std::string chart = "womens-dress";
  double cover = 0.9;
  std::string measure;   // "bust_girth=920,..." ("" for the medians)
  std::string body_sex;  // made-to-measure sex ("" for the chart's)
  std::string title;
  std::size_t max_bodies = 16;
};

void run_report(const ReportArgs& args) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path output(args.output);
  if (fs::is_directory(output)) throw InvalidInputError(args.output + ": is a directory; give -o FILE.html");
  report::ReportOptions opts;
  opts.title = args.title;
  opts.chart = args.chart;
  opts.cover = args.cover;
  if (!args.measure.empty()) opts.measure = report::parse_measure_list(args.measure);
  opts.body_sex = args.body_sex;
  opts.max_representatives = args.max_bodies;
  // Checked before the database is opened, so a typo costs nothing.
  report::parse_chart(opts.chart);

  db::Database store = db::open_store(args.db, {.read_only = true});
  const report::Report r = report::build_report(store, args.db, opts);
  for (const auto& w : r.warnings) log("warning: " + w);
  std::string page;
  try {
    page = report::report_html(r);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(args.output + ": " + e.what());
  }
  // Through a temporary file and a rename: a failure leaves no half page.
  detail::write_file_atomically(output, page);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log(fmt::format("wrote {} ({} bodies, {} sizes, {} representative bodies{}, {:.1f} MB) in {:.1f} s", args.output,
                  r.data["population"]["bodies"].get<std::size_t>(), r.data["chart"]["sizes"].size(),
                  r.representatives.size(), r.made_to_measure.empty() ? "" : ", a made-to-measure body in a dress",
                  static_cast<double>(page.size()) / 1e6, seconds));
}

}  // namespace

void register_report(CLI::App& app) {
  auto args = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand(
      "report",
      "Write one self-contained HTML report of a database (works offline): population by sex and age, "
      "histograms, a size chart over a scatter plot, representative bodies and a made-to-measure dress in 3D");
  cmd->add_option("--db", args->db, "Database to report on")->required();
  cmd->add_option("-o,--output", args->output, "HTML page to write")->required();
  cmd->add_option("--chart", args->chart,
                  "Size chart: womens-dress, mens-jacket, trousers, or PRIMARY:MM[,SECONDARY:MM] "
                  "(as sartor sizes --primary/--secondary)")
      ->capture_default_str();
  cmd->add_option("--cover", args->cover, "Share of the population the chart's chosen sizes cover")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cmd->add_option("--measure", args->measure,
                  "Made-to-measure inputs NAME=MM,... e.g. bust_girth=920,waist_girth=740,hip_girth=1000 "
                  "(default: the medians of stature, bust, waist and hip girth); given, a missing surrogate fails");
  cmd->add_option("--body-sex", args->body_sex, "Sex of the made-to-measure body (default: the chart's, else female)")
      ->check(CLI::IsMember({"female", "male"}));
  cmd->add_option("--max-bodies", args->max_bodies, "Largest sizes of the cover shown as representative bodies")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--title", args->title, "Page title (default: sartor report: FILE)");
  cmd->callback([args] { run_report(*args); });
}

}  // namespace sartor::cli
