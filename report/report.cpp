#include "report/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>

#include "db/store.h"
#include "modeling/body/build_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/garment/make_garment.h"
#include "modeling/synth/population.h"
#include "surrogate/generate.h"
#include "surrogate/surrogate.h"

namespace sartor::report {
namespace {

using json = nlohmann::json;
using modeling::escape_html;

// The measurements drawn as histograms, with their bin widths (mm).
constexpr std::array<std::pair<const char*, double>, 4> kHistograms{
    {{"stature", 20}, {"bust_girth", 20}, {"waist_girth", 20}, {"hip_girth", 20}}};
// The made-to-measure inputs taken from the medians when none are given.
constexpr std::array<const char*, 4> kMedianInputs{"stature", "bust_girth", "waist_girth", "hip_girth"};
// Sexes in the order the page lists them.
constexpr std::array<const char*, 3> kSexes{"female", "male", "unknown"};
// Per-sex plot colours (female, male, unknown).
constexpr std::array<const char*, 3> kSexColours{"#c0567a", "#3f73b5", "#7d7d7d"};

double parse_number(const std::string& text, bool* ok) {
  double v = 0;
  const auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  *ok = res.ec == std::errc() && res.ptr == text.data() + text.size() && std::isfinite(v);
  return v;
}

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return {};
  const auto b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

std::pair<std::string, double> parse_dimension(const std::string& text, const std::string& item) {
  const auto colon = item.find(':');
  if (colon == std::string::npos)
    throw InvalidInputError(fmt::format(
        "--chart '{}': expected a preset (womens-dress, mens-jacket, trousers) or "
        "PRIMARY:MM[,SECONDARY:MM], e.g. bust_girth:40,hip_girth:40",
        text));
  const std::string name = trim(item.substr(0, colon)), num = trim(item.substr(colon + 1));
  if (modeling::builtin_catalogue().find(name) < 0)
    throw InvalidInputError(
        fmt::format("--chart '{}': unknown measurement '{}' (see sartor catalogue)", text, name));
  bool ok = false;
  const double v = parse_number(num, &ok);
  if (!ok || !(v > 0))
    throw InvalidInputError(
        fmt::format("--chart '{}': the interval '{}' is not a positive number of mm", text, num));
  return {name, v};
}

// ---- numbers for axes ---------------------------------------------------------

// About `n` round tick values covering [lo, hi].
std::vector<double> ticks(double lo, double hi, int n) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (const double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> out;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) out.push_back(t);
  return out;
}

std::string num(double v) { return fmt::format("{:g}", std::round(v * 10) / 10); }

std::string plot_background() {
  return fmt::format("#{:02x}{:02x}{:02x}", kPlotBackground[0], kPlotBackground[1], kPlotBackground[2]);
}

// A linear map from data to pixels.
struct Axis {
  double lo, hi, p0, p1;
  double operator()(double v) const { return p0 + (v - lo) / (hi - lo) * (p1 - p0); }
};

// Frame, ticks and labels of a plot area [x.p0, x.p1] by [y.p1, y.p0] (y grows up).
std::string svg_axes(const Axis& x, const Axis& y, const std::string& x_label, const std::string& y_label,
                     bool integer_y) {
  std::string s = fmt::format(
      "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" stroke=\"#999\"/>\n",
      x.p0, y.p1, x.p1 - x.p0, y.p0 - y.p1, plot_background());
  for (const double t : ticks(x.lo, x.hi, 6))
    s += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#999\"/>"
        "<text x=\"{0:.1f}\" y=\"{3:.1f}\" text-anchor=\"middle\">{4}</text>\n",
        x(t), y.p0, y.p0 + 4, y.p0 + 16, num(t));
  for (const double t : ticks(y.lo, y.hi, 5)) {
    if (integer_y && std::abs(t - std::round(t)) > 1e-9) continue;
    s += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#999\"/>"
        "<text x=\"{3:.1f}\" y=\"{4:.1f}\" text-anchor=\"end\">{5}</text>\n",
        x.p0 - 4, y(t), x.p0, x.p0 - 6, y(t) + 4, num(t));
  }
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n", (x.p0 + x.p1) / 2,
                   y.p0 + 32, escape_html(x_label));
  s += fmt::format(
      "<text transform=\"translate({:.1f},{:.1f}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
      x.p0 - 40, (y.p0 + y.p1) / 2, escape_html(y_label));
  return s;
}

std::string svg_open(int w, int h, const std::string& id, const std::string& title) {
  return fmt::format(
      "<svg class=\"sartor-plot\" id=\"{}\" width=\"{}\" height=\"{}\" "
      "viewBox=\"0 0 {} {}\" font-size=\"12\" font-family=\"system-ui, sans-serif\">\n"
      "<text x=\"{}\" y=\"16\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n",
      id, w, h, w, h, w / 2, escape_html(title));
}

// Overlaid per-sex histograms of one measurement from the data document's entry.
std::string svg_histogram(const json& h, const std::string& id) {
  const int w = 460, ht = 270;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  double top = 1;
  const double bin = h["bin"];
  for (const auto& s : h["sexes"]) {
    const auto& starts = s["lo"];
    if (starts.empty()) continue;
    lo = std::min(lo, starts.front().get<double>());
    hi = std::max(hi, starts.back().get<double>() + bin);
    for (const auto& c : s["counts"]) top = std::max(top, c.get<double>());
  }
  std::string svg = svg_open(w, ht, id, h["name"].get<std::string>());
  if (!std::isfinite(lo)) {
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">no values</text></svg>\n", w / 2, ht / 2);
    return svg;
  }
  const Axis x{lo, hi, 56, double(w - 18)}, y{0, top * 1.25, double(ht - 44), 28};
  svg += svg_axes(x, y, h["name"].get<std::string>() + " (mm)", "bodies", true);
  double legend_y = 34;
  for (const auto& s : h["sexes"]) {
    const std::string sex = s["sex"];
    const std::size_t k = std::size_t(std::find(kSexes.begin(), kSexes.end(), sex) - kSexes.begin());
    const char* colour = kSexColours[std::min<std::size_t>(k, kSexColours.size() - 1)];
    for (std::size_t i = 0; i < s["lo"].size(); ++i) {
      const double a = s["lo"][i], c = s["counts"][i];
      if (c <= 0) continue;
      svg += fmt::format(
          "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" fill-opacity=\"0.6\">"
          "<title>{}: {}-{} mm: {}</title></rect>\n",
          x(a) + 0.5, y(c), std::max(0.5, x(a + bin) - x(a) - 1), y(0) - y(c), colour, sex, num(a), num(a + bin),
          num(c));
    }
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"10\" height=\"10\" fill=\"{}\" fill-opacity=\"0.6\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\">{} (n = {}, median {})</text>\n",
        x.p0 + 8, legend_y, colour, x.p0 + 22, legend_y + 9, sex, s["n"].get<std::size_t>(),
        s["median"].is_null() ? std::string("-") : num(s["median"].get<double>()));
    legend_y += 15;
  }
  return svg + "</svg>\n";
}

// Scatter of the chart's two control dimensions over its size cells.
std::string svg_scatter(const json& chart, const json& scatter) {
  const int w = 940, ht = 600;
  const double pi = chart["primary_interval"], si = chart["secondary_interval"];
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : chart["sizes"]) {
    const double pc = s["primary_centre"], sc = s["secondary_centre"];
    xlo = std::min(xlo, pc - pi / 2), xhi = std::max(xhi, pc + pi / 2);
    ylo = std::min(ylo, sc - si / 2), yhi = std::max(yhi, sc + si / 2);
  }
  const std::string title = fmt::format("{} by {}: {} bodies, {} sizes cover {:.1f}%",
                                        chart["secondary"].get<std::string>(), chart["primary"].get<std::string>(),
                                        chart["n"].get<std::size_t>(), chart["cover_sizes"].get<std::size_t>(),
                                        100 * chart["covered_share"].get<double>());
  std::string svg = svg_open(w, ht, "sartor-scatter", title);
  const double xpad = 0.3 * pi, ypad = 0.3 * si;
  const Axis x{xlo - xpad, xhi + xpad, 64, double(w - 12)}, y{ylo - ypad, yhi + ypad, double(ht - 46), 28};
  svg += svg_axes(x, y, chart["primary"].get<std::string>() + " (mm)",
                  chart["secondary"].get<std::string>() + " (mm)", false);
  std::string labels;  // over the points, so dense charts stay readable
  for (const auto& s : chart["sizes"]) {
    const double pc = s["primary_centre"], sc = s["secondary_centre"];
    const bool in = s["in_cover"];
    const double x0 = x(pc - pi / 2), x1 = x(pc + pi / 2), y0 = y(sc + si / 2), y1 = y(sc - si / 2);
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" stroke=\"#8a8a8a\" "
        "stroke-width=\"0.8\"><title>{}: {} bodies</title></rect>\n",
        x0, y0, x1 - x0, y1 - y0, in ? "#dbe7f5" : "#f1eee4", s["size"].get<std::string>(),
        s["count"].get<std::size_t>());
    const double fs = std::clamp((x1 - x0) / 5.0, 7.0, 12.0);
    labels += fmt::format(
        "<text x=\"{0:.1f}\" y=\"{1:.1f}\" text-anchor=\"middle\" font-size=\"{2:.1f}\" fill=\"#333\">{3}</text>"
        "<text x=\"{0:.1f}\" y=\"{4:.1f}\" text-anchor=\"middle\" font-size=\"{2:.1f}\" fill=\"#333\" "
        "font-weight=\"{5}\">{6:.1f}%</text>\n",
        (x0 + x1) / 2, (y0 + y1) / 2 - 1, fs, s["size"].get<std::string>(), (y0 + y1) / 2 + fs,
        in ? "bold" : "normal", 100 * s["share"].get<double>());
  }
  for (const auto& p : scatter["points"])
    svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"#1d3f6e\" fill-opacity=\"0.75\"/>\n",
                       x(p[0].get<double>()), y(p[1].get<double>()));
  return svg + labels + "</svg>\n";
}

// ---- gathering ------------------------------------------------------------------

std::string age_band(const std::optional<double>& age) {
  if (!age) return "unknown";
  if (*age < 20) return "under 20";
  if (*age >= 60) return "60 and over";
  const int lo = int(std::floor(*age / 10)) * 10;
  return fmt::format("{}-{}", lo, lo + 9);
}

const std::vector<std::string>& age_bands() {
  static const std::vector<std::string> bands{"under 20", "20-29", "30-39", "40-49",
                                              "50-59",    "60 and over", "unknown"};
  return bands;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

json population_json(db::Database& db, std::vector<std::string>* sexes_present) {
  const auto bodies = db::list_bodies(db);
  json counts = json::object();
  std::map<std::string, std::size_t> totals;
  for (const char* sex : kSexes) {
    counts[sex] = json::object();
    for (const auto& band : age_bands()) counts[sex][band] = 0;
  }
  for (const auto& b : bodies) {
    const std::string sex = std::find(kSexes.begin(), kSexes.end(), b.subject.sex) != kSexes.end()
                                ? b.subject.sex
                                : std::string("unknown");
    counts[sex][age_band(b.subject.age)] = counts[sex][age_band(b.subject.age)].get<std::size_t>() + 1;
    ++totals[sex];
  }
  json by_sex = json::object();
  for (const char* sex : kSexes) {
    by_sex[sex] = totals[sex];
    if (totals[sex] > 0) sexes_present->push_back(sex);
  }
  return {{"bodies", bodies.size()}, {"by_sex", by_sex}, {"age_bands", age_bands()}, {"by_sex_and_age", counts}};
}

json histograms_json(db::Database& db, const std::vector<std::string>& sexes) {
  json out = json::array();
  for (const auto& [name, bin] : kHistograms) {
    json h{{"name", name}, {"bin", bin}, {"sexes", json::array()}};
    for (const auto& sex : sexes) {
      const db::ValueTable t = db::fetch_values(db, {name}, {.sex = sex});
      std::vector<double> v(t.values.data(), t.values.data() + t.values.rows());
      const db::Histogram hist = db::make_histogram(name, v, bin);
      const double med = median_of(v);
      h["sexes"].push_back({{"sex", sex},
                            {"n", hist.n},
                            {"median", std::isfinite(med) ? json(med) : json(nullptr)},
                            {"lo", hist.lo},
                            {"counts", hist.counts}});
    }
    out.push_back(h);
  }
  return out;
}

json chart_json(const ChartChoice& choice, const db::SizeChart& chart) {
  const auto& o = chart.options;
  json sizes = json::array();
  for (const auto& s : chart.sizes) {
    json j{{"size", s.label},
           {"primary_centre", s.primary_centre},
           {"primary_range", {s.primary_centre - o.primary_interval / 2, s.primary_centre + o.primary_interval / 2}},
           {"count", s.count},
           {"share", s.share},
           {"in_cover", s.in_cover}};
    j["secondary_centre"] = s.secondary_centre;
    if (!o.secondary.empty())
      j["secondary_range"] = {s.secondary_centre - o.secondary_interval / 2,
                              s.secondary_centre + o.secondary_interval / 2};
    sizes.push_back(j);
  }
  // The table lists the sizes largest first with the running share: where it
  // passes the cover is how many sizes a range needs.
  std::vector<std::size_t> order(chart.sizes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return chart.sizes[a].count > chart.sizes[b].count; });
  double cumulative = 0;
  json table = json::array();
  for (const std::size_t i : order) {
    cumulative += chart.sizes[i].share;
    sizes[i]["cumulative_share"] = cumulative;
    table.push_back(i);
  }
  return {{"name", choice.name},
          {"sex", choice.sex},
          {"primary", o.primary},
          {"primary_interval", o.primary_interval},
          {"secondary", o.secondary},
          {"secondary_interval", o.secondary.empty() ? 0.0 : o.secondary_interval},
          {"cover", o.cover},
          {"n", chart.n},
          {"cover_sizes", chart.cover_sizes},
          {"covered_share", chart.covered_share},
          {"sizes", sizes},
          {"table_order", table}};
}

std::optional<surrogate::Surrogate> stored_surrogate(db::Database& db, const std::string& db_label,
                                                     const std::string& sex) {
  const auto rec = db::get_surrogate(db, sex);
  if (!rec) return std::nullopt;
  json doc;
  try {
    doc = json::parse(rec->model_json);
  } catch (const std::exception& e) {
    throw InvalidInputError(fmt::format("{}: the stored {} surrogate is not JSON ({})", db_label, sex, e.what()));
  }
  for (auto& m : surrogate::surrogates_from_json(doc, db_label))
    if (modeling::to_string(m.sex()) == sex) return std::move(m);
  return std::nullopt;
}

// The made-to-measure panel: fills report.made_to_measure and returns its JSON
// entry, or says why there is none.
json made_to_measure(db::Database& db, const std::string& db_label, const ReportOptions& opts,
                     const std::string& sex, Report& report) {
  const bool required = opts.require_made_to_measure || !opts.measure.empty();
  json out{{"sex", sex}, {"status", "ok"}};
  auto missing = [&](const std::string& why) {
    out["status"] = "missing";
    out["message"] = why;
    report.warnings.push_back(why);
    return out;
  };
  std::map<std::string, double> given = opts.measure;
  if (given.empty()) {
    for (const char* name : kMedianInputs) {
      const db::ValueTable t = db::fetch_values(db, {name}, {.sex = sex});
      const double m = median_of(std::vector<double>(t.values.data(), t.values.data() + t.values.rows()));
      if (std::isfinite(m)) given[name] = m;
    }
    out["inputs_from"] = "medians";
  } else {
    out["inputs_from"] = "given";
  }
  out["given"] = given;
  const auto s = stored_surrogate(db, db_label, sex);
  if (!s) {
    const std::string why = fmt::format("{}: no {} surrogate stored (run `sartor train --db {}`), so the report has "
                                        "no made-to-measure body",
                                        db_label, sex, db_label);
    if (required) throw InvalidInputError(why);
    return missing(why);
  }
  if (given.empty()) {
    const std::string why = fmt::format("{}: no {} bodies to take median measurements from", db_label, sex);
    if (required) throw InvalidInputError(why);
    return missing(why);
  }
  surrogate::GenerateResult g;
  modeling::Garment dress;
  try {
    g = surrogate::generate(*s, given);
    dress = modeling::make_garment(g.model, {.type = modeling::GarmentType::dress});
  } catch (const InvalidInputError& e) {
    if (required) throw InvalidInputError(fmt::format("{}: made-to-measure body: {}", db_label, e.what()));
    return missing(fmt::format("{}: no made-to-measure body: {}", db_label, e.what()));
  } catch (const SolverError& e) {
    if (required) throw SolverError(fmt::format("{}: made-to-measure body: {}", db_label, e.what()));
    return missing(fmt::format("{}: no made-to-measure body: {}", db_label, e.what()));
  }
  const modeling::TriMesh body = modeling::build_mesh(g.model);
  report.made_to_measure = {{"made-to-measure body", body, -1, 0},
                            {"the same body", body, 0, 0},
                            {"dress", dress.stitched, 0, 1}};
  json measured = json::object();
  for (const auto& v : g.values)
    if (std::isfinite(v.value)) {
      json e{{"value", v.value}, {"given", v.is_given}};
      if (!v.is_given && std::isfinite(v.lower)) e["interval95"] = {v.lower, v.upper};
      measured[v.name] = e;
    }
  json girths = json::array();
  for (const auto& c : dress.girths)
    girths.push_back({{"level", c.level}, {"body", c.body}, {"ease", c.ease}, {"garment", c.garment}});
  out["measured"] = measured;
  out["max_input_error_mm"] = g.max_input_error_mm;
  out["garment"] = {{"type", "dress"}, {"pieces", dress.pieces.size()}, {"girths", girths}};
  return out;
}

// ---- the page -----------------------------------------------------------------------

constexpr std::string_view kReportStyle = R"CSS(
h2 { font-size: 17px; margin: 22px 0 8px; border-bottom: 1px solid #ddd; padding-bottom: 3px; }
table.sartor-table { border-collapse: collapse; font-size: 13px; margin: 4px 0 10px; }
table.sartor-table th, table.sartor-table td { border: 1px solid #ddd; padding: 2px 8px; text-align: right; }
table.sartor-table th:first-child, table.sartor-table td:first-child { text-align: left; }
table.sartor-table tr.in-cover td { background: #eef4fb; }
.sartor-plots { display: flex; flex-wrap: wrap; gap: 8px; }
.sartor-note { background: #fff6e0; border: 1px solid #e4c77a; padding: 6px 10px; max-width: 940px; }
.sartor-meta { color: #555; font-size: 13px; }
)CSS";

std::string pct(double share) { return fmt::format("{:.1f}%", 100 * share); }

std::string population_html(const json& pop, const std::vector<std::string>& sexes) {
  std::string h = "<table class=\"sartor-table\" id=\"sartor-population\">\n<tr><th>age band</th>";
  for (const auto& s : sexes) h += "<th>" + escape_html(s) + "</th>";
  h += "<th>all</th></tr>\n";
  for (const std::string& band : pop["age_bands"].get<std::vector<std::string>>()) {
    std::size_t all = 0;
    std::string row = "<tr><td>" + escape_html(band) + "</td>";
    for (const auto& s : sexes) {
      const std::size_t n = pop["by_sex_and_age"][s][band].get<std::size_t>();
      all += n;
      row += fmt::format("<td>{}</td>", n);
    }
    if (all == 0) continue;
    h += row + fmt::format("<td>{}</td></tr>\n", all);
  }
  h += "<tr><th>all</th>";
  for (const auto& s : sexes) h += fmt::format("<th>{}</th>", pop["by_sex"][s].get<std::size_t>());
  h += fmt::format("<th>{}</th></tr>\n</table>\n", pop["bodies"].get<std::size_t>());
  return h;
}

std::string size_table_html(const json& chart) {
  const bool two = !chart["secondary"].get<std::string>().empty();
  std::string h = fmt::format("<table class=\"sartor-table\" id=\"sartor-size-table\">\n<tr><th>size</th><th>{} (mm)</th>",
                              escape_html(chart["primary"].get<std::string>()));
  if (two) h += fmt::format("<th>{} (mm)</th>", escape_html(chart["secondary"].get<std::string>()));
  h += "<th>count</th><th>share</th><th>cumulative</th><th>in cover</th></tr>\n";
  for (const auto& i : chart["table_order"]) {
    const json& s = chart["sizes"][i.get<std::size_t>()];
    const bool in = s["in_cover"];
    h += fmt::format("<tr{}><td>{}</td><td>{}-{}</td>", in ? " class=\"in-cover\"" : "",
                     escape_html(s["size"].get<std::string>()), num(s["primary_range"][0]), num(s["primary_range"][1]));
    if (two) h += fmt::format("<td>{}-{}</td>", num(s["secondary_range"][0]), num(s["secondary_range"][1]));
    h += fmt::format("<td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", s["count"].get<std::size_t>(),
                     pct(s["share"]), pct(s["cumulative_share"]), in ? "yes" : "");
  }
  return h + "</table>\n";
}

std::string made_to_measure_html(const Report& r) {
  const json& m = r.data["made_to_measure"];
  std::string h;
  if (m["status"] != "ok")
    return "<p class=\"sartor-note\" id=\"sartor-mtm-note\">" + escape_html(m["message"].get<std::string>()) +
           "</p>\n";
  h += fmt::format("<p class=\"sartor-meta\">A {} body from {} measurements ({}), generated by the database's "
                   "surrogate (every given measurement within {:.1f} mm on the mesh), alone and in a dress "
                   "prototype ({} pieces).</p>\n",
                   escape_html(m["sex"].get<std::string>()), m["given"].size(),
                   m["inputs_from"] == "medians" ? "the medians of the population" : "as given",
                   m["max_input_error_mm"].get<double>(), m["garment"]["pieces"].get<std::size_t>());
  h += modeling::html_view_fragment(r.made_to_measure, "sartor-mtm-view",
                                    {.width_px = r.viewer_width_px, .height_px = r.viewer_height_px});
  h += "<table class=\"sartor-table\" id=\"sartor-mtm-table\">\n<tr><th>measurement</th><th>input</th><th>on the "
       "body</th></tr>\n";
  for (const auto& [name, value] : m["given"].items())
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td></tr>\n", escape_html(name), num(value.get<double>()),
                     m["measured"].contains(name) ? num(m["measured"][name]["value"].get<double>()) : "-");
  h += "</table>\n<table class=\"sartor-table\">\n<tr><th>dress girth</th><th>body</th><th>ease</th><th>garment</th></tr>\n";
  for (const auto& g : m["garment"]["girths"])
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", escape_html(g["level"].get<std::string>()),
                     num(g["body"].get<double>()), num(g["ease"].get<double>()), num(g["garment"].get<double>()));
  return h + "</table>\n";
}

}  // namespace

ChartChoice parse_chart(const std::string& text) {
  ChartChoice c;
  c.name = text;
  if (text.find(':') == std::string::npos) {
    if (text != "womens-dress" && text != "mens-jacket" && text != "trousers")
      throw InvalidInputError(fmt::format(
          "--chart '{}': expected a preset (womens-dress, mens-jacket, trousers) or PRIMARY:MM[,SECONDARY:MM]", text));
    std::tie(c.options, c.sex) = db::size_chart_preset(text);
    return c;
  }
  const auto comma = text.find(',');
  std::tie(c.options.primary, c.options.primary_interval) = parse_dimension(text, text.substr(0, comma));
  if (comma == std::string::npos) {
    c.options.secondary.clear();
    c.options.secondary_interval = 0;
  } else {
    std::tie(c.options.secondary, c.options.secondary_interval) = parse_dimension(text, text.substr(comma + 1));
    if (c.options.secondary == c.options.primary)
      throw InvalidInputError(fmt::format("--chart '{}': the two control dimensions are the same", text));
  }
  return c;
}

std::map<std::string, double> parse_measure_list(const std::string& text) {
  std::map<std::string, double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw InvalidInputError(fmt::format("--measure '{}': '{}' is not NAME=MM, e.g. bust_girth=920", text, item));
    const std::string name = trim(item.substr(0, eq)), value = trim(item.substr(eq + 1));
    if (modeling::builtin_catalogue().find(name) < 0)
      throw InvalidInputError(
          fmt::format("--measure '{}': unknown measurement '{}' (see sartor catalogue)", text, name));
    bool ok = false;
    const double v = parse_number(value, &ok);
    if (!ok) throw InvalidInputError(fmt::format("--measure '{}': '{}' is not a number of mm", text, value));
    if (!out.emplace(name, v).second)
      throw InvalidInputError(fmt::format("--measure '{}': {} is given twice", text, name));
  }
  if (out.empty()) throw InvalidInputError(fmt::format("--measure '{}': no measurements in it", text));
  return out;
}

Report build_report(db::Database& db, const std::string& db_label, const ReportOptions& opts) {
  ChartChoice choice = parse_chart(opts.chart);
  choice.options.cover = opts.cover;
  Report r;
  r.title = opts.title.empty() ? "sartor report: " + db_label : opts.title;
  r.viewer_width_px = opts.viewer_width_px;
  r.viewer_height_px = opts.viewer_height_px;
  std::vector<std::string> sexes;
  json pop = population_json(db, &sexes);
  if (pop["bodies"].get<std::size_t>() == 0)
    throw InvalidInputError(fmt::format("{}: holds no bodies; nothing to report", db_label));
  r.data["database"] = db_label;
  r.data["population"] = pop;
  r.data["sexes"] = sexes;
  r.data["histograms"] = histograms_json(db, sexes);

  db::BodyFilter filter;
  if (!choice.sex.empty()) filter.sex = choice.sex;
  db::SizeChart chart;
  try {
    chart = db::size_chart(db, choice.options, filter);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(fmt::format("{}: {}", db_label, e.what()));
  }
  r.data["chart"] = chart_json(choice, chart);
  json scatter{{"x", choice.options.primary}, {"y", choice.options.secondary}, {"points", json::array()}};
  if (!choice.options.secondary.empty()) {
    const db::ValueTable t = db::fetch_values(db, {choice.options.primary, choice.options.secondary}, filter);
    for (Eigen::Index i = 0; i < t.values.rows(); ++i)
      scatter["points"].push_back({std::round(t.values(i, 0) * 10) / 10, std::round(t.values(i, 1) * 10) / 10});
  }
  r.data["scatter"] = scatter;

  // The representative bodies: the largest sizes of the cover, shown in chart order.
  std::vector<std::size_t> shown;
  for (std::size_t i = 0; i < chart.sizes.size(); ++i)
    if (chart.sizes[i].in_cover) shown.push_back(i);
  std::stable_sort(shown.begin(), shown.end(),
                   [&](std::size_t a, std::size_t b) { return chart.sizes[a].count > chart.sizes[b].count; });
  if (shown.size() > opts.max_representatives) shown.resize(opts.max_representatives);
  std::sort(shown.begin(), shown.end());
  json reps = json::array();
  for (const std::size_t i : shown) {
    const db::Size& s = chart.sizes[i];
    r.representatives.push_back(
        {fmt::format("{} ({} bodies)", s.label, s.count), modeling::build_mesh(db::representative_model(db, s)), -1,
         0});
    reps.push_back({{"size", s.label}, {"members", s.count}, {"share", s.share}});
  }
  r.data["representatives"] = reps;

  std::string sex = opts.body_sex;
  if (sex.empty()) sex = choice.sex.empty() || choice.sex == "unknown" ? "female" : choice.sex;
  if (sex != "female" && sex != "male")
    throw InvalidInputError(fmt::format("made-to-measure sex '{}': expected female or male", sex));
  r.data["made_to_measure"] = made_to_measure(db, db_label, opts, sex, r);
  r.data["warnings"] = r.warnings;
  return r;
}

std::string report_html(const Report& r) {
  const json& d = r.data;
  const auto sexes = d["sexes"].get<std::vector<std::string>>();
  std::string page = modeling::html_page_head(r.title, modeling::html_viewer_style() + std::string(kReportStyle));
  page += "<h1>" + escape_html(r.title) + "</h1>\n";
  page += fmt::format("<p class=\"sartor-meta\">{} bodies", d["population"]["bodies"].get<std::size_t>());
  for (const auto& s : sexes)
    page += fmt::format(", {} {}", d["population"]["by_sex"][s].get<std::size_t>(), escape_html(s));
  page += ". Lengths in mm.</p>\n";
  page += modeling::html_viewer_script();

  page += "<section id=\"population\">\n<h2>Population by sex and age</h2>\n" + population_html(d["population"], sexes) +
          "</section>\n";

  page += "<section id=\"histograms\">\n<h2>Key measurements</h2>\n<div class=\"sartor-plots\">\n";
  for (std::size_t i = 0; i < d["histograms"].size(); ++i)
    page += svg_histogram(d["histograms"][i], fmt::format("sartor-hist-{}", d["histograms"][i]["name"].get<std::string>()));
  page += "</div>\n</section>\n";

  const json& c = d["chart"];
  page += fmt::format("<section id=\"sizes\">\n<h2>Size chart {}: {} in {} mm steps", escape_html(c["name"].get<std::string>()),
                      escape_html(c["primary"].get<std::string>()), num(c["primary_interval"].get<double>()));
  if (!c["secondary"].get<std::string>().empty())
    page += fmt::format(", {} in {} mm steps", escape_html(c["secondary"].get<std::string>()),
                        num(c["secondary_interval"].get<double>()));
  page += fmt::format("{}</h2>\n", c["sex"].get<std::string>().empty() ? "" : " (" + escape_html(c["sex"].get<std::string>()) + ")");
  page += fmt::format("<p class=\"sartor-meta\">{} bodies in {} sizes; the {} largest (shaded) cover {} (asked {}).</p>\n",
                      c["n"].get<std::size_t>(), c["sizes"].size(), c["cover_sizes"].get<std::size_t>(),
                      pct(c["covered_share"]), pct(c["cover"]));
  if (c["n"].get<std::size_t>() == 0)
    page += "<p class=\"sartor-note\">No body of this chart's sex has both control dimensions.</p>\n";
  else if (c["secondary"].get<std::string>().empty())
    page += "<p class=\"sartor-note\">A chart of one control dimension: no scatter plot.</p>\n";
  else
    page += "<div class=\"sartor-plots\">\n" + svg_scatter(c, d["scatter"]) + "</div>\n";
  page += size_table_html(c) + "</section>\n";

  page += "<section id=\"bodies\">\n<h2>Representative bodies</h2>\n";
  if (r.representatives.empty()) {
    page += "<p class=\"sartor-note\">No size has members, so there is no representative body.</p>\n";
  } else {
    const std::size_t cover = c["cover_sizes"].get<std::size_t>();
    page += r.representatives.size() < cover
                ? fmt::format("<p class=\"sartor-meta\">The mean body of each of the {} largest of the {} sizes in the "
                              "cover, left to right as in the chart.</p>\n",
                              r.representatives.size(), cover)
                : std::string("<p class=\"sartor-meta\">The mean body of each size in the cover, left to right as in "
                              "the chart.</p>\n");
    page += modeling::html_view_fragment(r.representatives, "sartor-representatives",
                                         {.width_px = r.viewer_width_px, .height_px = r.viewer_height_px});
  }
  page += "</section>\n";

  page += "<section id=\"made-to-measure\">\n<h2>Made to measure</h2>\n" + made_to_measure_html(r) + "</section>\n";
  page += "<script type=\"application/json\" id=\"sartor-report-data\">" + modeling::json_for_script(d) +
          "</script>\n</body>\n</html>\n";
  return page;
}

}  // namespace sartor::report
