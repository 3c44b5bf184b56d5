// sartor scan-sim MESH -o SCAN.ply: scan a body mesh (any file read_mesh reads, or a
// sartor feature model *.model.json) with the simulated four-tower scanner, and
// write the points and a JSON sidecar (SCAN.json) with what the scanner did.
#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "cli/common.h"
#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/model_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/synth/simulate_scan.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct ScanSimArgs {
  std::string input;              // mesh file or *.model.json
  std::string output;             // PLY to write
  std::size_t points = 400'000;   // approximate body points
  std::uint64_t seed = 1;         // seeds the pose, noise and holes
  double noise_mm = 1.0;          // range noise sd
  bool no_random_pose = false;    // keep the body at the booth centre, at --yaw
  double yaw_deg = 0;             // yaw with --no-random-pose
  bool floor = false;             // add floor points around the feet
  std::string units = "auto";     // units of a mesh file: auto, mm, cm, dm, m, inch
  std::string up = "auto";        // up axis of a mesh file: auto, x, y, z
  bool json = false;              // print the sidecar on stdout too
};

bool is_model_file(const fs::path& p) {
  const std::string name = p.filename().string();
  return name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
}

// How a foreign mesh was brought into sartor's frame (mm, z up, soles at z = 0).
struct FrameFix {
  std::string units = "mm";
  double scale = 1;         // file units to mm
  char up = 'z';            // the file's up axis
  Vec3 translation = Vec3::Zero();  // mm, applied after scaling and rotating
};

// DESIGN.md: inputs in other units or axes are converted at the boundary, detected
// from the body's height and longest axis. A standing body is 0.5-2.6 m tall and
// taller than it is wide (arms in an A-pose, not a T-pose).
FrameFix fix_frame(TriMesh& mesh, const ScanSimArgs& args) {
  FrameFix fix;
  const Eigen::RowVector3d lo = mesh.vertices.colwise().minCoeff();
  const Eigen::RowVector3d hi = mesh.vertices.colwise().maxCoeff();
  const Eigen::RowVector3d extent = hi - lo;
  Eigen::Index longest = 0;
  extent.maxCoeff(&longest);

  if (args.up == "auto") fix.up = "xyz"[longest];
  else fix.up = args.up[0];
  const double height = extent[fix.up - 'x'];

  static const std::pair<const char*, double> kUnits[] = {
      {"mm", 1.0}, {"cm", 10.0}, {"dm", 100.0}, {"m", 1000.0}, {"inch", 25.4}};
  if (args.units == "auto") {
    bool found = false;
    for (const auto& [name, mm] : kUnits) {
      if (std::string(name) == "inch") continue;  // never guessed: it overlaps cm
      if (height * mm >= 500 && height * mm <= 2600) {
        fix.units = name, fix.scale = mm, found = true;
        break;
      }
    }
    if (!found) {
      throw InvalidInputError(fmt::format(
          "{}: cannot tell the mesh's units: it is {:g} units tall along {}, which is no body "
          "height in mm, cm, dm or m; pass --units",
          args.input, height, fix.up));
    }
  } else {
    for (const auto& [name, mm] : kUnits)
      if (args.units == name) fix.units = name, fix.scale = mm;
    if (height * fix.scale < 500 || height * fix.scale > 2600)
      log(fmt::format("warning: {} is {:.0f} mm tall in {} with {} up; is that a body?", args.input,
                      height * fix.scale, fix.units, fix.up));
  }

  // Cyclic permutations of the axes are rotations, so faces stay outward.
  Points v(mesh.vertices.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const double x = mesh.vertices(i, 0), y = mesh.vertices(i, 1), z = mesh.vertices(i, 2);
    if (fix.up == 'z') v.row(i) << x, y, z;
    else if (fix.up == 'y') v.row(i) << z, x, y;  // y-up files face +z: front becomes +x
    else v.row(i) << y, z, x;
  }
  v *= fix.scale;
  const Eigen::RowVector3d vlo = v.colwise().minCoeff(), vhi = v.colwise().maxCoeff();
  const Eigen::RowVector3d centre = 0.5 * (vlo + vhi);
  // Soles to z = 0; a body standing well off the booth axis is moved onto it.
  fix.translation.z() = 0.0 - vlo.z();
  if (std::hypot(centre.x(), centre.y()) > 200) fix.translation.head<2>() = -centre.head<2>().transpose();
  v.rowwise() += fix.translation.transpose();
  mesh.vertices = std::move(v);
  return fix;
}

void run_scan_sim(const ScanSimArgs& args) {
  if (args.points < 1) throw InvalidInputError("--points must be at least 1");
  if (!(args.noise_mm >= 0)) throw InvalidInputError("--noise must be >= 0 mm");
  const fs::path input(args.input), output(args.output);
  fs::path sidecar = output;
  sidecar.replace_extension(".json");
  if (sidecar == output)
    throw InvalidInputError(args.output + ": the scan cannot be a .json file (that is its sidecar)");

  nlohmann::json doc;
  doc["source"] = args.input;
  TriMesh mesh;
  if (is_model_file(input)) {
    const FeatureModel model = read_model(input);
    mesh = build_mesh(model);
    doc["source_kind"] = "feature-model";
    doc["true_measurements"] = measurements_to_json(measure(model));
  } else {
    mesh = read_mesh(input);
    const FrameFix fix = fix_frame(mesh, args);
    doc["source_kind"] = "mesh";
    doc["frame"] = {{"units", fix.units},
                    {"scale_to_mm", fix.scale},
                    {"up_axis", std::string(1, fix.up)},
                    {"translation_mm", {fix.translation.x(), fix.translation.y(), fix.translation.z()}}};
    if (fix.units != "mm" || fix.up != 'z' || !fix.translation.isZero())
      log(fmt::format("{}: converted from {} with {} up (then moved by {:.1f}, {:.1f}, {:.1f} mm)",
                      args.input, fix.units, fix.up, fix.translation.x(), fix.translation.y(),
                      fix.translation.z()));
  }
  log(fmt::format("scanning {} ({} vertices, {} triangles, {:.0f} mm tall)", args.input,
                  mesh.vertices.rows(), mesh.faces.rows(), mesh.vertices.col(2).maxCoeff()));

  ScanSimOptions opts{.target_points = args.points,
                      .range_noise_mm = args.noise_mm,
                      .random_pose = !args.no_random_pose,
                      .yaw_deg = args.yaw_deg,
                      .floor_patch = args.floor};
  const ScanSimResult scan = simulate_scan(mesh, opts, args.seed);
  write_points_ply(output, scan.points,
                   fmt::format("sartor scan-sim {} seed {}", input.filename().string(), args.seed));

  doc["scan_file"] = output.filename().string();
  doc["seed"] = args.seed;
  doc["options"] = {{"target_points", opts.target_points},
                    {"range_noise_mm", opts.range_noise_mm},
                    {"random_pose", opts.random_pose},
                    {"floor_patch", opts.floor_patch},
                    {"towers", opts.towers},
                    {"cameras_per_tower", opts.cameras_per_tower},
                    {"tower_distance_mm", opts.tower_distance_mm}};
  doc["yaw_deg"] = scan.yaw_deg;
  doc["offset_mm"] = {scan.offset.x(), scan.offset.y(), scan.offset.z()};
  doc["points"] = scan.points.rows();
  doc["body_points"] = scan.body_points;
  doc["floor_points"] = scan.floor_points;
  doc["stray_points"] = scan.stray_points;
  doc["cluster_points"] = scan.cluster_points;
  doc["missed_area_fraction"] = scan.missed_area_fraction;
  detail::write_file_atomically(sidecar, doc.dump(1) + "\n");

  log(fmt::format("wrote {}: {} points ({} body, {} floor, {} stray, {} in clusters), yaw {:.1f} "
                  "deg, offset ({:.1f}, {:.1f}) mm, {:.1f}% of the surface unseen; sidecar {}",
                  args.output, scan.points.rows(), scan.body_points, scan.floor_points,
                  scan.stray_points, scan.cluster_points, scan.yaw_deg, scan.offset.x(),
                  scan.offset.y(), 100 * scan.missed_area_fraction, sidecar.string()));
  if (args.json) print_json(doc);
}

}  // namespace

void register_scan_sim(CLI::App& app) {
  auto args = std::make_shared<ScanSimArgs>();
  auto* cmd = app.add_subcommand(
      "scan-sim",
      "Scan a body mesh (OBJ, PLY, STL, GLB, DRC or a sartor *.model.json) with the simulated "
      "four-tower scanner; writes the points (binary PLY) and a JSON sidecar beside them");
  cmd->add_option("mesh", args->input, "Body mesh or sartor feature model (*.model.json)")
      ->required();  // no CLI::ExistingFile: the readers name a missing file or a folder, exit 1
  cmd->add_option("-o,--output", args->output, "Scan to write (PLY); the sidecar gets .json")
      ->required();
  cmd->add_option("--points", args->points, "Approximate body points")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the pose, noise and holes")->capture_default_str();
  cmd->add_option("--noise", args->noise_mm, "Range noise sd along each ray, mm")->capture_default_str();
  cmd->add_flag("--no-random-pose", args->no_random_pose,
                "Keep the body at the booth centre (at --yaw) instead of a random yaw and offset");
  cmd->add_option("--yaw", args->yaw_deg, "Yaw in degrees with --no-random-pose")->capture_default_str();
  cmd->add_flag("--floor", args->floor, "Add a patch of floor points around the feet");
  cmd->add_option("--units", args->units, "Units of a mesh file (auto: from the body's height)")
      ->check(CLI::IsMember({"auto", "mm", "cm", "dm", "m", "inch"}))
      ->capture_default_str();
  cmd->add_option("--up", args->up, "Up axis of a mesh file (auto: its longest axis)")
      ->check(CLI::IsMember({"auto", "x", "y", "z"}))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print the sidecar JSON on stdout too");
  cmd->callback([args] { run_scan_sim(*args); });
}

}  // namespace sartor::cli
