#pragma once
/// \file Interpolating cubic B-splines in the plane: the feature curves of a
/// garment (Dong & Yuan: feature curves as cubic B-splines through feature points).

#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// A uniform cubic B-spline whose control points are solved so that it passes
/// through the given points at the knots.
class CubicBSpline {
 public:
  /// \brief The spline through `points` (in order; #P by 2, P >= 2), closed or
  /// open (open ends: the end control points are the end points mirrored, a
  /// natural-like end condition). \throw InvalidInputError for fewer than 2 points
  /// (3 when closed) or coincident neighbours.
  CubicBSpline(const Points2& points, bool closed);

  /// The point at parameter u in [0, segments()] (knot i at u = i).
  Vec2 at(double u) const;
  /// Number of spans: P - 1 open, P closed.
  int segments() const { return segments_; }
  /// \brief Points from knot u0 to knot u1 (u0 < u1, closed splines may pass
  /// u1 > segments()), at most `spacing` mm apart, equal in parameter steps, both
  /// ends included. \return #M by 2
  Points2 sample(double u0, double u1, double spacing) const;

 private:
  Points2 control_;  // #P (closed) or #P + 2 (open) control points
  bool closed_;
  int segments_;
};

}  // namespace sartor::modeling
