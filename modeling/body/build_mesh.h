#pragma once
/// \file From a feature model to its rings and its mesh on the fixed template.

#include <vector>

#include "modeling/body/template_mesh.h"
#include "modeling/core/feature_model.h"

namespace sartor::modeling {

/// Height of a capped part's tip pole above its last section, in mean radii.
inline constexpr double kCapHeight = 0.4;

/// Every ring of one body, evaluated: the surface the model describes.
struct BodyRings {
  std::vector<std::vector<Section>> frames;  ///< [part][ring]: the (interpolated) section
  std::vector<std::vector<Points>> points;   ///< [part][ring]: #S by 3 sample positions, mm
  std::vector<std::vector<double>> angles;   ///< [part]: in-plane sample angles, radians
  Points seam;                               ///< #m by 3 crotch-seam vertices, front to back
  std::vector<Vec3> poles;                   ///< [part]: tip pole (NaN when not capped)
};

/// \brief Evaluate every ring of a model: each section's closed cardinal spline
/// sampled at the part's ring angles (torso: equal angles; a child part: the
/// angles of its junction ring in its first section's frame, so rings line up).
/// \pre validate_model(tmpl.topology(), model) passes.
BodyRings evaluate_rings(const FeatureModel& model,
                         const BodyTemplate& tmpl = BodyTemplate::builtin());

/// \brief The body mesh: template connectivity, positions from the rings, then
/// untangle_mesh where the rings' surface passes through itself (the armhole band
/// against a deep chest, tilted shoulder and neck rings, a thigh against a deep, low
/// buttock). Every other vertex is its ring sample exactly.
/// \return #V by 3 vertices (mm) and the template's faces
TriMesh build_mesh(const FeatureModel& model, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// The same mesh from already evaluated rings (untangled as build_mesh does).
TriMesh assemble_mesh(const BodyRings& rings, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// The rings' surface as it is: every vertex its ring sample, seam point or pole,
/// self-intersections included.
TriMesh assemble_ring_mesh(const BodyRings& rings, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// What untangle_mesh did.
struct UntangleReport {
  int initial_crossings = 0;  ///< intersecting face pairs before
  int final_crossings = 0;    ///< and after (0 unless max_rounds ran out)
  int rounds = 0;             ///< relaxation rounds run
  int moved_vertices = 0;     ///< vertices that moved
  double max_shift_mm = 0;    ///< largest distance a vertex moved
};

/// \brief Removes self-intersections by local relaxation: while faces intersect,
/// every vertex of an intersecting face moves a fraction `step` of the way to the
/// mean of its edge neighbours (umbrella Laplacian, all at once), which flattens a
/// fold and draws two crossing sheets apart at their crease; once none cross, three
/// more rounds over the same vertices leave them clear of rounding (the database's
/// quantisation). Connectivity is untouched, and a vertex no crossing face has
/// ever held never moves.
/// \param step fraction of the way to the neighbours' mean per round, in (0, 1]
/// \param max_rounds give up after this many rounds (the mesh keeps its last positions)
UntangleReport untangle_mesh(TriMesh& mesh, double step = 0.2, int max_rounds = 40);

/// \brief The body as an OpenMesh mesh (a copy of the template with this body's
/// positions).
OMesh build_openmesh(const FeatureModel& model, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// Ring positions of one section (mm) at the given in-plane angles.
Points ring_points(const Section& section, const std::vector<double>& angles);

}  // namespace sartor::modeling
