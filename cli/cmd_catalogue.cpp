// sartor catalogue [--json] [--kind girth]: the measurement catalogue
// (schema/measurements.json) as a table or JSON.
#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli/common.h"
#include "modeling/core/catalogue.h"

namespace sartor::cli {

namespace {

using namespace sartor::modeling;

struct CatalogueArgs {
  bool json = false;  // JSON instead of a table
  std::string kind;   // only this kind ("" for all)
};

nlohmann::json entry_json(const MeasurementSpec& m) {
  auto alias = [](const std::string& s) { return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s); };
  return {{"name", m.name},
          {"kind", to_string(m.kind)},
          {"unit", m.unit},
          {"definition", m.definition},
          {"ansur", alias(m.ansur)},
          {"ansur_counterpart", m.ansur_counterpart},
          {"seamly2d", alias(m.seamly2d)},
          {"freesewing", alias(m.freesewing)},
          {"wcy_table2", m.wcy_table2},
          {"iso_allowance_mm", m.iso_allowance},
          {"flag", m.flag()}};
}

void run_catalogue(const CatalogueArgs& args) {
  const Catalogue& cat = builtin_catalogue();
  std::vector<const MeasurementSpec*> rows;
  for (const auto& m : cat.measurements)
    if (args.kind.empty() || to_string(m.kind) == args.kind) rows.push_back(&m);

  if (args.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto* m : rows) list.push_back(entry_json(*m));
    print_json({{"catalogue_version", cat.version}, {"count", rows.size()}, {"measurements", list}});
    return;
  }

  // Column widths from the content, so the table stays aligned as the catalogue grows.
  auto ansur_cell = [](const MeasurementSpec& m) {
    if (m.ansur.empty()) return std::string("-");
    return m.ansur + (m.ansur_counterpart ? " *" : "");
  };
  auto or_dash = [](const std::string& s) { return s.empty() ? std::string("-") : s; };
  std::size_t w[5] = {4, 4, 5, 8, 10};
  for (const auto* m : rows) {
    w[0] = std::max(w[0], m->name.size());
    w[1] = std::max(w[1], to_string(m->kind).size());
    w[2] = std::max(w[2], ansur_cell(*m).size());
    w[3] = std::max(w[3], or_dash(m->seamly2d).size());
    w[4] = std::max(w[4], or_dash(m->freesewing).size());
  }
  std::string out = fmt::format("{:<{}}  {:<{}}  {:<4}  {:<{}}  {:<{}}  {:<{}}  {}\n", "name", w[0],
                                "kind", w[1], "unit", "ANSUR", w[2], "Seamly2D", w[3],
                                "FreeSewing", w[4], "allowance");
  for (const auto* m : rows) {
    out += fmt::format("{:<{}}  {:<{}}  {:<4}  {:<{}}  {:<{}}  {:<{}}  {}\n", m->name, w[0],
                       to_string(m->kind), w[1], m->unit, ansur_cell(*m), w[2],
                       or_dash(m->seamly2d), w[3], or_dash(m->freesewing), w[4],
                       m->iso_allowance > 0 ? fmt::format("{:g} mm", m->iso_allowance) : "-");
  }
  std::cout << out;
  log(fmt::format("{} of {} measurements (catalogue v{}); ANSUR * = taken the same way as "
                  "ANSUR II",
                  rows.size(), cat.size(), cat.version));
}

}  // namespace

void register_catalogue(CLI::App& app) {
  auto args = std::make_shared<CatalogueArgs>();
  auto* cmd = app.add_subcommand(
      "catalogue",
      "List the measurement catalogue: names, kinds, units, ANSUR II / Seamly2D / FreeSewing "
      "aliases and ISO 20685-1 allowances");
  cmd->add_flag("--json", args->json, "Print JSON instead of a table");
  cmd->add_option("--kind", args->kind, "Only measurements of this kind")
      ->check(CLI::IsMember({"height", "girth", "breadth", "depth", "length", "angle"}));
  cmd->callback([args] { run_catalogue(*args); });
}

}  // namespace sartor::cli
