#pragma once
/// \file The whole scan pipeline: a raw point cloud in, the fixed-topology feature
/// model, its mesh and every catalogue measurement out, with a quality report.
/// Steps: normalize_frame (units, up axis), filter_noise (Wang-Chang-Yuen §4.1),
/// orient (§4.2), key features and landmarks (§5.1, §6), sections and polar
/// contours (§5.2) with holes filled (§5.4), and per-section key points and
/// tensions fitted with Ceres (Wang-Qin-Guan eq. 5).
///
///     ScanResult r = process_scan(read_scan("subject.ply").points,
///                                 {}, "subject.ply");
///     double bust = r.measured.values["bust_girth"];
///     write_mesh("subject.glb", r.mesh);
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "modeling/body/measure.h"
#include "modeling/core/feature_model.h"
#include "modeling/scan/filter_noise.h"
#include "modeling/scan/normalize_frame.h"
#include "modeling/scan/orient.h"

namespace sartor::modeling {

/// Options of process_scan.
struct ScanOptions {
  NormalizeOptions frame;   ///< units and up axis (automatic by default)
  FilterNoiseOptions noise;
  OrientOptions orientation;
};

/// How one landmark or key level was found.
struct LandmarkReport {
  std::string name;
  double value_mm = 0;      ///< its height (or the measured quantity), mm
  bool fell_back = false;   ///< the rule failed; the default proportion (§8) was used
  std::string rule;         ///< which rule found it, or why it fell back
};

/// A girth at an extreme over a range of horizontal slices: how a slicing
/// program or a tape moved up and down finds "the largest hip" or "the
/// smallest waist" (the MakeHuman references' definitions, data README). The
/// catalogue's girths are taken at landmarks instead (ANSUR's definitions):
/// the hip at the buttocks' greatest protrusion, the calf above the knee.
struct ExtremalGirth {
  std::string name;         ///< e.g. "hip_girth_max"
  double value_mm = 0;      ///< the slice's convex-hull perimeter (a tape bridges hollows)
  double level_mm = 0;      ///< the slice's height above the soles
  std::string range;        ///< where it was sought
};

/// Fit quality of one section.
struct SectionFit {
  std::string name;
  int samples = 0;          ///< polar samples with scan data
  int holes = 0;            ///< polar samples without data (filled, §5.4)
  double rms_mm = 0;        ///< RMS radial residual of the fitted spline
  double max_mm = 0;
};

/// What the pipeline found, for the user and for the database.
struct ScanReport {
  std::size_t input_points = 0;
  std::size_t kept_points = 0;
  std::size_t removed_outliers = 0, removed_floor = 0, removed_isolated = 0,
              removed_clusters = 0;
  std::string unit;                 ///< the file's unit ("mm", "cm", "m", "in")
  bool unit_detected = false;
  int up_axis = 2;                  ///< 0 x, 1 y, 2 z
  bool up_detected = false;
  double yaw_deg = 0;               ///< the turn applied about z
  double facing_deg = 0;            ///< where the body faced in the input
  std::vector<LandmarkReport> landmarks;
  std::vector<SectionFit> sections;
  std::vector<ExtremalGirth> extremal_girths;
  double seconds = 0;               ///< wall time of the whole pipeline
  nlohmann::json to_json() const;
  std::string brief_report() const;
};

/// The pipeline's result.
struct ScanResult {
  FeatureModel model;        ///< of the builtin topology
  BodyMeasurement measured;  ///< measure(model)
  TriMesh mesh;              ///< build_mesh(model)
  ScanReport report;
};

/// \brief Run the whole pipeline on one scan.
/// \param raw #P by 3 in the file's units and axes
/// \param source a name for messages (the file name): every error names it
/// \throw InvalidInputError for anything that is not one whole standing person
/// (too few points, no human shape, two people, a partial scan, an implausible
/// height), with `source` in the message.
ScanResult process_scan(const Points& raw, const ScanOptions& opts = {},
                        const std::string& source = "scan");

}  // namespace sartor::modeling
