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

#include <map>

#include "cli/common.h"
#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/catalogue.h"
#include "modeling/synth/population.h"
#include "surrogate/generate.h"
#include "surrogate/surrogate.h"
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
  std::string body;   // a subject of --db (id or external id)
  std::string db;     // database: --body, or its stored surrogate for the measurement flags
  std::string surrogate;  // surrogate file for the measurement flags
  std::string sex;
  std::map<std::string, double> given;  // measurement flags, catalogue name -> mm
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
  const int sources = int(!args.model.empty()) + int(!args.body.empty()) + int(!args.given.empty());
  if (sources != 1)
    throw InvalidInputError("garment: give the body one way: --model BODY.model.json, --body ID --db FILE, "
                            "or measurement flags (--stature ... with --surrogate FILE or --db FILE)");
  GarmentBody b;
  if (!args.body.empty()) {
    if (args.db.empty()) throw InvalidInputError("garment: --body needs --db FILE");
    db::Database store = db::open_store(args.db, {.read_only = true});
    const db::StoredBody body = db::load_body(store, db::resolve_subject(store, args.body));
    b.model = body.model;
    b.id = body.subject.external_id.empty() ? fmt::format("subject-{}", body.id) : body.subject.external_id;
    return b;
  }
  if (!args.given.empty()) {
    // Made to measure: the generator's body for these measurements.
    if (args.surrogate.empty() == args.db.empty())
      throw InvalidInputError("garment: measurement flags need exactly one of --surrogate FILE and --db FILE");
    if (args.sex.empty()) throw InvalidInputError("garment: measurement flags need --sex female|male");
    const Sex want = parse_sex(args.sex);
    std::vector<surrogate::Surrogate> models;
    if (!args.db.empty()) {
      db::Database store = db::open_store(args.db, {.read_only = true});
      const auto rec = db::get_surrogate(store, args.sex);
      if (!rec) throw InvalidInputError(fmt::format("{}: no {} surrogate stored; run `sartor train --db {}` first",
                                                    args.db, args.sex, args.db));
      models = surrogate::surrogates_from_json(nlohmann::json::parse(rec->model_json), args.db);
    } else {
      models = surrogate::read_surrogates(args.surrogate);
    }
    for (const auto& m : models)
      if (m.sex() == want) {
        const surrogate::GenerateResult r = surrogate::generate(m, args.given, {});
        log(r.brief_report());
        b.model = r.model;
        b.id = "made-to-measure";
        return b;
      }
    throw InvalidInputError(fmt::format("{}: no {} surrogate", args.db.empty() ? args.surrogate : args.db, args.sex));
  }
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
    throw InvalidInputError((args.model.empty() ? body.id : args.model) + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError((args.model.empty() ? body.id : args.model) + ": " + e.what());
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
  cmd->add_option("--model", args->model, "Body feature model (*.model.json)");
  cmd->add_option("--body", args->body, "A stored subject (id or external id) of --db");
  cmd->add_option("--db", args->db, "Database: the --body, or its surrogate for the measurement flags");
  cmd->add_option("--surrogate", args->surrogate, "Surrogate file for the measurement flags");
  cmd->add_option("--sex", args->sex, "Sex of the made-to-measure body (with measurement flags)");
  // The measurement flags of `generate`: every catalogue length in mm.
  for (const auto& m : builtin_catalogue().measurements) {
    if (m.unit != "mm") continue;
    const std::string name = m.name;
    cmd->add_option_function<double>(m.flag(), [args, name](double v) { args->given[name] = v; },
                                     "Made to measure: " + name + " (mm)");
  }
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
