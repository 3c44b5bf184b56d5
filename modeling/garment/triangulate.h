#pragma once
/// \file Triangulation of a garment piece in its parameter plane (Dong & Yuan:
/// Bowyer-Watson insertion of the boundary points, then the interior points;
/// triangles outside the boundary removed; topology checked; mesh smoothed).
/// The boundary and any given segments (a piece's measurement rows) are made
/// edges of the mesh by Sloan's edge flips, so no triangle crosses them.

#include <string>
#include <utility>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// \brief Delaunay triangulation of planar points by Bowyer-Watson insertion in
/// the given order. \param points #N by 2, distinct
/// \return #F by 3 counter-clockwise triangles (indices into points)
/// \throw SolverError when a cavity turns out empty (degenerate input)
Faces bowyer_watson(const Points2& points);

/// How a vertex may move when the mesh is smoothed.
enum class VertexLock { free, fixed, vertical_only };

/// Options for triangulate_piece.
struct TriangulateOptions {
  int smoothing_iterations = 3;   ///< Laplacian (umbrella) passes over free vertices
  double smoothing_weight = 0.5;  ///< step towards the neighbours' mean, in (0, 1]
};

/// A piece's triangulation in its parameter plane.
struct PieceTriangulation {
  Points2 points;           ///< #V by 2: the boundary loop first, then interior points
  Faces faces;              ///< #F by 3, counter-clockwise
  int boundary_count = 0;   ///< the first boundary_count points are the loop
  int removed_outside = 0;  ///< triangles dropped because they lay outside the boundary
  int recovered_edges = 0;  ///< boundary edges and segments the Delaunay mesh lacked
};

/// \brief Triangulate the polygon `boundary` (#B by 2, counter-clockwise, no
/// repeated first point) with the interior points `interior` (#I by 2, inside,
/// away from the boundary): Bowyer-Watson over boundary then interior points;
/// the boundary edges and `segments` (pairs of point indices, boundary points
/// first then interior ones; they must not cross each other or run through a
/// point) recovered as edges by flips, and the mesh flipped back towards
/// Delaunay around them (a constrained Delaunay triangulation); triangles whose
/// centroid lies outside removed; the topology checked (every boundary edge
/// present, one boundary loop, a disk: V - E + F = 1, no unused vertex, all
/// triangles counter-clockwise); then smoothed. `locks` gives each interior
/// point's freedom (boundary points never move; empty = all free). A vertex
/// never moves across a segment: a move that folds a triangle is not made.
/// \throw SolverError naming `piece` and the broken check
PieceTriangulation triangulate_piece(const std::string& piece, const Points2& boundary,
                                     const Points2& interior, const std::vector<VertexLock>& locks,
                                     const std::vector<std::pair<int, int>>& segments = {},
                                     const TriangulateOptions& opts = {});

/// True when the open segments pq and ab cross at one point inside both
/// (touching or collinear segments do not cross).
bool segments_cross(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b);

/// True when p lies inside the closed polygon (#B by 2), by the crossing rule.
bool point_in_polygon(const Points2& polygon, const Vec2& p);

}  // namespace sartor::modeling
