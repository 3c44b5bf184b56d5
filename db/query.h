#pragma once
/// \file Queries over the stored bodies, each over a BodyFilter: descriptive
/// statistics, histograms, cross-tables, a size chart with its coverage and
/// representative bodies, nearest bodies in standardised units, and read-only SQL.
///
///     Database db = open_store("survey.sartor", {.read_only = true});
///     auto s = stats(db, {"stature", "bust_girth"}, {.sex = "female"});
///     Histogram h = histogram(db, "hip_girth", 20, {});
///     SizeChart c = size_chart(db, {.primary = "bust_girth", .primary_interval = 40,
///                                   .secondary = "hip_girth", .secondary_interval = 40});
///
/// A body without a stored value of a measurement a query uses is left out of it.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "db/database.h"
#include "db/filter.h"
#include "modeling/core/feature_model.h"

namespace sartor::db {

/// Values of some measurements for the bodies of a filter.
struct ValueTable {
  std::vector<std::int64_t> ids{};   ///< subject ids, ascending
  std::vector<std::string> names{};  ///< catalogue names, one per column
  Eigen::MatrixXd values{};          ///< #ids by #names, mm (degrees for angles)
};

/// \brief The values of `names` (catalogue names) for every body of `filter` that
/// has all of them. \throw InvalidInputError for an unknown name or a bad filter.
ValueTable fetch_values(Database& db, const std::vector<std::string>& names,
                        const BodyFilter& filter = {});

/// \brief The same, but every body of `filter`, with NaN where a value is missing.
ValueTable fetch_values_with_gaps(Database& db, const std::vector<std::string>& names,
                                  const BodyFilter& filter = {});

/// Percentiles reported by default: 1, 5, 10, 25, 50, 75, 90, 95, 99.
const std::vector<double>& default_percentiles();

/// Descriptive statistics of one measurement.
struct Stats {
  std::string name{};
  std::size_t n = 0;
  double mean = 0, sd = 0;  ///< sd with n - 1 (0 for n < 2)
  double min = 0, max = 0;
  std::vector<std::pair<double, double>> percentiles{};  ///< (p in 0..100, value)
};

/// \brief Statistics of a sample; percentiles interpolate linearly between order
/// statistics (Hyndman & Fan type 7, as R and NumPy by default). NaN for n = 0.
/// \throw InvalidInputError for a percentile outside [0, 100].
Stats describe(const std::string& name, std::vector<double> values,
               const std::vector<double>& percentiles = default_percentiles());

/// \brief Statistics of each of `names` over the bodies of `filter` (each over the
/// bodies that have it).
std::vector<Stats> stats(Database& db, const std::vector<std::string>& names,
                         const BodyFilter& filter = {},
                         const std::vector<double>& percentiles = default_percentiles());

/// Counts in equal bins [lo_i, lo_i + bin), lo_i multiples of `bin`.
struct Histogram {
  std::string name{};
  double bin = 0;            ///< mm
  std::vector<double> lo{};    ///< bin starts, ascending, contiguous from min to max
  std::vector<std::size_t> counts{};
  std::size_t n = 0;
};

/// \brief Bin a sample. \throw InvalidInputError unless bin > 0.
Histogram make_histogram(const std::string& name, const std::vector<double>& values, double bin);
/// The histogram of a measurement over the bodies of `filter`.
Histogram histogram(Database& db, const std::string& name, double bin, const BodyFilter& filter = {});

/// Counts of two measurements binned together.
struct Crosstab {
  std::string a, b{};
  double bin_a = 0, bin_b = 0;
  std::vector<double> a_lo, b_lo{};  ///< bin starts
  Eigen::MatrixXi counts{};          ///< #a_lo by #b_lo
  std::size_t n = 0;
};

/// \brief Cross-table of two measurements. \throw InvalidInputError unless bins > 0.
Crosstab crosstab(Database& db, const std::string& a, const std::string& b, double bin_a,
                  double bin_b, const BodyFilter& filter = {});

/// Options of size_chart (EN 13402-3 / ISO 8559-2: a primary and a secondary
/// control dimension, each in fixed intervals).
struct SizeChartOptions {
  std::string primary = "bust_girth";  ///< primary control dimension
  double primary_interval = 40;        ///< mm
  std::string secondary = "hip_girth"; ///< secondary control dimension ("" for none)
  double secondary_interval = 40;      ///< mm
  double cover = 0.9;                  ///< share of the population the chosen sizes cover
};

/// A named preset: "womens-dress" (bust 40 mm, hip 40 mm), "mens-jacket" (chest
/// 40 mm, stature 60 mm), "trousers" (waist 40 mm, hip 40 mm), with the sex it is
/// for ("" for both). \throw InvalidInputError for another name.
std::pair<SizeChartOptions, std::string> size_chart_preset(const std::string& name);

/// One size: the interval of each control dimension centred on a multiple of it.
struct Size {
  std::string label{};  ///< centres in cm, "92/100" (primary/secondary)
  double primary_centre = 0, secondary_centre = 0;  ///< mm
  std::size_t count = 0;
  double share = 0;       ///< of the bodies in the chart
  bool in_cover = false;  ///< one of the fewest sizes reaching `cover`
  std::vector<std::int64_t> members{};
};

/// A size chart.
struct SizeChart {
  SizeChartOptions options{};
  std::vector<Size> sizes{};       ///< by primary then secondary centre
  std::size_t n = 0;             ///< bodies charted
  std::size_t cover_sizes = 0;   ///< how many sizes are in_cover
  double covered_share = 0;      ///< their share together
};

/// \brief Count the bodies per size and choose the fewest sizes covering
/// `options.cover` (the largest first, which is optimal because every body falls in
/// exactly one size). \throw InvalidInputError for bad intervals or cover.
SizeChart size_chart(Database& db, const SizeChartOptions& options, const BodyFilter& filter = {});

/// \brief A size's representative body: the mean feature-model vector of its members
/// (frames re-orthonormalised). \throw InvalidInputError for a size without members.
modeling::FeatureModel representative_model(Database& db, const Size& size);

/// One neighbour.
struct Neighbour {
  std::int64_t id = 0;
  std::string external_id, sex{};
  double distance = 0;          ///< in standard deviations (root of summed squares)
  std::vector<double> values{};   ///< the target measurements of this body
};

/// The closest bodies to some target measurements.
struct NearestResult {
  std::vector<std::string> names{};
  std::vector<double> targets, sds{};  ///< targets and the population's sd per name
  std::vector<Neighbour> neighbours{};  ///< closest first
  std::size_t n = 0;                  ///< bodies searched
};

/// \brief The k bodies closest to `targets` (catalogue name, mm), each difference
/// divided by that measurement's sd over the filtered bodies.
/// \throw InvalidInputError for no targets, k < 1, or an sd of zero.
NearestResult nearest(Database& db, const std::vector<std::pair<std::string, double>>& targets,
                      int k, const BodyFilter& filter = {});

/// Rows of a read-only SQL query.
struct SqlResult {
  std::vector<std::string> columns{};
  std::vector<std::vector<nlohmann::json>> rows{};  ///< null, integer, real or text (blobs: their size)
  bool truncated = false;  ///< more than max_rows rows
};

/// \brief Deny everything but reading on a connection: an authorizer that allows
/// SELECT, reading columns and plain functions and refuses writes, schema changes,
/// ATTACH/DETACH, PRAGMA, transactions and load_extension; extension loading is
/// switched off as well.
void restrict_to_reading(Database& db);

/// \brief Run one SELECT on a read-only connection with restrict_to_reading.
/// \throw InvalidInputError naming the database when the statement is refused or
/// is not read-only; IoError for SQL errors.
SqlResult run_readonly_sql(Database& db, const std::string& sql, std::size_t max_rows = 100000);

}  // namespace sartor::db
