// sartor measure SCAN: a raw body scan through the whole pipeline (process_scan),
// printing every catalogue measurement, the landmarks and, with --report, the
// quality report; optionally writing the fitted feature model and its mesh.
#include <fmt/format.h>

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli/common.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/scan/process_scan.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct MeasureArgs {
  std::string scan;           // the scan file
  bool json = false;          // JSON on stdout instead of tables
  std::string units = "auto"; // the scan's length unit
  std::string up = "auto";    // the scan's up axis
  std::string model_out;      // feature model to write ("" for none)
  std::string mesh_out;       // mesh to write ("" for none)
  bool report = false;        // print the quality report too
};

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// Output files are written beside their final names under a temporary name (with
// the same extension, since write_mesh picks the encoder by it) and renamed only
// once every one of them is complete, so a failure leaves none of them behind.
class PendingOutputs {
 public:
  ~PendingOutputs() {
    for (const auto& [tmp, final_path] : files_) {
      std::error_code ec;
      fs::remove(tmp, ec);
    }
  }
  // A temporary path for `final_path`, removed unless commit() renames it.
  fs::path add(const fs::path& final_path) {
    fs::path tmp = final_path;
    tmp.replace_filename(fmt::format(".{}.partial-{}{}", final_path.stem().string(), ::getpid(),
                                     final_path.extension().string()));
    files_.push_back({tmp, final_path});
    return tmp;
  }
  void commit() {
    for (const auto& [tmp, final_path] : files_) {
      std::error_code ec;
      fs::rename(tmp, final_path, ec);
      if (ec) throw IoError(fmt::format("{}: cannot write: {}", final_path.string(), ec.message()));
    }
    files_.clear();
  }

 private:
  std::vector<std::pair<fs::path, fs::path>> files_;
};

// Checks that need no scan, so a typo costs no pipeline run.
void check_outputs(const MeasureArgs& args) {
  if (!args.mesh_out.empty()) {
    const std::string ext = lower_extension(args.mesh_out);
    if (ext != "glb" && ext != "obj" && ext != "ply" && ext != "stl")
      throw InvalidInputError(fmt::format(
          "{}: unknown mesh format '.{}'; --mesh writes .glb, .obj, .ply or .stl", args.mesh_out, ext));
  }
  for (const std::string& out : {args.model_out, args.mesh_out}) {
    if (out.empty()) continue;
    const fs::path parent = fs::path(out).parent_path();
    if (!parent.empty() && !fs::is_directory(parent))
      throw IoError(fmt::format("{}: cannot write: the folder {} does not exist", out, parent.string()));
    if (fs::is_directory(out)) throw IoError(fmt::format("{}: cannot write: it is a folder", out));
  }
  if (!args.model_out.empty() && !args.mesh_out.empty() &&
      fs::weakly_canonical(args.model_out) == fs::weakly_canonical(args.mesh_out))
    throw InvalidInputError(fmt::format("{}: --model and --mesh name the same file", args.model_out));
}

std::string value_text(double v, int decimals = 1) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "-";
}

nlohmann::json result_json(const MeasureArgs& args, const ScanData& scan, const ScanResult& r) {
  nlohmann::json doc = measurements_to_json(r.measured);
  doc["scan"] = {{"file", args.scan}, {"format", scan.format}, {"points", scan.points.rows()}};
  if (args.report) doc["report"] = r.report.to_json();
  if (!args.model_out.empty()) doc["model_file"] = args.model_out;
  if (!args.mesh_out.empty()) doc["mesh_file"] = args.mesh_out;
  return doc;
}

void print_tables(const MeasureArgs& args, const ScanResult& r) {
  const Catalogue& cat = builtin_catalogue();
  std::string out = fmt::format("{:<30} {:>9}  {}\n", "measurement", "value", "unit");
  for (std::size_t i = 0; i < cat.size(); ++i) {
    const MeasurementSpec& spec = cat.measurements[i];
    const double v = i < r.measured.values.values.size() ? r.measured.values.values[i] : NAN;
    out += fmt::format("{:<30} {:>9}  {}\n", spec.name, value_text(v), spec.unit);
  }
  out += fmt::format("\n{:<30} {:>9} {:>9} {:>9}  (mm)\n", "landmark", "x", "y", "z");
  for (const auto& [name, p] : r.measured.landmarks)
    out += fmt::format("{:<30} {:>9} {:>9} {:>9}\n", name, value_text(p.x()), value_text(p.y()),
                       value_text(p.z()));
  if (!r.measured.levels.empty()) {
    out += fmt::format("\n{:<30} {:>9}  (mm above the soles)\n", "level", "height");
    for (const auto& [name, z] : r.measured.levels)
      out += fmt::format("{:<30} {:>9}\n", name, value_text(z));
  }
  if (args.report) {
    const ScanReport& rep = r.report;
    out += fmt::format("\nquality report: {}\n", rep.brief_report());
    out += fmt::format("  points: {} read, {} kept; removed {} outliers, {} floor, {} isolated, {} in "
                       "clusters\n",
                       rep.input_points, rep.kept_points, rep.removed_outliers, rep.removed_floor,
                       rep.removed_isolated, rep.removed_clusters);
    out += fmt::format("  frame: unit {} ({}), up axis {} ({}); turned {:.1f} deg about z (faced "
                       "{:.1f} deg)\n",
                       rep.unit, rep.unit_detected ? "detected" : "given", "xyz"[rep.up_axis],
                       rep.up_detected ? "detected" : "given", rep.yaw_deg, rep.facing_deg);
    out += fmt::format("  {:<28} {:>9}  {:<8} {}\n", "landmark", "value", "found", "rule");
    for (const LandmarkReport& l : rep.landmarks)
      out += fmt::format("  {:<28} {:>9}  {:<8} {}\n", l.name, value_text(l.value_mm),
                         l.fell_back ? "DEFAULT" : "rule", l.rule);
    out += fmt::format("  {:<28} {:>7} {:>6} {:>8} {:>8}\n", "section", "samples", "holes", "rms mm",
                       "max mm");
    for (const SectionFit& s : rep.sections)
      out += fmt::format("  {:<28} {:>7} {:>6} {:>8.2f} {:>8.2f}\n", s.name, s.samples, s.holes,
                         s.rms_mm, s.max_mm);
    out += fmt::format("  {:<28} {:>9} {:>9}  {}\n", "girth at its extreme", "value", "level", "sought over");
    for (const ExtremalGirth& g : rep.extremal_girths)
      out += fmt::format("  {:<28} {:>9} {:>9}  {}\n", g.name, value_text(g.value_mm), value_text(g.level_mm),
                         g.range);
  }
  std::cout << out;
}

void run_measure(const MeasureArgs& args) {
  ScanOptions opts;
  opts.frame.unit = parse_length_unit(args.units);
  opts.frame.up_axis = parse_up_axis(args.up);
  check_outputs(args);

  const ScanData scan = read_scan(args.scan);
  log(fmt::format("read {}: {} points ({})", args.scan, scan.points.rows(), scan.format));
  // process_scan names `args.scan` in every error it throws.
  const ScanResult r = process_scan(scan.points, opts, args.scan);
  log(fmt::format("{}: {}", args.scan, r.report.brief_report()));

  // Everything is computed: write the files (all or none), then print.
  PendingOutputs pending;
  // Messages name the file the user asked for, not its temporary name.
  auto writing = [](const std::string& out, auto&& write) {
    try {
      write();
    } catch (const IoError& e) {
      throw IoError(fmt::format("{}: cannot write ({})", out, e.what()));
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(fmt::format("{}: {}", out, e.what()));
    }
  };
  if (!args.model_out.empty())
    writing(args.model_out, [&] { write_model(pending.add(args.model_out), r.model); });
  if (!args.mesh_out.empty())
    writing(args.mesh_out, [&] { write_mesh(pending.add(args.mesh_out), r.mesh); });
  pending.commit();
  if (!args.model_out.empty()) log("wrote " + args.model_out);
  if (!args.mesh_out.empty())
    log(fmt::format("wrote {}: {} vertices, {} triangles", args.mesh_out, r.mesh.vertices.rows(),
                    r.mesh.faces.rows()));

  if (args.json) print_json(result_json(args, scan, r));
  else print_tables(args, r);
}

}  // namespace

void register_measure(CLI::App& app) {
  auto args = std::make_shared<MeasureArgs>();
  auto* cmd = app.add_subcommand(
      "measure",
      "Measure a body scan: fit the feature model to the scan and print every catalogue "
      "measurement and the landmarks (and the quality report with --report)");
  cmd->add_option("scan", args->scan,
                  "Scan file: PLY, OBJ, STL, XYZ/ASC/TXT/CSV point list, Draco .drc or .glb")
      ->required();
  cmd->add_flag("--json", args->json, "Print JSON on stdout instead of tables");
  cmd->add_option("--units", args->units, "The scan's length unit (auto: from the body's height)")
      ->check(CLI::IsMember({"auto", "mm", "cm", "m", "in"}))
      ->capture_default_str();
  cmd->add_option("--up", args->up, "The scan's up axis (auto: from the point distribution)")
      ->check(CLI::IsMember({"auto", "x", "y", "z"}))
      ->capture_default_str();
  cmd->add_option("--model", args->model_out, "Write the fitted feature model (OUT.model.json)");
  cmd->add_option("--mesh", args->mesh_out, "Write the body's mesh (.glb, .obj, .ply or .stl)");
  cmd->add_flag("--report", args->report,
                "Print the quality report: points kept and removed, yaw, landmarks that fell back "
                "to a default, per-section fit residuals");
  cmd->callback([args] { run_measure(*args); });
}

}  // namespace sartor::cli
