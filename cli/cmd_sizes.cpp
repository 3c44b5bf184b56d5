// sartor sizes --db FILE [--primary NAME:MM] [--secondary NAME:MM] [--cover F]
// [--preset womens-dress|mens-jacket|trousers] [--export-representatives DIR]: a size
// chart after EN 13402-3 / ISO 8559-2 with the population's count and share per size,
// the fewest sizes covering --cover, and each of those sizes' representative body.
#include <fmt/format.h>

#include <charconv>
#include <filesystem>
#include <memory>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/query.h"
#include "db/schema.h"
#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;

struct SizesArgs {
  QueryArgs q;
  std::string primary, secondary;  // NAME:MM ("" to take them from the preset)
  double cover = 0.9;              // share to cover
  std::string preset;              // womens-dress, mens-jacket, trousers
  std::string export_dir;          // where representatives go ("" for none)
};

// "bust_girth:40" -> name and interval.
std::pair<std::string, double> parse_dimension(const std::string& flag, const std::string& text) {
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw InvalidInputError(fmt::format("{} '{}': expected NAME:MM, e.g. bust_girth:40", flag, text));
  const std::string name = text.substr(0, colon), num = text.substr(colon + 1);
  if (modeling::builtin_catalogue().find(name) < 0)
    throw InvalidInputError(fmt::format("{} '{}': unknown measurement '{}' (see sartor catalogue)", flag, text, name));
  double v = 0;
  const auto res = std::from_chars(num.data(), num.data() + num.size(), v);
  if (res.ec != std::errc() || res.ptr != num.data() + num.size() || !(v > 0))
    throw InvalidInputError(fmt::format("{} '{}': the interval '{}' is not a positive number of mm", flag, text, num));
  return {name, v};
}

std::string file_label(const std::string& label) {
  std::string s = label;
  for (char& c : s)
    if (c == '/') c = '-';
  return "size-" + s;
}

void run_sizes(const SizesArgs& args) {
  db::SizeChartOptions o;
  QueryArgs q = args.q;
  if (!args.preset.empty()) {
    const auto [preset, sex] = db::size_chart_preset(args.preset);
    o = preset;
    if (q.sex.empty()) q.sex = sex;
  }
  if (!args.primary.empty()) std::tie(o.primary, o.primary_interval) = parse_dimension("--primary", args.primary);
  if (!args.secondary.empty())
    std::tie(o.secondary, o.secondary_interval) = parse_dimension("--secondary", args.secondary);
  o.cover = args.cover;
  const db::BodyFilter filter = make_filter(q);
  auto database = db::open_store(q.db, {.read_only = true});
  const db::SizeChart chart = db::size_chart(database, o, filter);
  log(fmt::format("{} bodies in {} sizes; the {} largest cover {:.1f}% (asked {:.1f}%)", chart.n, chart.sizes.size(),
                  chart.cover_sizes, 100 * chart.covered_share, 100 * o.cover));

  std::vector<std::string> exported(chart.sizes.size());
  if (!args.export_dir.empty()) {
    std::error_code ec;
    fs::create_directories(args.export_dir, ec);
    if (ec || !fs::is_directory(args.export_dir))
      throw IoError(fmt::format("{}: cannot create the folder: {}", args.export_dir, ec ? ec.message() : "not a folder"));
    for (std::size_t i = 0; i < chart.sizes.size(); ++i) {
      const db::Size& s = chart.sizes[i];
      if (!s.in_cover) continue;
      const modeling::FeatureModel model = db::representative_model(database, s);
      const fs::path base = fs::path(args.export_dir) / file_label(s.label);
      modeling::write_model(fs::path(base.string() + ".model.json"), model);
      modeling::write_mesh(fs::path(base.string() + ".glb"), modeling::build_mesh(model));
      nlohmann::json m = modeling::measurements_to_json(modeling::measure(model));
      m["size"] = s.label;
      m["members"] = s.count;
      modeling::detail::write_file_atomically(base.string() + ".json", m.dump(1) + "\n");
      exported[i] = base.string() + ".glb";
    }
    log(fmt::format("wrote {} representative bodies to {}", chart.cover_sizes, args.export_dir));
  }

  if (!q.svg.empty()) {
    std::vector<std::string> names = {o.primary};
    if (!o.secondary.empty()) names.push_back(o.secondary);
    const db::ValueTable t = db::fetch_values(database, names, filter);
    std::vector<std::pair<double, double>> pts;
    for (Eigen::Index r = 0; r < t.values.rows(); ++r)
      pts.emplace_back(t.values(r, 0), names.size() > 1 ? t.values(r, 1) : 0.0);
    std::vector<SvgCell> cells;
    for (const auto& s : chart.sizes) {
      const double hs = o.secondary.empty() ? 50 : o.secondary_interval / 2;
      cells.push_back({s.primary_centre - o.primary_interval / 2, s.primary_centre + o.primary_interval / 2,
                       s.secondary_centre - hs, s.secondary_centre + hs,
                       fmt::format("{}: {} ({:.1f}%)", s.label, s.count, 100 * s.share), s.in_cover});
      if (s.in_cover) cells.back().label = s.label;
    }
    write_svg(q.svg, svg_scatter(fmt::format("sizes by {} and {} ({} bodies, {} sizes cover {:.0f}%)", o.primary,
                                             o.secondary.empty() ? "-" : o.secondary, chart.n, chart.cover_sizes,
                                             100 * chart.covered_share),
                                 o.primary + " (mm)", o.secondary.empty() ? "" : o.secondary + " (mm)", pts, cells));
  }

  if (q.json) {
    nlohmann::json sizes = nlohmann::json::array();
    for (std::size_t i = 0; i < chart.sizes.size(); ++i) {
      const auto& s = chart.sizes[i];
      nlohmann::json j = {{"size", s.label}, {"primary_centre", s.primary_centre}, {"count", s.count},
                          {"share", s.share}, {"in_cover", s.in_cover}};
      if (!o.secondary.empty()) j["secondary_centre"] = s.secondary_centre;
      if (!exported[i].empty()) j["representative"] = exported[i];
      sizes.push_back(j);
    }
    print_json({{"primary", {{"name", o.primary}, {"interval", o.primary_interval}}},
                {"secondary", o.secondary.empty() ? nlohmann::json(nullptr)
                                                  : nlohmann::json{{"name", o.secondary}, {"interval", o.secondary_interval}}},
                {"n", chart.n}, {"cover", o.cover}, {"cover_sizes", chart.cover_sizes},
                {"covered_share", chart.covered_share}, {"sizes", sizes}});
    return;
  }
  Table t{{"size", o.primary, o.secondary.empty() ? "-" : o.secondary, "count", "share", "cover"}, {}};
  for (const auto& s : chart.sizes)
    t.rows.push_back({s.label, cell(s.primary_centre, 0), o.secondary.empty() ? "" : cell(s.secondary_centre, 0),
                      std::to_string(s.count), cell(s.share, 4), s.in_cover ? "yes" : ""});
  print_table(t, q.csv);
}

}  // namespace

void register_sizes(CLI::App& app) {
  auto args = std::make_shared<SizesArgs>();
  auto* cmd = app.add_subcommand("sizes", "Size chart (EN 13402-3 / ISO 8559-2): count and share per size, "
                                          "the fewest sizes covering a share, representative bodies");
  add_query_options(cmd, args->q, true);
  cmd->add_option("--primary", args->primary, "Primary control dimension NAME:MM (default bust_girth:40)");
  cmd->add_option("--secondary", args->secondary, "Secondary control dimension NAME:MM (default hip_girth:40)");
  cmd->add_option("--cover", args->cover, "Share of the population to cover")->capture_default_str();
  cmd->add_option("--preset", args->preset, "womens-dress (bust, hip), mens-jacket (chest, stature), trousers (waist, hip)")
      ->check(CLI::IsMember({"womens-dress", "mens-jacket", "trousers"}));
  cmd->add_option("--export-representatives", args->export_dir,
                  "Write each covering size's mean body (.glb, .model.json, measurements .json) here");
  cmd->callback([args] { run_sizes(*args); });
}

}  // namespace sartor::cli
