// sartor generate --surrogate FILE --sex S --stature ... [--from FILE] [--force]
// [-o body.glb|obj|ply|stl] [--model out.json] [--measurements out.smis|vit|json]:
// a body from tape measurements, with every catalogue measurement of the result.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/common.h"
#include "modeling/body/build_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "db/schema.h"
#include "db/store.h"
#include "surrogate/generate.h"
#include "surrogate/surrogate.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;
using namespace sartor::surrogate;

struct GenerateArgs {
  std::string surrogate;      // surrogate JSON written by `sartor train`
  std::string db;             // or the newest surrogate stored in a database
  std::string sex;            // "" when the file holds one sex only
  std::string from;           // measurement file (.smis, .vit, sartor or FreeSewing JSON)
  std::map<std::string, double> flags;  // catalogue name -> value from --<name> flags
  bool force = false;         // warn instead of refusing
  std::string output;         // mesh file
  std::string model;          // feature-model file
  std::string measurements;   // measurement file
  bool json = false;
};

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string fmt_value(double v) { return std::isfinite(v) ? fmt::format("{:.1f}", v) : "-"; }

void run_generate(const GenerateArgs& args) {
  // Check every output name before any work, so a bad one leaves nothing written.
  if (!args.output.empty()) {
    const std::string ext = lower_extension(args.output);
    if (ext != "glb" && ext != "obj" && ext != "ply" && ext != "stl")
      throw InvalidInputError(fmt::format("{}: the body mesh must be .glb, .obj, .ply or .stl", args.output));
  }
  std::string meas_format;
  if (!args.measurements.empty()) {
    meas_format = lower_extension(args.measurements);
    if (meas_format != "smis" && meas_format != "vit" && meas_format != "json")
      throw InvalidInputError(fmt::format("{}: measurements are written as .smis, .vit or .json",
                                          args.measurements));
  }
  if (!args.model.empty() && lower_extension(args.model) != "json")
    throw InvalidInputError(fmt::format("{}: a feature model is written as .json", args.model));

  std::map<std::string, double> given;
  if (!args.from.empty()) {
    // A file may hold every measurement of a body; pinning all of them at once is
    // over-determined, so only the tape measurements the surrogate is built for are
    // taken from it (flags may add others).
    int ignored = 0;
    for (const auto& [name, value] : read_measurement_file(args.from)) {
      const auto& keys = key_measurements();
      if (std::find(keys.begin(), keys.end(), name) != keys.end() || name == "omphalion_waist_girth")
        given[name] = value;
      else
        ++ignored;
    }
    if (ignored) log(fmt::format("{}: using {} key measurements, ignoring {} others", args.from, given.size(), ignored));
  }
  for (const auto& [name, value] : args.flags) {
    if (given.count(name) && given[name] != value)
      log(fmt::format("--{} {} overrides {} from {}", builtin_catalogue().measurements[std::size_t(
                          builtin_catalogue().index(name))].flag().substr(2), value, given[name], args.from));
    given[name] = value;
  }
  if (given.empty())
    throw InvalidInputError("no measurements: give some (--stature, --bust-girth, ...) or --from FILE");

  if (args.surrogate.empty() == args.db.empty())
    throw InvalidInputError("give exactly one of --surrogate FILE and --db FILE");
  std::vector<Surrogate> models;
  if (!args.db.empty()) {
    db::Database store = db::open_store(args.db, {.read_only = true});
    for (const char* sx : {"female", "male"}) {
      if (!args.sex.empty() && args.sex != sx) continue;
      if (auto rec = db::get_surrogate(store, sx)) {
        nlohmann::json doc;
        try {
          doc = nlohmann::json::parse(rec->model_json);
        } catch (const std::exception& e) {
          throw InvalidInputError(fmt::format("{}: the stored {} surrogate is not JSON ({})", args.db, sx, e.what()));
        }
        for (auto& m : surrogates_from_json(doc, args.db)) models.push_back(std::move(m));
      }
    }
    if (models.empty())
      throw InvalidInputError(fmt::format("{}: no {}surrogate stored; run `sartor train --db {}` first", args.db,
                                          args.sex.empty() ? "" : args.sex + " ", args.db));
  } else {
    models = read_surrogates(args.surrogate);
  }
  const std::string source = args.db.empty() ? args.surrogate : args.db;
  const Surrogate* s = nullptr;
  if (args.sex.empty()) {
    if (models.size() != 1)
      throw InvalidInputError(fmt::format("{} holds surrogates of both sexes; choose one with --sex",
                                          source));
    s = &models.front();
  } else {
    const Sex want = parse_sex(args.sex);
    for (const auto& m : models)
      if (m.sex() == want) s = &m;
    if (!s) throw InvalidInputError(fmt::format("{}: no {} surrogate in it", source, args.sex));
  }

  GenerateResult r;
  try {
    r = generate(*s, given, {.force = args.force});
  } catch (const InvalidInputError& e) {
    // The library names its option; here the user's handle is the flag.
    std::string msg = e.what();
    const std::string lib = "(force to generate anyway)";
    if (const auto at = msg.find(lib); at != std::string::npos) msg.replace(at, lib.size(), "(--force generates anyway)");
    throw InvalidInputError(msg);
  }
  for (const auto& w : r.warnings) log("warning: " + w + " (--force)");
  log(r.brief_report());

  if (!args.output.empty()) {
    write_mesh(args.output, build_mesh(r.model));
    log("wrote " + args.output);
  }
  if (!args.model.empty()) {
    write_model(args.model, r.model);
    log("wrote " + args.model);
  }
  if (!args.measurements.empty()) {
    MeasurementFileOptions fo;
    fo.gender = to_string(s->sex());
    fo.notes = "generated by sartor from tape measurements";
    if (meas_format == "smis") {
      write_smis(args.measurements, r.measured.values, fo);
    } else if (meas_format == "vit") {
      write_vit(args.measurements, r.measured.values, fo);
    } else {
      nlohmann::json doc = measurements_to_json(r.measured);
      nlohmann::json pi = nlohmann::json::object();
      for (const auto& v : r.values)
        if (!v.is_given && std::isfinite(v.lower)) pi[v.name] = {v.lower, v.upper};
      doc["sex"] = to_string(s->sex());
      doc["given"] = given;
      doc["prediction_intervals_95"] = pi;
      detail::write_file_atomically(args.measurements, doc.dump(1) + "\n");
    }
    log("wrote " + args.measurements);
  }

  if (args.json) {
    nlohmann::json values = nlohmann::json::object();
    for (const auto& v : r.values) {
      nlohmann::json e = {{"value", std::isfinite(v.value) ? nlohmann::json(v.value) : nlohmann::json()},
                          {"unit", v.unit},
                          {"given", v.is_given}};
      if (v.is_given) e["target"] = v.target;
      else if (std::isfinite(v.lower)) e["interval95"] = {v.lower, v.upper};
      values[v.name] = e;
    }
    print_json({{"sex", to_string(s->sex())},
                {"given", given},
                {"measurements", values},
                {"max_input_error_mm", r.max_input_error_mm},
                {"worst_input", r.worst_input},
                {"iterations", r.iterations},
                {"input_mahalanobis", r.input_mahalanobis},
                {"input_limit", r.input_limit},
                {"shape_mahalanobis", r.shape_mahalanobis},
                {"seconds", r.seconds},
                {"warnings", r.warnings}});
    return;
  }
  std::string table = fmt::format("{:<28} {:>9} {:<4} {}\n", "measurement", "value", "unit", "input / 95% interval");
  for (const auto& v : r.values) {
    std::string note;
    if (v.is_given) note = fmt::format("given {:.1f}", v.target);
    else if (std::isfinite(v.lower)) note = fmt::format("{:.1f} .. {:.1f}", v.lower, v.upper);
    table += fmt::format("{:<28} {:>9} {:<4} {}\n", v.name, fmt_value(v.value), v.unit, note);
  }
  std::cout << table;
}

}  // namespace

void register_generate(CLI::App& app) {
  auto args = std::make_shared<GenerateArgs>();
  auto* cmd = app.add_subcommand(
      "generate",
      "Generate a body from tape measurements with a trained surrogate: every given measurement "
      "within 1 mm on the body, the rest with 95% prediction intervals");
  cmd->add_option("--surrogate", args->surrogate, "Surrogate file written by `sartor train`");
  cmd->add_option("--db", args->db, "Use the newest surrogate stored in this database (`sartor train --db`)");
  cmd->add_option("--sex", args->sex, "female or male (may be left out when the file holds one)")
      ->check(CLI::IsMember({"female", "male"}));
  cmd->add_option("--from", args->from, "Measurements from a file (.smis, .vit, sartor or FreeSewing JSON)");
  // One flag per catalogue measurement (--stature, --bust-girth, ...), in millimetres.
  for (const auto& spec : builtin_catalogue().measurements) {
    const std::string name = spec.name;
    cmd->add_option_function<double>(
           spec.flag(), [args, name](const double& v) { args->flags[name] = v; },
           fmt::format("{} ({})", name, spec.unit))
        ->group("Measurements");
  }
  cmd->add_flag("--force", args->force, "Warn instead of refusing implausible measurements");
  cmd->add_option("-o,--output", args->output, "Body mesh to write (.glb, .obj, .ply, .stl)");
  cmd->add_option("--model", args->model, "Feature model to write (.json)");
  cmd->add_option("--measurements", args->measurements,
                  "All measurements of the body to write (.smis, .vit, or .json with intervals)");
  cmd->add_flag("--json", args->json, "Print the result as JSON instead of a table");
  cmd->callback([args] {
    // Where the surrogate comes from is a usage matter (exit code 2).
    if (args->surrogate.empty() && args->db.empty()) throw CLI::RequiredError("--surrogate FILE or --db FILE");
    run_generate(*args);
  });
}

}  // namespace sartor::cli
