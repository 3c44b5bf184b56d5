#include "modeling/synth/population.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>

#include <Eigen/Cholesky>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "modeling/core/errors.h"
#include "modeling/core/resources.h"

namespace sartor::modeling {

namespace {

using nlohmann::json;

constexpr const char* kFormat = "sartor-population/1";
constexpr const char* kModelNote =
    "log-normal per sex: mean_log and cov_log are the mean and covariance of the natural "
    "log of each variable; cov_log_lower lists the lower triangle row by row (row i has "
    "i + 1 entries); min and max are the observed ranges in the variable's own units "
    "(lengths mm, weightkg kg, age years)";

// Columns of the ANSUR II files that are not body measurements. Heightin and
// Weightlbs are self-reported (data/README): they must not enter the summary.
constexpr std::array<std::string_view, 14> kNonMeasurementColumns{
    "subjectid", "Gender",      "Date",   "Installation",          "Component",
    "Branch",    "PrimaryMOS",  "SubjectsBirthLocation",           "SubjectNumericRace",
    "Ethnicity", "DODRace",     "WritingPreference",               "Heightin",
    "Weightlbs"};

bool is_measurement_column(std::string_view name) {
  return std::find(kNonMeasurementColumns.begin(), kNonMeasurementColumns.end(), name) ==
         kNonMeasurementColumns.end();
}

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

// One CSV record (RFC 4180 quoting, no embedded newlines: ANSUR rows are one per line).
std::vector<std::string> split_csv(std::string_view line, const std::string& where) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(std::move(field));
      field.clear();
    } else {
      field += c;
    }
  }
  if (quoted) throw IoError(where + ": unterminated quoted field");
  fields.push_back(std::move(field));
  return fields;
}

std::optional<double> parse_number(std::string_view text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.front()))) text.remove_prefix(1);
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.remove_suffix(1);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::nullopt;
  double value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
    return std::nullopt;
  return value;
}

// The summary keeps ~6 significant digits: enough for any use of a mean and a
// covariance estimated from ~2,000 people, and it keeps the committed file small.
double round6(double x) {
  if (!std::isfinite(x) || x == 0) return x;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return std::strtod(buf, nullptr);
}

std::string number_text(double x, const std::string& what) {
  if (!std::isfinite(x)) throw InvalidInputError("population summary: " + what + " is not finite");
  return json(round6(x)).dump();
}

template <class Vec>
std::string array_text(const Vec& v, const std::string& what) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(v.size()); ++i) {
    if (i) out += ',';
    out += number_text(v[i], what);
  }
  return out + "]";
}

std::string distribution_text(const SexDistribution& d, const std::string& sex) {
  const auto k = static_cast<Eigen::Index>(d.names.size());
  if (d.mean_log.size() != k || d.min.size() != k || d.max.size() != k ||
      d.cov_log.rows() != k || d.cov_log.cols() != k)
    throw InvalidInputError(fmt::format(
        "population summary: {} has {} names but mean/min/max/cov of other sizes", sex, k));
  std::string out = "  \"" + sex + "\": {\n";
  out += "    \"subjects\": " + std::to_string(d.subjects) + ",\n";
  out += "    \"names\": " + json(d.names).dump() + ",\n";
  out += "    \"mean_log\": " + array_text(d.mean_log, sex + " mean_log") + ",\n";
  out += "    \"min\": " + array_text(d.min, sex + " min") + ",\n";
  out += "    \"max\": " + array_text(d.max, sex + " max") + ",\n";
  out += "    \"cov_log_lower\": [\n";
  for (Eigen::Index i = 0; i < k; ++i) {
    out += "      " + array_text(d.cov_log.row(i).head(i + 1), sex + " cov_log");
    out += i + 1 < k ? ",\n" : "\n";
  }
  out += "    ]\n  }";
  return out;
}

Eigen::VectorXd vector_from_json(const json& j, Eigen::Index k, const std::string& what) {
  if (!j.is_array() || static_cast<Eigen::Index>(j.size()) != k)
    throw IoError(fmt::format("population summary: {} must be an array of {} numbers", what, k));
  Eigen::VectorXd v(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    const json& x = j[static_cast<std::size_t>(i)];
    if (!x.is_number())
      throw IoError(fmt::format("population summary: {}[{}] is not a number", what, i));
    v[i] = x.get<double>();
  }
  return v;
}

SexDistribution distribution_from_json(const json& root, const std::string& sex) {
  if (!root.contains(sex) || !root[sex].is_object())
    throw IoError("population summary: no '" + sex + "' object");
  const json& j = root[sex];
  for (const char* key : {"subjects", "names", "mean_log", "min", "max", "cov_log_lower"})
    if (!j.contains(key)) throw IoError("population summary: " + sex + " has no '" + key + "'");
  SexDistribution d;
  if (!j["subjects"].is_number_integer() || j["subjects"].get<long long>() < 0)
    throw IoError("population summary: " + sex + " subjects must be a count");
  d.subjects = j["subjects"].get<int>();
  if (!j["names"].is_array() || j["names"].empty())
    throw IoError("population summary: " + sex + " names must be a non-empty array");
  std::set<std::string> seen;
  for (const json& name : j["names"]) {
    if (!name.is_string()) throw IoError("population summary: " + sex + " names must be strings");
    if (!seen.insert(name.get<std::string>()).second)
      throw IoError("population summary: " + sex + " names '" + name.get<std::string>() +
                    "' twice");
    d.names.push_back(name.get<std::string>());
  }
  const auto k = static_cast<Eigen::Index>(d.names.size());
  d.mean_log = vector_from_json(j["mean_log"], k, sex + " mean_log");
  d.min = vector_from_json(j["min"], k, sex + " min");
  d.max = vector_from_json(j["max"], k, sex + " max");
  const json& rows = j["cov_log_lower"];
  if (!rows.is_array() || static_cast<Eigen::Index>(rows.size()) != k)
    throw IoError(fmt::format("population summary: {} cov_log_lower must have {} rows", sex, k));
  d.cov_log.resize(k, k);
  for (Eigen::Index i = 0; i < k; ++i) {
    Eigen::VectorXd row =
        vector_from_json(rows[static_cast<std::size_t>(i)], i + 1,
                         fmt::format("{} cov_log_lower[{}]", sex, i));
    for (Eigen::Index c = 0; c <= i; ++c) d.cov_log(i, c) = d.cov_log(c, i) = row[c];
    if (!(d.cov_log(i, i) > 0))
      throw IoError(fmt::format("population summary: {} variance of '{}' is not positive", sex,
                                d.names[static_cast<std::size_t>(i)]));
  }
  return d;
}

SexDistribution fit_one(const std::vector<Person>& people, Sex sex,
                        const std::vector<std::string>& names) {
  const std::string sex_name = to_string(sex);
  const auto n = static_cast<Eigen::Index>(people.size());
  const auto k = static_cast<Eigen::Index>(names.size());
  if (n < 2)
    throw InvalidInputError(fmt::format(
        "fit_population: {} {} people; a covariance needs at least 2", n, sex_name));
  Eigen::MatrixXd logs(n, k);
  SexDistribution d;
  d.names = names;
  d.subjects = static_cast<int>(n);
  d.min = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
  d.max = Eigen::VectorXd::Constant(k, -std::numeric_limits<double>::infinity());
  for (Eigen::Index r = 0; r < n; ++r) {
    const Person& p = people[static_cast<std::size_t>(r)];
    if (p.sex != sex)
      throw InvalidInputError(fmt::format("fit_population: person '{}' is {} among the {} people",
                                          p.id, to_string(p.sex), sex_name));
    for (Eigen::Index c = 0; c < k; ++c) {
      const std::string& name = names[static_cast<std::size_t>(c)];
      auto it = p.values.find(name);
      if (it == p.values.end())
        throw InvalidInputError(
            fmt::format("fit_population: {} person '{}' has no '{}'", sex_name, p.id, name));
      const double v = it->second;
      if (!(v > 0) || !std::isfinite(v))
        throw InvalidInputError(fmt::format(
            "fit_population: {} person '{}' has {} = {}; a log-normal fit needs positive values",
            sex_name, p.id, name, v));
      logs(r, c) = std::log(v);
      d.min[c] = std::min(d.min[c], v);
      d.max[c] = std::max(d.max[c], v);
    }
  }
  d.mean_log = logs.colwise().mean().transpose();
  Eigen::MatrixXd centered = logs.rowwise() - d.mean_log.transpose();
  d.cov_log = (centered.transpose() * centered) / static_cast<double>(n - 1);
  return d;
}

// Regularized upper incomplete gamma Q(a, x), by its series below a + 1 and its
// continued fraction above (the classical Numerical Recipes split).
double gamma_q(double a, double x) {
  if (x <= 0) return 1.0;
  const double log_prefix = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return std::max(0.0, 1.0 - sum * std::exp(log_prefix));
  }
  // Lentz's method for the continued fraction.
  constexpr double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, dd = 1 / b, h = dd;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    dd = an * dd + b;
    if (std::abs(dd) < tiny) dd = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    dd = 1 / dd;
    const double delta = dd * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return std::exp(log_prefix) * h;
}

// The squared radius beyond which a draw is rejected. A k-variable draw's squared
// Mahalanobis distance is chi-square with k degrees of freedom (mean k), so a bare
// cut at max_mahalanobis^2 would reject almost every draw of a 94-variable body.
// max_mahalanobis is read as "as rare as a one-variable draw beyond that many
// standard deviations": the radius has the chi-square tail probability of the
// two-sided normal tail erfc(m / sqrt 2). For k = 1 it is exactly m^2.
double rejection_radius2(int k, double max_mahalanobis) {
  if (std::isinf(max_mahalanobis)) return std::numeric_limits<double>::infinity();
  if (k == 1) return max_mahalanobis * max_mahalanobis;
  const double tail = std::erfc(max_mahalanobis / std::sqrt(2.0));
  if (!(tail > 0)) return std::numeric_limits<double>::infinity();
  const double a = 0.5 * k;
  auto q = [&](double r2) { return gamma_q(a, 0.5 * r2); };
  double lo = 0, hi = k + max_mahalanobis * max_mahalanobis;
  while (q(hi) > tail) {
    lo = hi;
    hi *= 2;
  }
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (q(mid) > tail ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Standard normal draws by Box-Muller on mt19937_64's fully specified bit stream:
// std::normal_distribution's algorithm differs between standard libraries, and a
// seed must give the same people everywhere.
class NormalStream {
 public:
  explicit NormalStream(std::mt19937_64& rng) : rng_(rng) {}
  double next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log(u1) is finite
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double t = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(t);
    has_spare_ = true;
    return r * std::cos(t);
  }

 private:
  double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  std::mt19937_64& rng_;
  double spare_ = 0;
  bool has_spare_ = false;
};

Eigen::MatrixXd cholesky_factor(const Eigen::MatrixXd& cov, const std::string& sex) {
  Eigen::LLT<Eigen::MatrixXd> llt(cov);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  // A covariance rounded to 6 digits can lose positive definiteness when the
  // variables are nearly collinear; a ridge far below any variance restores it.
  const double scale = cov.diagonal().mean();
  for (double ridge = 1e-12; ridge <= 1e-3; ridge *= 10) {
    Eigen::MatrixXd c = cov;
    c.diagonal().array() += ridge * scale;
    llt.compute(c);
    if (llt.info() == Eigen::Success) return llt.matrixL();
  }
  throw SolverError("sample_people: the " + sex +
                    " covariance is not positive definite, even with a ridge");
}

}  // namespace

std::string to_string(Sex sex) { return sex == Sex::female ? "female" : "male"; }

Sex parse_sex(const std::string& text) {
  const std::string t = lower(text);
  if (t == "female" || t == "f") return Sex::female;
  if (t == "male" || t == "m") return Sex::male;
  throw InvalidInputError("sex must be female or male (f/m), not '" + text + "'");
}

std::vector<Person> read_ansur(const std::filesystem::path& dir, Sex sex) {
  const auto path = dir / ("ansur2_" + to_string(sex) + "_train.csv");
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw IoError(file + ": cannot open the ANSUR II file");

  std::string line;
  if (!std::getline(in, line)) throw IoError(file + ":1: empty file, expected a header row");
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 byte order mark
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::vector<std::string> header = split_csv(line, file + ":1");

  int id_col = -1, gender_col = -1;
  struct Column {
    std::size_t index;
    std::string name;  // as stored in Person::values
    double scale;
  };
  std::vector<Column> columns;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string& h = header[i];
    if (h.empty()) throw IoError(fmt::format("{}:1: column {} has no name", file, i + 1));
    if (!seen.insert(h).second) throw IoError(fmt::format("{}:1: column '{}' twice", file, h));
    if (h == "subjectid") id_col = static_cast<int>(i);
    if (h == "Gender") gender_col = static_cast<int>(i);
    if (!is_measurement_column(h)) continue;
    // The file gives weight in tenths of a kilogram (data/README: 855 = 85.5 kg).
    if (h == "weightkg") columns.push_back({i, h, 0.1});
    else if (h == "Age") columns.push_back({i, "age", 1.0});
    else columns.push_back({i, h, 1.0});
  }
  if (id_col < 0) throw IoError(file + ":1: no 'subjectid' column");
  if (columns.empty()) throw IoError(file + ":1: no measurement columns");

  std::vector<Person> people;
  std::set<std::string> ids;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::string where = fmt::format("{}:{}", file, line_no);
    const std::vector<std::string> fields = split_csv(line, where);
    if (fields.size() != header.size())
      throw IoError(fmt::format("{}: {} fields, the header has {}", where, fields.size(),
                                header.size()));
    Person p;
    p.sex = sex;
    p.id = fields[static_cast<std::size_t>(id_col)];
    if (p.id.empty()) throw IoError(where + ": empty subjectid");
    if (!ids.insert(p.id).second) throw IoError(where + ": subjectid " + p.id + " twice");
    if (gender_col >= 0) {
      const std::string g = lower(fields[static_cast<std::size_t>(gender_col)]);
      if (!g.empty() && g != to_string(sex))
        throw IoError(fmt::format("{}: Gender is '{}' in the {} file", where,
                                  fields[static_cast<std::size_t>(gender_col)], to_string(sex)));
    }
    for (const Column& c : columns) {
      const std::string& text = fields[c.index];
      auto value = parse_number(text);
      if (!value)
        throw IoError(fmt::format("{}: column '{}' is '{}', not a number", where,
                                  header[c.index], text));
      p.values[c.name] = *value * c.scale;
    }
    people.push_back(std::move(p));
  }
  if (in.bad()) throw IoError(file + ": read error");
  if (people.empty()) throw IoError(file + ": no subjects after the header");
  return people;
}

PopulationModel fit_population(const std::vector<Person>& female,
                               const std::vector<Person>& male,
                               const std::vector<std::string>& names,
                               const std::string& provenance) {
  if (names.empty()) throw InvalidInputError("fit_population: no variable names given");
  std::set<std::string> seen;
  for (const auto& n : names)
    if (!seen.insert(n).second) throw InvalidInputError("fit_population: '" + n + "' named twice");
  PopulationModel model;
  model.female = fit_one(female, Sex::female, names);
  model.male = fit_one(male, Sex::male, names);
  model.provenance = provenance;
  return model;
}

std::string population_to_json(const PopulationModel& model) {
  // Written by hand around nlohmann's number and string formatting so that each
  // covariance row is one line: the committed file stays readable in a diff.
  std::string out = "{\n";
  out += "  \"format\": " + json(kFormat).dump() + ",\n";
  out += "  \"provenance\": " + json(model.provenance).dump() + ",\n";
  out += "  \"model\": " + json(kModelNote).dump() + ",\n";
  out += distribution_text(model.female, "female") + ",\n";
  out += distribution_text(model.male, "male") + "\n}\n";
  return out;
}

PopulationModel population_from_json(const std::string& text) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    throw IoError(std::string("population summary: not valid JSON: ") + e.what());
  }
  if (!root.is_object()) throw IoError("population summary: not a JSON object");
  if (!root.contains("format") || root["format"] != kFormat)
    throw IoError(std::string("population summary: 'format' must be \"") + kFormat + "\"");
  PopulationModel model;
  try {
    if (root.contains("provenance")) {
      if (!root["provenance"].is_string())
        throw IoError("population summary: 'provenance' must be text");
      model.provenance = root["provenance"].get<std::string>();
    }
    model.female = distribution_from_json(root, "female");
    model.male = distribution_from_json(root, "male");
  } catch (const json::exception& e) {
    throw IoError(std::string("population summary: ") + e.what());
  }
  return model;
}

const PopulationModel& builtin_population() {
  static const PopulationModel model = [] {
    const char* name = "data/ansur2_population.json";
    try {
      return population_from_json(std::string(resource(name)));
    } catch (const IoError& e) {
      throw IoError(std::string("built-in ") + name + ": " + e.what());
    }
  }();
  return model;
}

std::vector<Person> sample_people(const PopulationModel& model, Sex sex, int count,
                                  std::uint64_t seed, double max_mahalanobis) {
  if (count < 0) throw InvalidInputError("Violated constraint: sample_people count >= 0");
  if (!(max_mahalanobis > 0))
    throw InvalidInputError("Violated constraint: sample_people max_mahalanobis > 0");
  const SexDistribution& d = model.of(sex);
  const std::string sex_name = to_string(sex);
  const auto k = static_cast<Eigen::Index>(d.names.size());
  if (k == 0) throw InvalidInputError("sample_people: the summary has no " + sex_name + " variables");
  if (d.mean_log.size() != k || d.cov_log.rows() != k || d.cov_log.cols() != k)
    throw InvalidInputError("sample_people: the " + sex_name +
                            " mean and covariance do not match its names");

  const Eigen::MatrixXd L = cholesky_factor(d.cov_log, sex_name);
  const double radius2 = rejection_radius2(static_cast<int>(k), max_mahalanobis);

  // Seed and sex through seed_seq (fully specified by the standard), so nearby seeds
  // and the two sexes give unrelated streams.
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(sex == Sex::female ? 0x5eed0f : 0x5eed0a)};
  std::mt19937_64 rng(seq);
  NormalStream normal(rng);

  constexpr int kMaxTries = 1'000'000;
  std::vector<Person> people;
  people.reserve(static_cast<std::size_t>(count));
  Eigen::VectorXd z(k);
  for (int i = 0; i < count; ++i) {
    // x = mean + L z has squared Mahalanobis distance |z|^2.
    int tries = 0;
    do {
      if (++tries > kMaxTries)
        throw SolverError(fmt::format(
            "sample_people: no draw within max_mahalanobis = {} after {} tries", max_mahalanobis,
            kMaxTries));
      for (Eigen::Index j = 0; j < k; ++j) z[j] = normal.next();
    } while (z.squaredNorm() > radius2);
    const Eigen::VectorXd x = d.mean_log + L * z;
    Person p;
    p.sex = sex;
    p.id = fmt::format("synth-{}-{}-{:06d}", sex_name, seed, i);
    for (Eigen::Index j = 0; j < k; ++j) p.values[d.names[static_cast<std::size_t>(j)]] = std::exp(x[j]);
    people.push_back(std::move(p));
  }
  return people;
}

}  // namespace sartor::modeling
