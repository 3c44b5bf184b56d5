// sartor sql "SELECT ..." --db FILE [--json|--csv]: one read-only query (a read-only
// connection with an authorizer that refuses writes, ATTACH, PRAGMA and extensions).
#include <fmt/format.h>

#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"

namespace sartor::cli {

namespace {

struct SqlArgs {
  std::string db, sql;
  bool json = false, csv = false;
  std::size_t max_rows = 100000;
};

std::string text_of(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{:g}", v.get<double>());
  return v.dump();
}

void run_sql(const SqlArgs& args) {
  auto database = db::open_store(args.db, {.read_only = true});
  const db::SqlResult r = db::run_readonly_sql(database, args.sql, args.max_rows);
  if (r.truncated) log(fmt::format("only the first {} rows are shown (--max-rows)", args.max_rows));
  if (args.json) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& row : r.rows) {
      nlohmann::json o = nlohmann::json::object();
      for (std::size_t i = 0; i < r.columns.size(); ++i) o[r.columns[i]] = row[i];
      rows.push_back(o);
    }
    print_json({{"columns", r.columns}, {"rows", rows}, {"truncated", r.truncated}});
    return;
  }
  Table t{r.columns, {}};
  for (const auto& row : r.rows) {
    std::vector<std::string> cells;
    for (const auto& v : row) cells.push_back(text_of(v));
    t.rows.push_back(std::move(cells));
  }
  print_table(t, args.csv);
}

}  // namespace

void register_sql(CLI::App& app) {
  auto args = std::make_shared<SqlArgs>();
  auto* cmd = app.add_subcommand("sql", "Run one read-only SQL query (tables: subjects, scans, measurements, "
                                        "measurements_wide, feature_models, meshes, surrogates)");
  cmd->add_option("sql", args->sql, "A SELECT statement")->required();
  cmd->add_option("--db", args->db, "Database file")->required();
  auto* json = cmd->add_flag("--json", args->json, "Output as JSON");
  cmd->add_flag("--csv", args->csv, "Output as CSV")->excludes(json);
  cmd->add_option("--max-rows", args->max_rows, "Stop after this many rows")->capture_default_str();
  cmd->callback([args] { run_sql(*args); });
}

}  // namespace sartor::cli
