#pragma once
/// \file Orientation of a body scan about the vertical (Wang, Chang & Yuen §4.2):
/// the knee-level slice is narrowest when seen from the side, where the legs
/// overlap, which gives the front-back axis; the feet point forward (the toes
/// reach farther ahead of the ankles than the heels behind), which gives the
/// front. The body is turned to face +x and centred at x = y = 0.
///
///     FrameResult frame = normalize_frame(scan.points);
///     FilterNoiseResult clean = filter_noise(frame.points);
///     OrientResult o = orient(clean.points);
///     // o.points face +x; o.facing_deg: where the body faced in the input

#include <cstddef>
#include <string>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// Where orient puts x = y = 0.
enum class OrientCentre {
  ankles,  ///< midway between the two ankles
  torso,   ///< the centre of the torso slice at torso_level
};

/// Options of orient. Levels are shares of the body height (soles to crown).
struct OrientOptions {
  double knee_level = 0.28;          ///< height of the knee slice
  double knee_half_thickness = 0.015;  ///< half thickness of the knee slice
  double coarse_step_deg = 2;        ///< yaw step of the search over [0, 180)
  double fine_step_deg = 0.5;        ///< yaw step of the refinement ...
  double fine_range_deg = 4;         ///< ... within this of the coarse minimum
  /// Projected width of a slice: between these low and high quantiles of the
  /// points' positions along the direction (robust to leftover noise).
  double width_quantile = 0.01;
  double foot_height_mm = 50;        ///< toe/heel rule: the feet are the points below this
  double ankle_level = 0.07;         ///< centre of the ankle slice (just above the feet)
  double ankle_half_thickness = 0.01;  ///< half thickness of the ankle slice
  OrientCentre centre = OrientCentre::ankles;  ///< what goes to x = y = 0
  double torso_level = 0.6;          ///< for OrientCentre::torso
  std::size_t min_slice_points = 200;  ///< refuse slices with fewer points
};

/// The oriented body with how sure the turn is.
struct OrientResult {
  Points points;  ///< #P by 3, millimetres, facing +x, centred at x = y = 0; input order
  /// The turn applied about z, degrees counter-clockwise seen from above, in (-180, 180].
  double yaw_deg = 0;
  /// Where the body faced in the input: degrees counter-clockwise from +x, in
  /// [0, 360); a body facing +x and turned by a yaw faces that yaw.
  double facing_deg = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< p_out = rotation p_in + translation
  Vec3 translation = Vec3::Zero();                         ///< millimetres
  Vec3 centre = Vec3::Zero();  ///< the input position moved to x = y = 0 (z unchanged), mm
  double height_mm = 0;        ///< soles to crown, as used for the levels
  double knee_width_mm = 0;    ///< knee slice seen from the side: its projected width at the best yaw
  double knee_across_mm = 0;   ///< ... and its largest (the front view), mm
  double width_contrast = 0;   ///< 1 - width / across: near 0 means no clear axis
  double toe_reach_mm = 0;     ///< how far the feet reach ahead of the ankle centre
  double heel_reach_mm = 0;    ///< ... and behind it
  double front_confidence = 0; ///< (toe - heel) / (toe + heel), > 0 when decided
  std::size_t knee_points = 0, ankle_points = 0, foot_points = 0;
  double seconds = 0;
  std::string brief_report() const;
};

/// \brief Turn a body scan about z to face +x and centre it (Wang, Chang & Yuen §4.2).
/// \param points #P by 3, millimetres, z up, soles at z = 0, noise removed (the
/// output of filter_noise)
/// \throw InvalidInputError for invalid options, non-finite points, or a slice with
/// fewer than min_slice_points points ("orient: the knee slice at 480 mm holds 12
/// points; ...").
OrientResult orient(const Points& points, const OrientOptions& opts = {});

}  // namespace sartor::modeling
