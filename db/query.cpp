#include "db/query.h"

#include <fmt/format.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <map>
#include <memory>
#include <numeric>

#include "db/store.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"

namespace sartor::db {

namespace {

void check_name(const std::string& name) { (void)modeling::builtin_catalogue().index(name); }

double nan() { return std::nan(""); }

}  // namespace

namespace {
ValueTable fetch(Database& db, const std::vector<std::string>& names, const BodyFilter& filter, bool require_all) {
  for (const auto& n : names) check_name(n);
  const WhereClause w = parse_where(filter.where);
  std::vector<double> numbers;
  // Names are catalogue identifiers (checked above and by the parser), so they are
  // safe as column names; every value the user typed is a bound parameter.
  const std::string cond = w.to_sql([](const std::string& n) { return "x." + n; }, numbers);
  std::string sql = "SELECT x.subject_id";
  for (const auto& n : names) sql += ", x." + n;
  sql += " FROM measurement_matrix x WHERE (?1 IS NULL OR x.sex = ?1) AND (?2 IS NULL OR x.age >= ?2) AND "
         "(?3 IS NULL OR x.age <= ?3)";
  if (require_all)
    for (const auto& n : names) sql += " AND x." + n + " IS NOT NULL";
  sql += " AND " + cond + " ORDER BY x.subject_id";
  Statement q = db.prepare(sql);
  if (filter.sex) q.bind(1, *filter.sex);
  if (filter.age_min) q.bind(2, *filter.age_min);
  if (filter.age_max) q.bind(3, *filter.age_max);
  for (std::size_t k = 0; k < numbers.size(); ++k) q.bind(4 + int(k), numbers[k]);
  ValueTable t;
  t.names = names;
  std::vector<double> flat;
  while (q.step()) {
    t.ids.push_back(q.column_int64(0));
    for (std::size_t k = 0; k < names.size(); ++k)
      flat.push_back(q.column_is_null(int(k) + 1) ? nan() : q.column_double(int(k) + 1));
  }
  t.values.resize(Eigen::Index(t.ids.size()), Eigen::Index(names.size()));
  for (std::size_t r = 0; r < t.ids.size(); ++r)
    for (std::size_t k = 0; k < names.size(); ++k)
      t.values(Eigen::Index(r), Eigen::Index(k)) = flat[r * names.size() + k];
  return t;
}
}  // namespace

ValueTable fetch_values(Database& db, const std::vector<std::string>& names, const BodyFilter& filter) {
  return fetch(db, names, filter, true);
}

ValueTable fetch_values_with_gaps(Database& db, const std::vector<std::string>& names, const BodyFilter& filter) {
  return fetch(db, names, filter, false);
}

const std::vector<double>& default_percentiles() {
  static const std::vector<double> p = {1, 5, 10, 25, 50, 75, 90, 95, 99};
  return p;
}

Stats describe(const std::string& name, std::vector<double> values, const std::vector<double>& percentiles) {
  for (double p : percentiles)
    if (!(p >= 0 && p <= 100)) throw InvalidInputError(fmt::format("percentile {} is outside 0..100", p));
  Stats s;
  s.name = name;
  s.n = values.size();
  if (values.empty()) {
    s.mean = s.sd = s.min = s.max = nan();
    for (double p : percentiles) s.percentiles.emplace_back(p, nan());
    return s;
  }
  std::sort(values.begin(), values.end());
  const double n = double(values.size());
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double ss = 0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = values.size() > 1 ? std::sqrt(ss / (n - 1)) : 0;
  s.min = values.front();
  s.max = values.back();
  for (double p : percentiles) {
    const double h = (n - 1) * p / 100;
    const auto lo = static_cast<std::size_t>(std::floor(h));
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    s.percentiles.emplace_back(p, values[lo] + (h - double(lo)) * (values[hi] - values[lo]));
  }
  return s;
}

std::vector<Stats> stats(Database& db, const std::vector<std::string>& names, const BodyFilter& filter,
                         const std::vector<double>& percentiles) {
  if (names.empty()) throw InvalidInputError("stats needs at least one measurement name");
  // One pass for all names; each is described over the bodies that have it.
  const ValueTable t = fetch_values_with_gaps(db, names, filter);
  std::vector<Stats> out;
  for (std::size_t k = 0; k < names.size(); ++k) {
    std::vector<double> v;
    v.reserve(t.ids.size());
    for (Eigen::Index r = 0; r < t.values.rows(); ++r)
      if (!std::isnan(t.values(r, Eigen::Index(k)))) v.push_back(t.values(r, Eigen::Index(k)));
    out.push_back(describe(names[k], std::move(v), percentiles));
  }
  return out;
}

Histogram make_histogram(const std::string& name, const std::vector<double>& values, double bin) {
  if (!(bin > 0 && std::isfinite(bin))) throw InvalidInputError(fmt::format("--bin {} must be above 0 mm", bin));
  Histogram h;
  h.name = name;
  h.bin = bin;
  h.n = values.size();
  if (values.empty()) return h;
  const auto [mn, mx] = std::minmax_element(values.begin(), values.end());
  const long first = long(std::floor(*mn / bin)), last = long(std::floor(*mx / bin));
  if (last - first > 100000) throw InvalidInputError(fmt::format("--bin {} gives more than 100,000 bins", bin));
  h.counts.assign(std::size_t(last - first + 1), 0);
  for (long b = first; b <= last; ++b) h.lo.push_back(double(b) * bin);
  for (double v : values) ++h.counts[std::size_t(long(std::floor(v / bin)) - first)];
  return h;
}

Histogram histogram(Database& db, const std::string& name, double bin, const BodyFilter& filter) {
  const ValueTable t = fetch_values(db, {name}, filter);
  return make_histogram(name, std::vector<double>(t.values.data(), t.values.data() + t.values.size()), bin);
}

Crosstab crosstab(Database& db, const std::string& a, const std::string& b, double bin_a, double bin_b,
                  const BodyFilter& filter) {
  for (double bin : {bin_a, bin_b})
    if (!(bin > 0 && std::isfinite(bin))) throw InvalidInputError(fmt::format("--bins: {} must be above 0 mm", bin));
  const ValueTable t = fetch_values(db, {a, b}, filter);
  Crosstab c;
  c.a = a;
  c.b = b;
  c.bin_a = bin_a;
  c.bin_b = bin_b;
  c.n = t.ids.size();
  if (c.n == 0) return c;
  const long a0 = long(std::floor(t.values.col(0).minCoeff() / bin_a));
  const long a1 = long(std::floor(t.values.col(0).maxCoeff() / bin_a));
  const long b0 = long(std::floor(t.values.col(1).minCoeff() / bin_b));
  const long b1 = long(std::floor(t.values.col(1).maxCoeff() / bin_b));
  if ((a1 - a0 + 1) * (b1 - b0 + 1) > 1000000) throw InvalidInputError("--bins gives more than a million cells");
  for (long k = a0; k <= a1; ++k) c.a_lo.push_back(double(k) * bin_a);
  for (long k = b0; k <= b1; ++k) c.b_lo.push_back(double(k) * bin_b);
  c.counts = Eigen::MatrixXi::Zero(Eigen::Index(c.a_lo.size()), Eigen::Index(c.b_lo.size()));
  for (Eigen::Index r = 0; r < t.values.rows(); ++r)
    ++c.counts(long(std::floor(t.values(r, 0) / bin_a)) - a0, long(std::floor(t.values(r, 1) / bin_b)) - b0);
  return c;
}

std::pair<SizeChartOptions, std::string> size_chart_preset(const std::string& name) {
  // EN 13402-3: women's dresses by bust girth with hip girth, in 4 cm steps; men's
  // jackets by chest girth with height (6 cm steps); trousers by waist girth with
  // hip girth.
  if (name == "womens-dress") return {{"bust_girth", 40, "hip_girth", 40, 0.9}, "female"};
  if (name == "mens-jacket") return {{"chest_girth", 40, "stature", 60, 0.9}, "male"};
  if (name == "trousers") return {{"waist_girth", 40, "hip_girth", 40, 0.9}, ""};
  throw InvalidInputError(fmt::format("--preset '{}': expected womens-dress, mens-jacket or trousers", name));
}

SizeChart size_chart(Database& db, const SizeChartOptions& o, const BodyFilter& filter) {
  if (!(o.primary_interval > 0)) throw InvalidInputError("--primary: the interval must be above 0 mm");
  const bool two = !o.secondary.empty();
  if (two && !(o.secondary_interval > 0)) throw InvalidInputError("--secondary: the interval must be above 0 mm");
  if (!(o.cover > 0 && o.cover <= 1)) throw InvalidInputError(fmt::format("--cover {} must be in (0, 1]", o.cover));
  std::vector<std::string> names = {o.primary};
  if (two) names.push_back(o.secondary);
  const ValueTable t = fetch_values(db, names, filter);
  SizeChart c;
  c.options = o;
  c.n = t.ids.size();
  std::map<std::pair<long, long>, Size> sizes;
  for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
    const long pk = std::lround(t.values(r, 0) / o.primary_interval);
    const long sk = two ? std::lround(t.values(r, 1) / o.secondary_interval) : 0;
    Size& s = sizes[{pk, sk}];
    if (s.count == 0) {
      s.primary_centre = double(pk) * o.primary_interval;
      s.secondary_centre = two ? double(sk) * o.secondary_interval : 0;
      s.label = two ? fmt::format("{:g}/{:g}", s.primary_centre / 10, s.secondary_centre / 10)
                    : fmt::format("{:g}", s.primary_centre / 10);
    }
    ++s.count;
    s.members.push_back(t.ids[std::size_t(r)]);
  }
  for (auto& [key, s] : sizes) {
    s.share = double(s.count) / double(c.n);
    c.sizes.push_back(std::move(s));
  }
  std::vector<std::size_t> order(c.sizes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return c.sizes[x].count > c.sizes[y].count; });
  std::size_t covered = 0;
  for (std::size_t i : order) {
    if (c.n == 0 || double(covered) >= o.cover * double(c.n) - 1e-9) break;
    c.sizes[i].in_cover = true;
    covered += c.sizes[i].count;
    ++c.cover_sizes;
  }
  c.covered_share = c.n ? double(covered) / double(c.n) : 0;
  return c;
}

modeling::FeatureModel representative_model(Database& db, const Size& size) {
  if (size.members.empty()) throw InvalidInputError("size " + size.label + " has no members");
  const Eigen::MatrixXd v = load_model_vectors(db, size.members);
  const Eigen::VectorXd mean = v.colwise().mean().transpose();
  return modeling::FeatureModel::from_vector(modeling::builtin_topology(), mean);
}

NearestResult nearest(Database& db, const std::vector<std::pair<std::string, double>>& targets, int k,
                      const BodyFilter& filter) {
  if (targets.empty()) throw InvalidInputError("nearest needs at least one target measurement (e.g. --bust-girth 920)");
  if (k < 1) throw InvalidInputError(fmt::format("-k {} must be at least 1", k));
  NearestResult out;
  for (const auto& [name, value] : targets) {
    if (!std::isfinite(value)) throw InvalidInputError(fmt::format("--{}: {} is not a number", name, value));
    out.names.push_back(name);
    out.targets.push_back(value);
  }
  const ValueTable t = fetch_values(db, out.names, filter);
  out.n = t.ids.size();
  if (out.n == 0) return out;
  for (Eigen::Index c = 0; c < t.values.cols(); ++c) {
    const double mean = t.values.col(c).mean();
    const double sd = out.n > 1 ? std::sqrt((t.values.col(c).array() - mean).square().sum() / double(out.n - 1)) : 0;
    if (!(sd > 0))
      throw InvalidInputError(fmt::format("{}: its standard deviation over the {} bodies is 0; cannot standardise",
                                          out.names[std::size_t(c)], out.n));
    out.sds.push_back(sd);
  }
  std::vector<std::pair<double, Eigen::Index>> d(out.n);
  for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
    double s = 0;
    for (Eigen::Index c = 0; c < t.values.cols(); ++c) {
      const double z = (t.values(r, c) - out.targets[std::size_t(c)]) / out.sds[std::size_t(c)];
      s += z * z;
    }
    d[std::size_t(r)] = {std::sqrt(s), r};
  }
  const std::size_t kk = std::min<std::size_t>(std::size_t(k), d.size());
  std::partial_sort(d.begin(), d.begin() + long(kk), d.end());
  Statement q = db.prepare("SELECT external_id, sex FROM subjects WHERE id = ?");
  for (std::size_t i = 0; i < kk; ++i) {
    Neighbour nb;
    nb.id = t.ids[std::size_t(d[i].second)];
    nb.distance = d[i].first;
    for (Eigen::Index c = 0; c < t.values.cols(); ++c) nb.values.push_back(t.values(d[i].second, c));
    q.reset();
    q.bind(1, nb.id);
    if (q.step()) {
      nb.external_id = q.column_text(0);
      nb.sex = q.column_text(1);
    }
    out.neighbours.push_back(std::move(nb));
  }
  return out;
}

namespace {

int authorize(void*, int action, const char* arg1, const char* arg2, const char*, const char*) {
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
      return SQLITE_OK;
    case SQLITE_FUNCTION: {
      (void)arg1;
      const std::string f = arg2 ? arg2 : "";
      return f == "load_extension" ? SQLITE_DENY : SQLITE_OK;
    }
    default:
      // INSERT, UPDATE, DELETE, CREATE/DROP/ALTER, ATTACH, DETACH, PRAGMA,
      // TRANSACTION, SAVEPOINT, ANALYZE, REINDEX, virtual tables...
      return SQLITE_DENY;
  }
}

}  // namespace

void restrict_to_reading(Database& db) {
  sqlite3_db_config(db.handle(), SQLITE_DBCONFIG_ENABLE_LOAD_EXTENSION, 0, nullptr);
  sqlite3_set_authorizer(db.handle(), authorize, nullptr);
}

SqlResult run_readonly_sql(Database& db, const std::string& sql, std::size_t max_rows) {
  if (!db.is_read_only()) throw InvalidInputError(db.name() + ": sql runs on a read-only connection only");
  restrict_to_reading(db);
  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(db.handle(), sql.c_str(), int(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> stmt(raw, sqlite3_finalize);
  if (rc == SQLITE_AUTH)
    throw InvalidInputError(fmt::format("{}: refused: {} (sql is read-only: one SELECT, no writes, "
                                        "PRAGMA, ATTACH or extensions)",
                                        db.name(), sqlite3_errmsg(db.handle())));
  if (rc != SQLITE_OK) throw InvalidInputError(fmt::format("{}: {}", db.name(), sqlite3_errmsg(db.handle())));
  if (!raw) throw InvalidInputError(db.name() + ": no SQL statement given");
  for (const char* c = tail; c && *c; ++c)
    if (!std::isspace(static_cast<unsigned char>(*c)) && *c != ';')
      throw InvalidInputError(db.name() + ": sql takes one statement");
  if (!sqlite3_stmt_readonly(raw)) throw InvalidInputError(db.name() + ": refused: the statement would write");
  SqlResult out;
  const int nc = sqlite3_column_count(raw);
  for (int i = 0; i < nc; ++i) out.columns.emplace_back(sqlite3_column_name(raw, i));
  for (;;) {
    const int s = sqlite3_step(raw);
    if (s == SQLITE_DONE) break;
    if (s != SQLITE_ROW) throw IoError(fmt::format("{}: {}", db.name(), sqlite3_errmsg(db.handle())));
    if (out.rows.size() >= max_rows) {
      out.truncated = true;
      break;
    }
    std::vector<nlohmann::json> row;
    for (int i = 0; i < nc; ++i) {
      switch (sqlite3_column_type(raw, i)) {
        case SQLITE_NULL: row.emplace_back(nullptr); break;
        case SQLITE_INTEGER: row.emplace_back(static_cast<std::int64_t>(sqlite3_column_int64(raw, i))); break;
        case SQLITE_FLOAT: row.emplace_back(sqlite3_column_double(raw, i)); break;
        case SQLITE_BLOB: row.emplace_back(fmt::format("<blob {} bytes>", sqlite3_column_bytes(raw, i))); break;
        default: {
          const auto* txt = reinterpret_cast<const char*>(sqlite3_column_text(raw, i));
          row.emplace_back(std::string(txt ? txt : "", std::size_t(sqlite3_column_bytes(raw, i))));
        }
      }
    }
    out.rows.push_back(std::move(row));
  }
  return out;
}

}  // namespace sartor::db
