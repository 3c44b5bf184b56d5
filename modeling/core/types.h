#pragma once
/// \file Basic geometric types shared by all of sartor. Millimetres everywhere;
/// z up, soles at z = 0, the body faces +x, +y is the body's left.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace sartor::modeling {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

/// #P by 3 point positions in millimetres, one point per row.
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by 3 triangle vertex indices, counter-clockwise seen from outside.
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #N by 2 planar points (section contours, flat patterns), millimetres.
using Points2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// A triangle mesh as plain arrays: #V by 3 positions (mm) and #F by 3 indices.
struct TriMesh {
  Points vertices;  ///< #V by 3, millimetres
  Faces faces;      ///< #F by 3, outward orientation
};

}  // namespace sartor::modeling
