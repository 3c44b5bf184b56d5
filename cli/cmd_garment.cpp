// sartor garment --model BODY.model.json --type bodice|dress|skirt
// [--ease bust=80,waist=60,hip=60] [--seam-allowance 10] -o DIR [--json]:
// a garment prototype (Dong & Yuan) for a body: the 3D garment (GLB, OBJ), the
// pattern pieces (SVG each, DXF in the AAMA/ASTM D6673 layers, an SVG preview)
// and a JSON summary, written into DIR.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "cli/common.h"
#include "modeling/core/errors.h"
#include "modeling/garment/make_garment.h"
#include "modeling/garment/write_garment.h"
#include "modeling/io/model_io.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct GarmentArgs {
  std::string model;  // *.model.json
  std::string type = "bodice";
  std::string ease;  // "bust=80,waist=60,hip=60" (any subset)
  double seam_allowance = 10;
  std::string output;
  bool json = false;
};

// The body a garment is made for, and a name for it. Only model files for now;
// a database id (--body ID --db FILE) or the measurement flags of `generate`
// slot in here.
struct GarmentBody {
  FeatureModel model;
  std::string id;
};

GarmentBody load_garment_body(const GarmentArgs& args) {
  if (args.model.empty())
    throw InvalidInputError("garment: give the body with --model BODY.model.json");
  GarmentBody b;
  b.model = read_model(args.model);
  std::string stem = fs::path(args.model).filename().string();
  for (const std::string suffix : {".model.json", ".json"})
    if (stem.size() > suffix.size() && stem.ends_with(suffix)) {
      stem.resize(stem.size() - suffix.size());
      break;
    }
  b.id = stem;
  return b;
}

// "bust=80,waist=60,hip=60": any subset, in mm.
Ease parse_ease(const std::string& text) {
  Ease e;
  if (text.empty()) return e;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    double* slot = key == "bust"    ? &e.bust
                   : key == "waist" ? &e.waist
                   : key == "hip"   ? &e.hip
                                    : nullptr;
    if (eq == std::string::npos || !slot)
      throw InvalidInputError(
          "--ease '" + text +
          "': expected zone=mm items for bust, waist, hip, e.g. bust=80,waist=60");
    try {
      std::size_t used = 0;
      *slot = std::stod(item.substr(eq + 1), &used);
      if (used != item.size() - eq - 1 || !std::isfinite(*slot)) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InvalidInputError("--ease '" + text + "': '" + item + "' is not zone=number");
    }
  }
  return e;
}

void run_garment(const GarmentArgs& args) {
  const GarmentType type = parse_garment_type(args.type);
  const Ease ease = parse_ease(args.ease);
  const GarmentBody body = load_garment_body(args);
  GarmentOptions opts;
  opts.type = type;
  opts.ease = ease;
  opts.seam_allowance_mm = args.seam_allowance;
  Garment g;
  try {
    g = make_garment(body.model, opts);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(args.model + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError(args.model + ": " + e.what());
  }
  const auto files = write_garment(g, args.output);
  std::istringstream report(g.brief_report());
  for (std::string line; std::getline(report, line);) log(line);
  log(fmt::format("wrote {} files into {}", files.size(), args.output));
  if (args.json) {
    nlohmann::json doc = garment_summary(g);
    doc["body"] = body.id;
    doc["source"] = args.model;
    auto& list = doc["files"] = nlohmann::json::array();
    for (const auto& f : files) list.push_back(f.string());
    print_json(doc);
    return;
  }
  std::cout << fmt::format("{:<16} {:>6} {:>5} {:>8} {:>8} {:>8} {:>9}\n", "piece", "verts",
                           "darts", "rms_%", "max_%", "area_%", "sew_mm");
  for (const auto& p : g.pieces)
    std::cout << fmt::format("{:<16} {:>6} {:>5} {:>8.2f} {:>8.2f} {:>8.2f} {:>9.1f}\n", p.name,
                             p.mesh.vertices.rows(), p.darts.size(), 100 * p.strain.rms,
                             100 * p.strain.max, 100 * p.strain.area_change, sew_line_length(p));
  for (const auto& c : g.girths)
    std::cout << fmt::format("{} girth: body {:.1f} + ease {:.1f} -> garment {:.1f} mm\n", c.level,
                             c.body, c.ease, c.garment);
}

}  // namespace

void register_garment(CLI::App& app) {
  auto args = std::make_shared<GarmentArgs>();
  auto* cmd = app.add_subcommand("garment",
                                 "A garment prototype for a body: 3D garment (glb, obj), pattern "
                                 "pieces (svg, AAMA/ASTM D6673 dxf) and "
                                 "a preview");
  cmd->add_option("--model", args->model, "Body feature model (*.model.json)")->required();
  cmd->add_option("--type", args->type, "Garment")
      ->check(CLI::IsMember({"bodice", "dress", "skirt"}))
      ->capture_default_str();
  cmd->add_option("--ease", args->ease,
                  "Girth ease per zone in mm, e.g. bust=80,waist=60,hip=60 (the default)");
  cmd->add_option("--seam-allowance", args->seam_allowance, "Seam allowance, mm")
      ->check(CLI::Range(0.0, 50.0))
      ->capture_default_str();
  cmd->add_option("-o,--output", args->output, "Folder to write the files into")->required();
  cmd->add_flag("--json", args->json, "Print the summary as JSON on stdout");
  cmd->callback([args] { run_garment(*args); });
}

}  // namespace sartor::cli
