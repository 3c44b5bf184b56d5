#pragma once
/// \file Key features of an oriented body scan and its feature model.
///
/// measure_cloud finds the key levels and landmarks on the point cloud itself
/// (Wang, Chang & Yuen §5.1 crotch, §6 armpits, neck, bust, navel; §8 default
/// proportions where a rule fails) and takes the catalogue's ANSUR-counterpart
/// measurements there, on polar contours of slices (§5.2 eq. 4) whose empty
/// sectors are filled (§5.4). fit_feature_model turns them into a model of the
/// fixed topology: synthesis builds a body whose measurements match them, then
/// each well-observed section's key points and tension are fitted to the scan's
/// contour at that section by least squares with Ceres (Wang, Qin & Guan eq. 5).
#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "modeling/scan/process_scan.h"

namespace sartor::modeling {

/// Scans of this many points or more are dense: every rule's thresholds are
/// those it was tuned with. A sparser scan's slabs, gaps and point counts scale
/// with its points' spacing, which grows as sqrt(kDenseScanPoints / points).
inline constexpr std::size_t kDenseScanPoints = 300'000;

/// What measure_cloud found on the cloud.
struct CloudMeasures {
  /// Catalogue name -> value measured on the cloud (mm): the levels and the
  /// dimensions that drive synthesis.
  std::map<std::string, double> values;
  /// ANSUR II column -> value: the same, plus the priors of synthesis that have
  /// no catalogue entry (chest breadth, head length, foot length, ...).
  std::map<std::string, double> ansur;
  double arm_abduction_deg = 30;  ///< mean of both arms, from the vertical
  double stance_mm = 0;           ///< distance of the ankle centres
  double ankle_height = 0;        ///< the narrowest leg above the foot, mean of both, mm
  bool female = true;             ///< the bust stands out from the underbust
  /// Upper-trunk depth at mid-armscye over synthesis's default for this bust
  /// depth (SynthesisOptions::trunk_depth_factor).
  double trunk_depth_factor = 1;
  std::array<Vec3, 2> arm_point{};   ///< a point on each arm's axis (left, right)
  std::array<Vec3, 2> arm_dir{};     ///< each arm's direction, shoulder to hand
  std::array<double, 2> arm_radius{};  ///< each upper arm's radius, mm
  std::vector<LandmarkReport> landmarks;
  std::vector<ExtremalGirth> extremal;  ///< bust, waist, hip, thigh and calf at their extremes
};

/// \brief Key features and measurements of an oriented scan.
/// \param points #P by 3, mm, z up, soles at z = 0, facing +x, noise removed
/// (the output of orient)
/// \throw InvalidInputError when the cloud is no whole standing person (no two
/// legs, no arms apart from the torso, no head above the shoulders).
CloudMeasures measure_cloud(const Points& points);

/// \brief The feature model of an oriented scan, with per-section fit residuals.
FeatureModel fit_feature_model(const Points& points, const CloudMeasures& measures,
                               std::vector<SectionFit>* fits = nullptr);

}  // namespace sartor::modeling
