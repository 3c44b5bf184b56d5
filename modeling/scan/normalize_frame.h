#pragma once
/// \file Bring a raw scan into sartor's frame: millimetres, z up, soles at z = 0.
/// The up axis is the body's longest extent, and which end is up follows from the
/// shape (the feet make a wide, often two-part footprint at the bottom; the head
/// a single small one at the top); the unit is the one in which the body's height
/// is plausible. Either can be given instead. Points keep their order.
///
///     FrameResult frame = normalize_frame(read_scan("subject.obj").points);
///     // frame.unit == LengthUnit::cm, frame.up_axis == 1 (y up), frame.scale == 10
///     FrameResult given = normalize_frame(raw, {.up_axis = UpAxis::y, .up_sign = 1,
///                                               .unit = LengthUnit::m});

#include <array>
#include <cstddef>
#include <string>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// The up axis of a scan file, or automatic detection.
enum class UpAxis { automatic, x, y, z };

/// The length unit of a scan file, or automatic detection.
enum class LengthUnit { automatic, mm, cm, m, in };

/// "auto", "mm", "cm", "m", "in".
const char* to_string(LengthUnit unit);
/// "auto", "x", "y", "z".
const char* to_string(UpAxis axis);
/// \throw InvalidInputError for anything but auto/mm/cm/m/in (also "inch").
LengthUnit parse_length_unit(const std::string& text);
/// \throw InvalidInputError for anything but auto/x/y/z.
UpAxis parse_up_axis(const std::string& text);
/// Millimetres per unit (1, 10, 1000, 25.4); 0 for automatic.
double millimetres_per(LengthUnit unit);

/// Options of normalize_frame.
struct NormalizeOptions {
  /// The file's up axis; automatic: the body's longest extent.
  UpAxis up_axis = UpAxis::automatic;
  /// +1: up is the axis' positive direction, -1: negative, 0: tell the head end
  /// from the feet end.
  int up_sign = 0;
  /// The file's length unit; automatic: the one unit in which the height is plausible.
  LengthUnit unit = LengthUnit::automatic;
  /// Plausible standing heights, millimetres (adults).
  double min_height_mm = 1200;
  double max_height_mm = 2300;
  /// Automatic up axis: the longest extent must exceed the second longest by this
  /// factor (a sphere or a cube has no up axis).
  double min_elongation = 1.15;
  /// Automatic up sign: |score| below this is a tie and refused (a box, a
  /// cylinder); the score is the log ratio of the end footprints' areas plus 0.7
  /// for the end that splits into two parts (the feet).
  double min_end_score = 0.25;
  /// The soles: this low quantile of the body's heights (after rejecting stray
  /// points and noise clusters coarsely), about the 4th lowest of 400,000
  /// points; the crown is the same quantile from the top. The scanner sees the
  /// soles only at their rim, thinly: where a foot meets the floor at a point
  /// (the heel of a synthetic body) the 20th lowest lay 2-7 mm above it, and
  /// every height with it.
  double sole_quantile = 1e-5;
  /// Refuse clouds with fewer points.
  std::size_t min_points = 20'000;
};

/// The scan in sartor's frame, with what was found.
struct FrameResult {
  Points points;  ///< #P by 3, millimetres, z up, soles at z = 0; input order
  /// p_out = scale * rotation * p_in + offset (rotation is proper: det = +1).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1;             ///< millimetres per file unit
  Vec3 offset = Vec3::Zero();   ///< millimetres
  int up_axis = 2;              ///< the file's up axis: 0 x, 1 y, 2 z
  int up_sign = 1;              ///< +1 when up is its positive direction
  LengthUnit unit = LengthUnit::mm;  ///< the file's unit (never automatic)
  bool axis_detected = false;   ///< up_axis came from the shape
  bool sign_detected = false;   ///< up_sign came from the shape
  bool unit_detected = false;   ///< unit came from the height
  double height_mm = 0;         ///< soles to crown
  std::array<double, 3> extents{};  ///< robust extents along the file's axes, file units
  double elongation = 0;        ///< longest extent / second longest
  double end_score = 0;         ///< > 0: the low end (along +axis) is the feet
  std::array<int, 2> end_parts{};   ///< parts of the footprint at the low and high end
  std::array<double, 2> end_areas{};  ///< footprint areas at the low and high end, file units^2
  std::array<double, 2> inner_areas{};  ///< the same 18-22% of the height in from each end
  std::size_t body_points = 0;  ///< points in the coarse body (estimation only)
  double seconds = 0;
  std::string brief_report() const;
};

/// \brief Convert a raw scan to millimetres, z up, soles at z = 0.
/// \param raw #P by 3 in the file's units and axes (stray points and noise allowed)
/// \throw InvalidInputError for too few points ("normalize_frame: 10 points; a body
/// scan needs at least 20,000"), non-finite points, invalid options, no clear up
/// axis, an undecidable up direction, or an implausible height ("normalize_frame:
/// height 30.0 m is implausible in every unit (mm, cm, m, in)").
FrameResult normalize_frame(const Points& raw, const NormalizeOptions& opts = {});

}  // namespace sartor::modeling
