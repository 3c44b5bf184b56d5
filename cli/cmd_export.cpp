// sartor export MODEL.model.json | ID --db FILE --format
// glb|obj|ply|stl|json|csv|smis|vit|freesewing -o OUT: a body as a mesh, or its
// measurements as JSON, CSV or a pattern program's measurement file. From a
// database the stored mesh (decoded, hash checked) and measurements are exported.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "cli/common.h"
#include "db/schema.h"
#include "db/store.h"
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
using namespace sartor::modeling;

struct ExportArgs {
  std::string body;     // what to export: a *.model.json file, or with --db an id or external id
  std::string db;       // database file ("" for a model file)
  std::string format;   // one of kFormats; "" to take it from the output's extension
  std::string output;   // file to write; "-" for stdout (text formats)
  std::string unit = "mm";  // unit of .smis / .vit files
};

const std::vector<std::string> kFormats{"glb", "obj", "ply", "stl", "json",
                                        "csv", "smis", "vit", "freesewing"};

bool is_mesh_format(const std::string& f) { return f == "glb" || f == "obj" || f == "ply" || f == "stl"; }

// A body to export and a name for it.
struct LoadedBody {
  FeatureModel model;
  std::string id;  // file stem, or the database's external id
  std::string sex = "unknown";
  std::optional<TriMesh> mesh;              // stored mesh (database); else built from the model
  std::optional<Measurements> measurements; // stored values (database); else measured
};

// Where bodies come from: a model file, or a database (an id or external id).
using BodyLoader = std::function<LoadedBody(const std::string& ref)>;

LoadedBody load_model_file(const std::string& ref) {
  LoadedBody b;
  b.model = read_model(ref);
  std::string stem = fs::path(ref).filename().string();
  for (const char* suffix : {".model.json", ".json"}) {
    const std::string s(suffix);
    if (stem.size() > s.size() && stem.compare(stem.size() - s.size(), s.size(), s) == 0) {
      stem.resize(stem.size() - s.size());
      break;
    }
  }
  b.id = stem;
  return b;
}

BodyLoader loader_for(const ExportArgs& args) {
  if (args.db.empty()) return load_model_file;
  const std::string file = args.db;
  return [file](const std::string& ref) {
    auto database = db::open_store(file, {.read_only = true});
    db::StoredBody stored = db::load_body(database, db::resolve_subject(database, ref));
    LoadedBody b;
    b.model = std::move(stored.model);
    b.id = stored.subject.external_id;
    b.sex = stored.subject.sex;
    b.mesh = std::move(stored.mesh);
    b.measurements = std::move(stored.measurements);
    return b;
  };
}

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string resolve_format(const ExportArgs& args) {
  if (!args.format.empty()) {
    if (is_mesh_format(args.format) && args.output != "-") {
      const std::string ext = lower_extension(args.output);
      // write_mesh picks the encoder by extension, so the two must agree.
      if (ext != args.format)
        throw InvalidInputError(fmt::format("{}: --format {} needs a .{} file name", args.output,
                                            args.format, args.format));
    }
    return args.format;
  }
  const std::string ext = lower_extension(args.output);
  for (const auto& f : kFormats)
    if (f == ext) return f;
  throw InvalidInputError(fmt::format(
      "{}: cannot tell the format from the extension; pass --format ({})", args.output,
      fmt::join(kFormats, ", ")));
}

std::string measurements_csv(const Measurements& m) {
  const Catalogue& cat = builtin_catalogue();
  std::string out = "name,value,unit\n";
  for (std::size_t i = 0; i < cat.size(); ++i) {
    const double v = m.values[i];
    out += fmt::format("{},{},{}\n", cat.measurements[i].name,
                       std::isfinite(v) ? fmt::format("{:.2f}", v) : "", cat.measurements[i].unit);
  }
  return out;
}

void write_text(const std::string& output, const std::string& text) {
  if (output == "-") std::cout << text;
  else detail::write_file_atomically(output, text);
}

void run_export(const ExportArgs& args) {
  const std::string format = resolve_format(args);
  if (is_mesh_format(format) && args.output == "-")
    throw InvalidInputError("--format " + format + " writes a file; give -o FILE." + format);
  const LoadedBody body = loader_for(args)(args.body);

  if (is_mesh_format(format)) {
    const TriMesh mesh = body.mesh ? *body.mesh : build_mesh(body.model);
    write_mesh(args.output, mesh);
    log(fmt::format("wrote {}: {} vertices, {} triangles", args.output, mesh.vertices.rows(),
                    mesh.faces.rows()));
    return;
  }

  BodyMeasurement measured;
  if (body.measurements) measured.values = *body.measurements;
  else measured = measure(body.model);
  MeasurementFileOptions file_opts;
  file_opts.unit = args.unit;
  file_opts.given_name = body.id;
  if (body.sex == "female" || body.sex == "male") file_opts.gender = body.sex;
  std::string text;
  if (format == "json") {
    nlohmann::json doc = measurements_to_json(measured);
    doc["id"] = body.id;
    doc["source"] = args.db.empty() ? args.body : args.db;
    text = doc.dump(1) + "\n";
  } else if (format == "csv") {
    text = measurements_csv(measured.values);
  } else if (format == "smis") {
    text = measurements_to_smis(measured.values, file_opts);
  } else if (format == "vit") {
    text = measurements_to_vit(measured.values, file_opts);
  } else {
    text = measurements_to_freesewing(measured.values, file_opts);
  }
  write_text(args.output, text);
  if (args.output != "-")
    log(fmt::format("wrote {} ({} measurements of {}, {} bytes)", args.output, format, body.id,
                    text.size()));
}

}  // namespace

void register_export(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand(
      "export",
      "Export a body: its mesh (glb, obj, ply, stl) or its measurements (json, csv, Seamly2D "
      "smis, Valentina vit, FreeSewing JSON)");
  cmd->add_option("body", args->body, "Feature model file (*.model.json), or with --db a body id or external id")
      ->required();
  cmd->add_option("--db", args->db, "Database to export the body from");
  cmd->add_option("--format,-f", args->format, "Output format (default: from -o's extension)")
      ->check(CLI::IsMember(kFormats));
  cmd->add_option("-o,--output", args->output, "File to write ('-': stdout, for text formats)")
      ->required();
  cmd->add_option("--unit", args->unit, "Length unit of smis / vit files")
      ->check(CLI::IsMember({"mm", "cm", "inch"}))
      ->capture_default_str();
  cmd->callback([args] { run_export(*args); });
}

}  // namespace sartor::cli
