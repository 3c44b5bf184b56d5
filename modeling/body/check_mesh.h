#pragma once
/// \file Mesh validity: closed, manifold, Euler characteristic, self-intersections.

#include <string>
#include <utility>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// The result of check_mesh.
struct MeshCheck {
  bool is_closed = false;                 ///< every edge has exactly two faces
  bool is_manifold = false;               ///< edge- and vertex-manifold, no face repeats a vertex
  bool is_consistently_oriented = false;  ///< every shared edge is used once each way
  int euler_characteristic = 0;           ///< V - E + F, V counting referenced vertices only
  int boundary_edges = 0;                 ///< edges with one face
  int nonmanifold_edges = 0;              ///< edges with three or more faces
  int self_intersections = 0;             ///< pairs of non-adjacent faces that intersect
  double volume_mm3 = 0;                  ///< signed volume (positive when outward)
  double area_mm2 = 0;                    ///< total surface area
  int nonmanifold_vertices = 0;  ///< referenced vertices whose faces form more than one fan
  bool checked_self_intersections = false;  ///< false when the search was switched off
                                            ///< (self_intersections is then 0)
  /// The first CheckMeshOptions::max_reported_pairs intersecting face pairs
  /// (face indices, smaller first), in no particular order.
  std::vector<std::pair<int, int>> intersecting_pairs;
  /// One line: closed/manifold/oriented, V - E + F, the edge, vertex and
  /// self-intersection counts, volume and area.
  std::string brief_report() const;
};

/// Options for check_mesh.
struct CheckMeshOptions {
  bool find_self_intersections = true;  ///< the costly part: a uniform grid of faces
  int max_reported_pairs = 0;           ///< how many intersecting pairs to list (diagnostics)
};

/// \brief Check a triangle mesh's topology and, optionally, self-intersections
/// (pairs of faces that share no vertex index and intersect, touching included,
/// found with a uniform grid and decided by exact orientation signs on positions
/// snapped to a 2^-k mm grid, about 1e-6 mm for a body; zero-area faces are left
/// out of that search).
/// \param mesh #V by 3 positions (mm), #F by 3 vertex indices.
/// \throw InvalidInputError when a face refers to a vertex that does not exist.
MeshCheck check_mesh(const TriMesh& mesh, const CheckMeshOptions& opts = {});

/// \brief The generalized winding number of a closed triangle mesh at p: its
/// faces' solid angles (Van Oosterom-Strackee) over 4 pi. About 1 inside an
/// outward mesh (-1 inward), 0 outside; |w| > 1/2 is the inside test.
double winding_number(const TriMesh& mesh, const Vec3& p);

}  // namespace sartor::modeling
