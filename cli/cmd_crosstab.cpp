// sartor crosstab NAME_A NAME_B --bins A,B --db FILE [filters] [--svg FILE]: counts
// of two measurements binned together (rows: A, columns: B).
#include <fmt/format.h>

#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"
#include "modeling/core/errors.h"

namespace sartor::cli {

namespace {

struct CrosstabArgs {
  QueryArgs q;
  std::string a, b;                      // catalogue names
  std::vector<double> bins = {40, 40};   // mm
};

void run_crosstab(const CrosstabArgs& args) {
  if (args.bins.size() != 2) throw InvalidInputError("--bins takes two widths, A,B (mm)");
  const db::BodyFilter filter = make_filter(args.q);
  auto database = db::open_store(args.q.db, {.read_only = true});
  const db::Crosstab c = db::crosstab(database, args.a, args.b, args.bins[0], args.bins[1], filter);
  std::vector<std::vector<int>> counts(c.a_lo.size(), std::vector<int>(c.b_lo.size()));
  for (std::size_t i = 0; i < c.a_lo.size(); ++i)
    for (std::size_t j = 0; j < c.b_lo.size(); ++j) counts[i][j] = c.counts(Eigen::Index(i), Eigen::Index(j));
  if (!args.q.svg.empty())
    write_svg(args.q.svg, svg_heatmap(fmt::format("{} by {} ({} bodies)", c.a, c.b, c.n), c.a + " (mm)",
                                      c.b + " (mm)", c.a_lo, c.bin_a, c.b_lo, c.bin_b, counts));
  if (args.q.json) {
    print_json({{"a", c.a}, {"b", c.b}, {"bin_a", c.bin_a}, {"bin_b", c.bin_b}, {"n", c.n}, {"a_lo", c.a_lo},
                {"b_lo", c.b_lo}, {"counts", counts}});
    return;
  }
  Table t;
  t.header = {c.a + " \\ " + c.b};
  for (double b : c.b_lo) t.header.push_back(fmt::format("{:g}", b));
  for (std::size_t i = 0; i < c.a_lo.size(); ++i) {
    std::vector<std::string> r = {fmt::format("{:g}", c.a_lo[i])};
    for (int v : counts[i]) r.push_back(std::to_string(v));
    t.rows.push_back(std::move(r));
  }
  print_table(t, args.q.csv);
}

}  // namespace

void register_crosstab(CLI::App& app) {
  auto args = std::make_shared<CrosstabArgs>();
  auto* cmd = app.add_subcommand("crosstab", "Cross-table of two measurements");
  cmd->add_option("a", args->a, "Catalogue name of the rows")->required();
  cmd->add_option("b", args->b, "Catalogue name of the columns")->required();
  cmd->add_option("--bins", args->bins, "Bin widths A,B in mm")
      ->delimiter(',')
      ->expected(2)
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  add_query_options(cmd, args->q, true);
  cmd->callback([args] { run_crosstab(*args); });
}

}  // namespace sartor::cli
