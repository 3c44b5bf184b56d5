// sartor stats NAME... --db FILE [filters] [--percentiles P,...]: n, mean, sd, min,
// max and percentiles of catalogue measurements.
#include <fmt/format.h>

#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"

namespace sartor::cli {

namespace {

struct StatsArgs {
  QueryArgs q;
  std::vector<std::string> names;   // catalogue names
  std::vector<double> percentiles;  // empty: the defaults
};

void run_stats(const StatsArgs& args) {
  const db::BodyFilter filter = make_filter(args.q);
  auto database = db::open_store(args.q.db, {.read_only = true});
  const auto& pct = args.percentiles.empty() ? db::default_percentiles() : args.percentiles;
  const auto stats = db::stats(database, args.names, filter, pct);
  if (args.q.json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& s : stats) {
      nlohmann::json p = nlohmann::json::object();
      for (const auto& [k, v] : s.percentiles) p[fmt::format("{:g}", k)] = v;
      out.push_back({{"name", s.name}, {"n", s.n}, {"mean", s.mean}, {"sd", s.sd}, {"min", s.min}, {"max", s.max},
                     {"percentiles", p}});
    }
    print_json({{"stats", out}});
    return;
  }
  Table t;
  t.header = {"name", "n", "mean", "sd", "min"};
  for (double p : pct) t.header.push_back(fmt::format("p{:g}", p));
  t.header.push_back("max");
  for (const auto& s : stats) {
    std::vector<std::string> r = {s.name, std::to_string(s.n), cell(s.mean), cell(s.sd), cell(s.min)};
    for (const auto& [k, v] : s.percentiles) r.push_back(cell(v));
    r.push_back(cell(s.max));
    t.rows.push_back(std::move(r));
  }
  print_table(t, args.q.csv);
}

}  // namespace

void register_stats(CLI::App& app) {
  auto args = std::make_shared<StatsArgs>();
  auto* cmd = app.add_subcommand("stats", "Statistics of measurements: n, mean, sd, min, percentiles, max");
  cmd->add_option("names", args->names, "Catalogue names (sartor catalogue)")->required();
  add_query_options(cmd, args->q, false);
  cmd->add_option("--percentiles", args->percentiles, "Percentiles to report, e.g. 5,50,95")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 100.0));
  cmd->callback([args] { run_stats(*args); });
}

}  // namespace sartor::cli
