// sartor view MESH... -o view.html: one self-contained HTML page (WebGL, works
// offline) showing the meshes side by side, to turn and zoom in a browser.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli/common.h"
#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/io/html_view.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct ViewArgs {
  std::vector<std::string> inputs;  // meshes (GLB/OBJ/PLY/STL/DRC) or *.model.json
  std::string output;               // the page to write
  std::string title;                // "" for the file names
  bool json = false;                // print a summary on stdout
};

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void run_view(const ViewArgs& args) {
  const fs::path output(args.output);
  if (fs::is_directory(output))
    throw InvalidInputError(args.output + ": is a directory; give -o FILE.html");
  // Every input is read before anything is written, so a bad one leaves no page.
  std::vector<ViewMesh> meshes;
  for (const std::string& input : args.inputs) {
    ViewMesh m;
    m.name = fs::path(input).filename().string();
    if (ends_with(input, ".json")) {
      m.mesh = build_mesh(read_model(input));
    } else {
      m.mesh = read_mesh(input);
    }
    meshes.push_back(std::move(m));
  }
  HtmlViewOptions opts;
  if (!args.title.empty()) {
    opts.title = args.title;
  } else {
    opts.title = "sartor view: ";
    for (std::size_t i = 0; i < meshes.size(); ++i) opts.title += (i ? ", " : "") + meshes[i].name;
  }
  std::string page;
  try {
    page = html_view_page(meshes, opts);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(args.output + ": " + e.what());
  }
  detail::write_file_atomically(output, page);

  nlohmann::json doc{{"output", args.output}, {"bytes", page.size()}, {"meshes", nlohmann::json::array()}};
  for (std::size_t i = 0; i < meshes.size(); ++i)
    doc["meshes"].push_back({{"file", args.inputs[i]},
                             {"vertices", meshes[i].mesh.vertices.rows()},
                             {"triangles", meshes[i].mesh.faces.rows()}});
  if (args.json) print_json(doc);
  log(fmt::format("wrote {} ({} meshes, {:.1f} KB)", args.output, meshes.size(),
                  static_cast<double>(page.size()) / 1024));
}

}  // namespace

void register_view(CLI::App& app) {
  auto args = std::make_shared<ViewArgs>();
  auto* cmd = app.add_subcommand(
      "view",
      "Write one self-contained HTML page (WebGL, works offline) showing meshes side by side: "
      "GLB, OBJ, PLY, STL, DRC or sartor *.model.json");
  cmd->add_option("meshes", args->inputs, "Meshes or feature models, shown left to right")
      ->required();
  cmd->add_option("-o,--output", args->output, "HTML page to write")->required();
  cmd->add_option("--title", args->title, "Page title (default: the file names)");
  cmd->add_flag("--json", args->json, "Print what was written (file, meshes, sizes) on stdout");
  cmd->callback([args] { run_view(*args); });
}

}  // namespace sartor::cli
