#pragma once
/// \file Flattening a triangulated garment piece to its 2D pattern: an
/// as-rigid-as-possible map (local-global, Liu et al. 2008) with Eigen, and the
/// strain of the result.

#include <array>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// Options for flatten_piece.
struct FlattenOptions {
  int iterations = 60;  ///< local-global iterations
  double boundary_weight =
      100;                  ///< weight of boundary edges against interior ones (keeps seam lengths)
  double tolerance = 1e-6;  ///< stop when the energy changes by less than this fraction
  int minimax_rounds = 3;   ///< reweighting rounds against the largest edge strain (0: plain ARAP)
  double minimax_target = 0.02;  ///< edge strain above which a round raises an edge's weight
  int minimax_iterations = 20;   ///< local-global iterations per reweighting round
};

/// How well a pattern keeps the lengths and area of its 3D piece.
struct FlattenStrain {
  double rms = 0;          ///< edge-length strain |l2D / l3D - 1|, root mean square over edges
  double max = 0;          ///< the largest edge-length strain
  double area_change = 0;  ///< |area2D / area3D - 1| of the whole piece
  int folded = 0;          ///< triangles whose 2D orientation flipped
  int worst_a = -1, worst_b = -1;  ///< the edge with the largest strain
};

/// The flat pattern of a piece.
struct FlattenResult {
  Points2 uv;  ///< #V by 2, millimetres
  FlattenStrain strain;
  int iterations = 0;          ///< local-global iterations made
  double length_error_mm = 0;  ///< largest |2D length - prescribed| over the chains, after the pass
};

/// A chain of mesh edges (e.g. one seam of a piece's boundary) whose total length
/// on the pattern must be `length_mm`.
struct LengthConstraint {
  std::vector<std::array<int, 2>> edges;  ///< vertex index pairs
  double length_mm = 0;                   ///< usually the chain's 3D length
};

/// \brief Flatten a piece (a disk) to the plane, starting from `initial` (#V by 2,
/// e.g. its parameter-plane coordinates in mm, same orientation as the faces).
/// After the ARAP iterations, a constrained least-squares pass moves the map as
/// little as it can (in the ARAP system's metric) so that every chain in
/// `lengths` has its prescribed 2D length (Newton steps on the linearised
/// lengths, to 1e-4 mm); chains sewn together thus come out equal.
/// \param mesh #V by 3 vertices (mm), #F by 3 faces
/// \throw SolverError when the linear system cannot be factored
FlattenResult flatten_piece(const TriMesh& mesh, const Points2& initial,
                            const FlattenOptions& opts = {},
                            const std::vector<LengthConstraint>& lengths = {});

/// Strain of a 2D pattern `uv` (#V by 2) against its 3D piece.
FlattenStrain flatten_strain(const TriMesh& mesh, const Points2& uv);

}  // namespace sartor::modeling
