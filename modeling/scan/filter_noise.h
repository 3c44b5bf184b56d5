#pragma once
/// \file The fuzzy noise filter of Wang, Chang & Yuen (§4.1): each point's
/// neighbour distances are graded "near" or "far" against the scan's typical
/// spacing, points joined by "near" links are clustered together (rule 1), and
/// the largest cluster is the body (rule 2); everything else is noise. A floor
/// patch (a thin dense layer at the bottom, wider than the feet) is removed first.
///
///     FrameResult frame = normalize_frame(read_scan("subject.ply").points);
///     FilterNoiseResult clean = filter_noise(frame.points, {.min_points = 50'000});
///     // clean.points: the body; clean.brief_report(): what was removed and why

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// Options of filter_noise. Distances are in millimetres; "spacing" is the scan's
/// typical k-nearest-neighbour distance, measured from the scan itself.
struct FilterNoiseOptions {
  /// k of the k-nearest-neighbour distance that measures the spacing (3-16).
  int neighbours = 6;
  /// Fuzzy "near": a neighbour distance up to near_full_spacing times the spacing
  /// is fully near (membership 1), ...
  double near_full_spacing = 2.0;
  /// ... falling linearly to 0 ("far") at near_zero_spacing times the spacing.
  /// Two points are linked when their distance is near with membership at least
  /// 0.5: within (near_full_spacing + near_zero_spacing) / 2 times the spacing.
  double near_zero_spacing = 4.0;
  /// Cap on the near-link distance whatever the spacing (a sparse scan must not
  /// bridge the gap to noise).
  double max_link_mm = 25;
  /// Clusters other than the largest are kept as body parts (a hand cut off by a
  /// scan hole, a sparse strip seen at a grazing angle) when they come within
  /// about this distance of the body (tested on cells of half this size) ...
  double part_gap_mm = 40;
  /// ... and hold at least this many points (stray points never gather so many
  /// so close together; noise clusters lie farther out).
  std::size_t part_min_points = 20;
  /// Look for a floor patch and remove it.
  bool remove_floor = true;
  /// Half thickness of the floor layer about its height.
  double floor_half_thickness_mm = 8;
  /// The densest thin layer at the bottom is a floor when at least this many of
  /// its points lie outside the feet (not under a foot wall, below) and it is
  /// wider than the feet.
  std::size_t floor_min_points = 300;
  /// A layer point within this distance (horizontally) of a foot-wall point just
  /// above the layer (up to 15 mm higher) is the feet's lowest rim and stays.
  double floor_margin_mm = 4;
  /// Points farther than this outside the robust bounding box (0.5%-99.5% per
  /// axis) are rejected before anything else.
  double outlier_margin_mm = 1000;
  /// Refuse an input, or a result, with fewer points than this.
  std::size_t min_points = 20'000;
};

/// What happened to one input point.
enum class PointFate : std::uint8_t {
  kept = 0,  ///< a body point
  outlier,   ///< far outside the robust bounding box
  floor,     ///< in the floor patch
  isolated,  ///< no near neighbour, or in a tiny cluster of such points
  cluster,   ///< in a cluster separate from the body
};

/// The filtered cloud with what was removed and why.
struct FilterNoiseResult {
  Points points;                  ///< #K by 3 kept points (mm), in input order
  std::vector<PointFate> fate;    ///< one per input point
  std::size_t input_points = 0;
  std::size_t kept = 0;
  std::size_t removed_outliers = 0;  ///< PointFate::outlier
  std::size_t removed_floor = 0;     ///< PointFate::floor
  std::size_t removed_isolated = 0;  ///< PointFate::isolated
  std::size_t removed_clusters = 0;  ///< PointFate::cluster (points)
  int noise_clusters = 0;       ///< separate clusters removed (with at least 20 points)
  int body_parts = 1;           ///< clusters kept: the largest plus parts near it
  bool has_floor = false;       ///< a floor patch was found
  double floor_z_mm = 0;        ///< its height, when found
  double spacing_mm = 0;        ///< typical (median) k-nearest-neighbour distance
  double link_mm = 0;           ///< link distance: where "near" has membership 0.5
  double near_share = 0;        ///< share of (sampled) points whose k-NN distance is near
  double seconds = 0;           ///< wall time
  std::string brief_report() const;
};

/// \brief Remove noise from a body scan: coarse outliers, a floor patch, stray
/// points and clusters away from the body (Wang, Chang & Yuen §4.1).
/// \param points #P by 3, millimetres, z up with the soles near z = 0 (the output
/// of normalize_frame)
/// \throw InvalidInputError for invalid options ("Violated constraint:
/// FilterNoiseOptions::neighbours in [3, 16]"), non-finite points, fewer than
/// opts.min_points points given ("filter_noise: 10 points; a body scan needs at
/// least 20,000") or left ("filter_noise: 212 points after noise filtering (of
/// 381,606); a body scan needs at least 20,000").
FilterNoiseResult filter_noise(const Points& points, const FilterNoiseOptions& opts = {});

/// "kept", "outlier", "floor", "isolated" or "cluster".
const char* to_string(PointFate fate);

}  // namespace sartor::modeling
