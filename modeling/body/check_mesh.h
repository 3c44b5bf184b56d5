#pragma once
/// \file Mesh validity: closed, manifold, Euler characteristic, self-intersections.

#include <string>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// The result of check_mesh.
struct MeshCheck {
  bool is_closed = false;           ///< every edge has exactly two faces
  bool is_manifold = false;         ///< edge- and vertex-manifold
  bool is_consistently_oriented = false;  ///< every shared edge is used once each way
  int euler_characteristic = 0;     ///< V - E + F
  int boundary_edges = 0;           ///< edges with one face
  int nonmanifold_edges = 0;        ///< edges with three or more faces
  int self_intersections = 0;       ///< pairs of non-adjacent faces that intersect
  double volume_mm3 = 0;            ///< signed volume (positive when outward)
  double area_mm2 = 0;              ///< total surface area
  std::string brief_report() const;
};

/// Options for check_mesh.
struct CheckMeshOptions {
  bool find_self_intersections = true;  ///< the costly part: a uniform grid of faces
};

/// \brief Check a triangle mesh's topology and, optionally, self-intersections
/// (pairs of faces that share no vertex and intersect, found with a grid).
MeshCheck check_mesh(const TriMesh& mesh, const CheckMeshOptions& opts = {});

}  // namespace sartor::modeling
