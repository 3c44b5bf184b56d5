// sartor nearest --db FILE --bust-girth 920 --waist-girth 740 ... [-k 5] [filters]:
// the closest bodies, each difference in standard deviations of the filtered bodies.
#include <fmt/format.h>

#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"
#include "modeling/core/catalogue.h"

namespace sartor::cli {

namespace {

struct NearestArgs {
  QueryArgs q;
  std::vector<std::pair<std::string, double>> targets;  // in the order given
  int k = 5;
};

void run_nearest(const NearestArgs& args) {
  const db::BodyFilter filter = make_filter(args.q);
  auto database = db::open_store(args.q.db, {.read_only = true});
  const db::NearestResult r = db::nearest(database, args.targets, args.k, filter);
  if (args.q.json) {
    nlohmann::json nb = nlohmann::json::array();
    for (const auto& n : r.neighbours) {
      nlohmann::json values = nlohmann::json::object();
      for (std::size_t i = 0; i < r.names.size(); ++i) values[r.names[i]] = n.values[i];
      nb.push_back({{"id", n.id}, {"external_id", n.external_id}, {"sex", n.sex}, {"distance", n.distance},
                    {"values", values}});
    }
    nlohmann::json targets = nlohmann::json::object(), sds = nlohmann::json::object();
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      targets[r.names[i]] = r.targets[i];
      if (i < r.sds.size()) sds[r.names[i]] = r.sds[i];
    }
    print_json({{"n", r.n}, {"targets", targets}, {"sd", sds}, {"neighbours", nb}});
    return;
  }
  Table t{{"rank", "id", "external_id", "sex", "distance_sd"}, {}};
  for (const auto& n : r.names) t.header.push_back(n);
  for (std::size_t i = 0; i < r.neighbours.size(); ++i) {
    const auto& n = r.neighbours[i];
    std::vector<std::string> row = {std::to_string(i + 1), std::to_string(n.id), n.external_id, n.sex,
                                    cell(n.distance, 3)};
    for (double v : n.values) row.push_back(cell(v));
    t.rows.push_back(std::move(row));
  }
  print_table(t, args.q.csv);
}

}  // namespace

void register_nearest(CLI::App& app) {
  auto args = std::make_shared<NearestArgs>();
  auto* cmd = app.add_subcommand("nearest", "The bodies closest to given measurements (standardised units)");
  add_query_options(cmd, args->q, false);
  cmd->add_option("-k", args->k, "How many bodies")->capture_default_str()->check(CLI::PositiveNumber);
  auto* group = cmd->add_option_group("measurements", "Target measurements, mm (one flag per catalogue entry)");
  for (const auto& m : modeling::builtin_catalogue().measurements) {
    const std::string name = m.name;
    group->add_option_function<double>(
        m.flag(), [args, name](double v) { args->targets.emplace_back(name, v); },
        fmt::format("{} ({})", name, m.unit));
  }
  cmd->callback([args] { run_nearest(*args); });
}

}  // namespace sartor::cli
