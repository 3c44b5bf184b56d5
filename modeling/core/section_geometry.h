#pragma once
/// \file Planar geometry of cross-sections: key points from polar radii, convex
/// hulls and their perimeters (a tape bridges hollows), extents, and polar
/// resampling of a star-shaped contour.

#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// \brief Key points at equal angles theta_k = 2 pi k / K from polar radii (mm).
/// \return #K by 2 points (x along angle 0, y along angle pi/2)
Points2 polar_key_points(const Eigen::VectorXd& radii);

/// \brief Convex hull (Andrew's monotone chain), counter-clockwise, no repeated
/// first point. \param points #N by 2
Points2 convex_hull(const Points2& points);

/// Perimeter of a closed polygon given as #N by 2 points in order.
double polygon_perimeter(const Points2& polygon);

/// Signed area of a closed polygon (positive when counter-clockwise).
double polygon_area(const Points2& polygon);

/// Perimeter of the convex hull of the points: the girth a tape measures.
double hull_perimeter(const Points2& points);

/// \brief Radii of a star-shaped closed contour (around the origin) at the given
/// angles (radians), by linear interpolation of its points' polar coordinates.
/// \param contour #N by 2, in counter-clockwise order
std::vector<double> polar_resample(const Points2& contour, const std::vector<double>& angles);

/// \brief The section contour of key-point radii and tension, sampled densely
/// (per_segment points per key-point interval). \return #(K * per_segment) by 2
Points2 section_contour(const Eigen::VectorXd& radii, double tension, int per_segment = 12);

}  // namespace sartor::modeling
