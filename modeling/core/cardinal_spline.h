#pragma once
/// \file Closed cardinal splines through a section's key points, as in Wang, Qin &
/// Guan eqs. (1)-(4): segment i from P_i to P_{i+1} is
///   P(u) = [u^3 u^2 u 1] M(s) [P_{i-1} P_i P_{i+1} P_{i+2}]^T,  s = (1 - t) / 2,
/// so the tangent at P_i is s (P_{i+1} - P_{i-1}). Tension t = 0 is Catmull-Rom,
/// t -> 1 pulls the curve onto the key-point polygon, t < 0 loosens it.

#include "modeling/core/types.h"

namespace sartor::modeling {

/// \brief Point at parameter u in [0, 1) of segment i of the closed spline.
/// \param keys #K by 2 key points (mm), K >= 3, in order around the section
/// \param tension t, typically in [-1, 1]
Vec2 cardinal_point(const Points2& keys, double tension, int segment, double u);

/// \brief Sample the closed spline: `per_segment` points per segment starting at each
/// key point, so row k * per_segment is key point k exactly.
/// \return #(K * per_segment) by 2 points, mm
Points2 sample_cardinal(const Points2& keys, double tension, int per_segment);

}  // namespace sartor::modeling
