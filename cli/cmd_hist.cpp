// sartor hist NAME --bin MM --db FILE [filters] [--svg FILE]: a histogram.
#include <fmt/format.h>

#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"

namespace sartor::cli {

namespace {

struct HistArgs {
  QueryArgs q;
  std::string name;  // catalogue name
  double bin = 20;   // mm
};

void run_hist(const HistArgs& args) {
  const db::BodyFilter filter = make_filter(args.q);
  auto database = db::open_store(args.q.db, {.read_only = true});
  const db::Histogram h = db::histogram(database, args.name, args.bin, filter);
  if (!args.q.svg.empty())
    write_svg(args.q.svg, svg_histogram(fmt::format("{} ({} bodies)", h.name, h.n), h.name + " (mm)", h.lo, h.bin,
                                        h.counts));
  if (args.q.json) {
    nlohmann::json bins = nlohmann::json::array();
    for (std::size_t i = 0; i < h.lo.size(); ++i)
      bins.push_back({{"lo", h.lo[i]}, {"hi", h.lo[i] + h.bin}, {"count", h.counts[i]}});
    print_json({{"name", h.name}, {"bin", h.bin}, {"n", h.n}, {"bins", bins}});
    return;
  }
  Table t{{"lo", "hi", "count", "share"}, {}};
  for (std::size_t i = 0; i < h.lo.size(); ++i)
    t.rows.push_back({cell(h.lo[i]), cell(h.lo[i] + h.bin), std::to_string(h.counts[i]),
                      cell(h.n ? double(h.counts[i]) / double(h.n) : 0, 4)});
  print_table(t, args.q.csv);
}

}  // namespace

void register_hist(CLI::App& app) {
  auto args = std::make_shared<HistArgs>();
  auto* cmd = app.add_subcommand("hist", "Histogram of one measurement");
  cmd->add_option("name", args->name, "Catalogue name")->required();
  cmd->add_option("--bin", args->bin, "Bin width, mm")->capture_default_str()->check(CLI::PositiveNumber);
  add_query_options(cmd, args->q, true);
  cmd->callback([args] { run_hist(*args); });
}

}  // namespace sartor::cli
