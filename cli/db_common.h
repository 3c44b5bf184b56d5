#pragma once
/// \file What the database subcommands share: the --db option, the body filters
/// (--sex, --age, --where), output as an aligned table, --json or --csv, and SVG
/// plots. Each subcommand is in its own cli/cmd_*.cpp; register_database adds them all.

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "db/filter.h"

namespace sartor::cli {

/// Options every query takes.
struct QueryArgs {
  std::string db;                  // database file
  std::string sex;                 // "" for all
  std::string age;                 // "MIN:MAX" or ""
  std::string where;               // --where expression
  bool json = false, csv = false;  // output format (default: a table)
  std::string svg;                 // plot file ("" for none)
};

/// Add --db (required), --sex, --age, --where, --json, --csv and (with_svg) --svg.
void add_query_options(CLI::App* cmd, QueryArgs& args, bool with_svg);

/// The filter the options describe. \throw InvalidInputError for a bad --age or --where.
db::BodyFilter make_filter(const QueryArgs& args);

/// Text output: a header and rows of cells.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Print a table on stdout: aligned columns, or comma-separated with `csv`.
void print_table(const Table& table, bool csv);

/// A number for a table cell: fixed with `decimals`, "" for NaN.
std::string cell(double v, int decimals = 1);

/// Write an SVG file (through a temporary file and a rename). \throw IoError.
void write_svg(const std::string& path, const std::string& svg);

/// SVG bar chart of equal bins starting at `lo` with width `bin`.
std::string svg_histogram(const std::string& title, const std::string& x_label,
                          const std::vector<double>& lo, double bin,
                          const std::vector<std::size_t>& counts);

/// SVG heat map: counts[i][j] for row bins a_lo[i] and column bins b_lo[j].
std::string svg_heatmap(const std::string& title, const std::string& a_label, const std::string& b_label,
                        const std::vector<double>& a_lo, double bin_a, const std::vector<double>& b_lo,
                        double bin_b, const std::vector<std::vector<int>>& counts);

/// A rectangle of a scatter plot's background (a size's cell), shaded when `strong`.
struct SvgCell {
  double x0, x1, y0, y1;
  std::string label;
  bool strong = false;
};

/// SVG scatter plot of (x, y) points over labelled cells.
std::string svg_scatter(const std::string& title, const std::string& x_label, const std::string& y_label,
                        const std::vector<std::pair<double, double>>& points, const std::vector<SvgCell>& cells);

/// The database subcommands, one per file.
void register_ingest(CLI::App& app);
void register_populate(CLI::App& app);
void register_stats(CLI::App& app);
void register_hist(CLI::App& app);
void register_crosstab(CLI::App& app);
void register_sizes(CLI::App& app);
void register_nearest(CLI::App& app);
void register_sql(CLI::App& app);

}  // namespace sartor::cli
