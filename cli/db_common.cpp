#include "cli/db_common.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "cli/common.h"
#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"

namespace sartor::cli {

void register_database(CLI::App& app) {
  register_ingest(app);
  register_populate(app);
  register_stats(app);
  register_hist(app);
  register_crosstab(app);
  register_sizes(app);
  register_nearest(app);
  register_sql(app);
}

void add_query_options(CLI::App* cmd, QueryArgs& args, bool with_svg) {
  cmd->add_option("--db", args.db, "Database file")->required();
  cmd->add_option("--sex", args.sex, "Only this sex")->check(CLI::IsMember({"female", "male", "unknown"}));
  cmd->add_option("--age", args.age, "Only ages MIN:MAX in years (either may be empty)");
  cmd->add_option("--where", args.where,
                  "Only bodies matching an expression over catalogue names, e.g. "
                  "'waist_girth > 800 and stature < 1700' (and, or, not, parentheses, < <= > >= = !=)");
  auto* json = cmd->add_flag("--json", args.json, "Output as JSON");
  cmd->add_flag("--csv", args.csv, "Output as CSV")->excludes(json);
  if (with_svg) cmd->add_option("--svg", args.svg, "Also write a plot as SVG");
}

db::BodyFilter make_filter(const QueryArgs& args) {
  db::BodyFilter f;
  if (!args.sex.empty()) f.sex = args.sex;
  if (!args.age.empty()) db::parse_age_range(args.age, f);
  f.where = args.where;
  (void)db::parse_where(f.where);  // refuse a bad expression before opening anything
  return f;
}

std::string cell(double v, int decimals) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string();
}

namespace {
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}
}  // namespace

void print_table(const Table& t, bool csv) {
  if (csv) {
    auto line = [](const std::vector<std::string>& cells) {
      std::string s;
      for (std::size_t i = 0; i < cells.size(); ++i) s += (i ? "," : "") + csv_field(cells[i]);
      std::cout << s << "\n";
    };
    line(t.header);
    for (const auto& r : t.rows) line(r);
    return;
  }
  std::vector<std::size_t> w(t.header.size(), 0);
  auto widen = [&](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size() && i < w.size(); ++i) w[i] = std::max(w[i], cells[i].size());
  };
  widen(t.header);
  for (const auto& r : t.rows) widen(r);
  auto line = [&](const std::vector<std::string>& cells) {
    std::string s;
    for (std::size_t i = 0; i < cells.size() && i < w.size(); ++i) {
      // Text left, numbers right.
      const bool number = !cells[i].empty() && (std::isdigit(static_cast<unsigned char>(cells[i][0])) ||
                                                cells[i][0] == '-' || cells[i][0] == '.');
      s += i ? "  " : "";
      s += number ? fmt::format("{:>{}}", cells[i], w[i]) : fmt::format("{:<{}}", cells[i], w[i]);
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    std::cout << s << "\n";
  };
  line(t.header);
  for (const auto& r : t.rows) line(r);
}

void write_svg(const std::string& path, const std::string& svg) {
  modeling::detail::write_file_atomically(path, svg);
  log("wrote " + path);
}

namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

constexpr double kW = 720, kH = 480, kL = 70, kR = 20, kT = 40, kB = 60;

std::string open_svg(const std::string& title) {
  return fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n"
      "<text x=\"{2}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{3}</text>\n",
      kW, kH, kW / 2, escape(title));
}

// Axis lines, ticks at `n` even steps and labels.
std::string axes(double x0, double x1, double y0, double y1, const std::string& xl, const std::string& yl) {
  std::string s = fmt::format(
      "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"black\"/>\n"
      "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{3}\" stroke=\"black\"/>\n",
      kL, kH - kB, kW - kR, kT);
  for (int i = 0; i <= 5; ++i) {
    const double fx = kL + (kW - kL - kR) * i / 5.0, fy = kH - kB - (kH - kT - kB) * i / 5.0;
    s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{:g}</text>\n", fx, kH - kB + 16,
                     std::round(x0 + (x1 - x0) * i / 5.0));
    s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{:g}</text>\n", kL - 6, fy + 4,
                     std::round((y0 + (y1 - y0) * i / 5.0) * 10) / 10);
  }
  s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", (kL + kW - kR) / 2, kH - 18,
                   escape(xl));
  s += fmt::format("<text x=\"16\" y=\"{0}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {0})\">{1}</text>\n",
                   (kT + kH - kB) / 2, escape(yl));
  return s;
}

}  // namespace

std::string svg_histogram(const std::string& title, const std::string& x_label, const std::vector<double>& lo,
                          double bin, const std::vector<std::size_t>& counts) {
  std::string s = open_svg(title);
  if (lo.empty()) return s + "</svg>\n";
  const double x0 = lo.front(), x1 = lo.back() + bin;
  const double ymax = double(std::max<std::size_t>(1, *std::max_element(counts.begin(), counts.end())));
  const double pw = kW - kL - kR, ph = kH - kT - kB;
  for (std::size_t i = 0; i < lo.size(); ++i) {
    const double x = kL + pw * (lo[i] - x0) / (x1 - x0), w = pw * bin / (x1 - x0);
    const double h = ph * double(counts[i]) / ymax;
    s += fmt::format("<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"#4a7ab5\" "
                     "stroke=\"white\"><title>{:g}-{:g}: {}</title></rect>\n",
                     x, kH - kB - h, w, h, lo[i], lo[i] + bin, counts[i]);
  }
  return s + axes(x0, x1, 0, ymax, x_label, "bodies") + "</svg>\n";
}

std::string svg_heatmap(const std::string& title, const std::string& a_label, const std::string& b_label,
                        const std::vector<double>& a_lo, double bin_a, const std::vector<double>& b_lo, double bin_b,
                        const std::vector<std::vector<int>>& counts) {
  std::string s = open_svg(title);
  if (a_lo.empty() || b_lo.empty()) return s + "</svg>\n";
  int cmax = 1;
  for (const auto& r : counts)
    for (int c : r) cmax = std::max(cmax, c);
  const double pw = kW - kL - kR, ph = kH - kT - kB;
  const double cw = pw / double(b_lo.size()), ch = ph / double(a_lo.size());
  for (std::size_t i = 0; i < a_lo.size(); ++i) {
    for (std::size_t j = 0; j < b_lo.size(); ++j) {
      const double f = double(counts[i][j]) / cmax;
      const int shade = int(std::lround(255 - 200 * f));
      s += fmt::format("<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"rgb({},{},255)\">"
                       "<title>{}: {:g}-{:g}, {}: {:g}-{:g}: {}</title></rect>\n",
                       kL + cw * double(j), kH - kB - ch * double(i + 1), cw, ch, shade, shade, a_label, a_lo[i],
                       a_lo[i] + bin_a, b_label, b_lo[j], b_lo[j] + bin_b, counts[i][j]);
      if (counts[i][j] > 0 && cw > 18 && ch > 12)
        s += fmt::format("<text x=\"{:.2f}\" y=\"{:.2f}\" text-anchor=\"middle\" font-size=\"10\">{}</text>\n",
                         kL + cw * (double(j) + 0.5), kH - kB - ch * (double(i) + 0.5) + 4, counts[i][j]);
    }
  }
  return s + axes(b_lo.front(), b_lo.back() + bin_b, a_lo.front(), a_lo.back() + bin_a, b_label, a_label) +
         "</svg>\n";
}

std::string svg_scatter(const std::string& title, const std::string& x_label, const std::string& y_label,
                        const std::vector<std::pair<double, double>>& points, const std::vector<SvgCell>& cells) {
  std::string s = open_svg(title);
  if (points.empty()) return s + "</svg>\n";
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& c : cells) {
    x0 = std::min(x0, c.x0); x1 = std::max(x1, c.x1);
    y0 = std::min(y0, c.y0); y1 = std::max(y1, c.y1);
  }
  for (const auto& [x, y] : points) {
    x0 = std::min(x0, x); x1 = std::max(x1, x);
    y0 = std::min(y0, y); y1 = std::max(y1, y);
  }
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  const double pw = kW - kL - kR, ph = kH - kT - kB;
  auto X = [&](double x) { return kL + pw * (x - x0) / (x1 - x0); };
  auto Y = [&](double y) { return kH - kB - ph * (y - y0) / (y1 - y0); };
  for (const auto& c : cells) {
    s += fmt::format("<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"{}\" "
                     "stroke=\"#999\"><title>{}</title></rect>\n",
                     X(c.x0), Y(c.y1), X(c.x1) - X(c.x0), Y(c.y0) - Y(c.y1), c.strong ? "#cfe0f5" : "#f4f4f4",
                     escape(c.label));
    if (c.strong)
      s += fmt::format("<text x=\"{:.2f}\" y=\"{:.2f}\" text-anchor=\"middle\" font-size=\"9\" fill=\"#333\">{}</text>\n",
                       (X(c.x0) + X(c.x1)) / 2, Y(c.y1) + 11, escape(c.label));
  }
  for (const auto& [x, y] : points)
    s += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"1.6\" fill=\"#b5402a\" fill-opacity=\"0.6\"/>\n", X(x), Y(y));
  return s + axes(x0, x1, y0, y1, x_label, y_label) + "</svg>\n";
}

}  // namespace sartor::cli
