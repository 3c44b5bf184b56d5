#pragma once
/// \file Synthesis of a body from one person's measurements (an ANSUR II row, or a
/// sample of the population model): a feature model whose own measured values
/// match them. Each targeted section's breadth, depth and girth are solved by
/// least squares with Ceres (superellipse-based anatomical sections: bust, shoulder
/// blades, abdomen, buttocks); levels are set directly; lengths over the surface
/// are matched by secant steps; an outer loop re-measures the whole body and
/// corrects every target until all agree.

#include <map>
#include <string>
#include <vector>

#include "modeling/body/measure.h"
#include "modeling/core/feature_model.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"

namespace sartor::modeling {

/// Options of synthesize_body.
struct SynthesisOptions {
  double arm_abduction_deg = 30;   ///< arms away from the body, 15-45 (scanning posture)
  double stance_width_mm = 0;      ///< ankle centre distance; 0: 0.11 of stature
  /// Depth of the upper-trunk rings no survey depth fixes (across, acromion,
  /// shoulder slope; waist and underbust by its square root) relative to their
  /// defaults. A scan measures it; a vertical trunk girth target overrides it.
  double trunk_depth_factor = 1;
  /// Catalogue measurements to meet besides the person's ANSUR counterparts, by
  /// name (mm). Only those synthesis has a control for count: ankle_height
  /// (a scan measures it; ANSUR's lateral malleolus is another landmark).
  std::map<std::string, double> extra_targets{};
  int max_iterations = 16;         ///< outer re-measure loops
  double tolerance_mm = 0.3;       ///< stop when every target is this close
};

/// A synthesised body and how well it matches its targets.
/// The crotch ring's shape: two thigh lobes touching at the centre, pinched at
/// the centre front and back. Its pinch is synthesis's lever of the crotch
/// length; a scan's fit moves it again once the hip ring is fitted
/// (fit_feature_model).
struct CrotchShape {
  double lobe_x = 72, lobe_y = 90;  ///< the thigh lobes' half-axes, front-back and sideways (mm)
  /// The centre front and back radius asked for (mm). Past the hip's back its
  /// excess moves the front out; under pinch_min synthesis's lever goes on as
  /// the gluteal cleft in the hip ring, and the ring keeps pinch_min.
  double pinch = 50;
  double pinch_min = 36;
  double max_pinch() const;  ///< the top of the lever's range
};

/// \brief The crotch ring under a hip ring (whose centre back may hold a cleft),
/// at height z, of the torso's key-point count, tension 0.5.
Section crotch_section(const Section& hip, double z, const CrotchShape& shape);

struct SynthesisResult {
  FeatureModel model;
  BodyMeasurement measured;                 ///< measure(model)
  std::map<std::string, double> targets;    ///< catalogue name -> target (mm)
  std::map<std::string, double> errors;     ///< catalogue name -> measured - target
  double max_abs_error_mm = 0;
  std::string worst;                        ///< the target with the largest error
  int iterations = 0;
  /// The navel, a dimple at the omphalion landmark (the front centre of the
  /// omphalion ring) that the rings are too coarse to hold: pass it to
  /// simulate_scan (ScanSimOptions::dimples) so a scan sees it.
  SurfaceDimple navel;
  CrotchShape crotch;  ///< the crotch ring's shape, as built
  std::string brief_report() const;
};

/// \brief The catalogue measurements an ANSUR row determines: every entry marked
/// ansur_counterpart whose ANSUR column the person has.
std::map<std::string, double> ansur_targets(const Person& person);

/// \brief Build a body matching a person's measurements.
/// \throw InvalidInputError when stature or a required girth is missing or
/// non-positive.
SynthesisResult synthesize_body(const Person& person, const SynthesisOptions& opts = {});

}  // namespace sartor::modeling
