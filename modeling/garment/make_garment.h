#pragma once
/// \file A garment prototype from a body (Dong & Yuan, *Research on 3D garment
/// prototype modeling based on triangulation algorithm*): ease per zone, a cloth
/// surface that bridges the body's hollows, feature points and cubic B-spline
/// feature curves, pieces triangulated by Bowyer-Watson, flattened to patterns
/// with darts where the strain would exceed the limit, and stitched.
///
///     Garment g = make_garment(model, {.type = GarmentType::dress});
///     write_garment(g, "out/");   // GLB, OBJ, SVG per piece and preview, DXF

#include <array>
#include <map>
#include <string>
#include <vector>

#include "modeling/core/feature_model.h"
#include "modeling/core/types.h"
#include "modeling/garment/flatten.h"
#include "modeling/garment/triangulate.h"

namespace sartor::modeling {

enum class GarmentType { bodice, skirt, dress };

/// \brief "bodice", "skirt" or "dress". \throw InvalidInputError otherwise
GarmentType parse_garment_type(const std::string& name);
std::string to_string(GarmentType type);

/// Girth ease per zone, mm (C' = C + R); blended linearly in height between the
/// levels, constant above the bust and below the hip.
struct Ease {
  double bust = 80;   ///< at the bust level and above
  double waist = 60;  ///< at the natural waist
  double hip = 60;    ///< at the hip level and below
};

/// Options for make_garment.
struct GarmentOptions {
  GarmentType type = GarmentType::bodice;
  Ease ease{};
  double seam_allowance_mm = 10;    ///< cut line outside the sew line, mm
  double grid_spacing_mm = 12;      ///< interior point spacing of the triangulation, mm
  double armhole_drop_mm = 20;      ///< garment armhole below the body's armpit, mm (less where
                                    ///< the bust row lies closer under the armpit)
  double front_neck_drop_mm = 10;   ///< front neckline below the front neck point, mm
  double back_neck_drop_mm = 4;     ///< back neckline below the cervicale, mm
  double yoke_front_level = 1.0;    ///< front yoke seam: 0 at the garment armpit, 1 at the
                                    ///< across-front level (the nearest row of the cloth)
  double yoke_back_level = 1.0;     ///< back yoke seam, the same between armpit and across-back
  bool centre_back_seam = true;     ///< the back yoke in two halves sewn at the centre back
  double skirt_length_mm = 0;       ///< waist to hem; 0: half-way between crotch and knee
  int surface_smoothing = 20;       ///< umbrella steps along the cloth's columns (0: none)
  double strain_limit = 0.03;       ///< largest edge strain a pattern may have before a dart is cut
  double strain_rms_limit = 0.01;   ///< RMS edge strain a pattern may have before a dart is cut
  double area_change_limit = 0.01;  ///< area change a pattern may have before a dart is cut
  int max_auto_darts = 12;  ///< slits cut automatically towards the most strained vertex (pairs on
                            ///< symmetric pieces) when the planned darts are not enough
  int jobs = 0;  ///< threads the pieces are built on (0: one per hardware thread)
  TriangulateOptions triangulate{};
  FlattenOptions flatten{};
};

/// A dart: a slit from a piece's edge to an apex, opened by the flattening.
struct Dart {
  std::string name;  ///< e.g. "dart_left", or "dart_auto_7" for an automatic one
  /// U (mm) of its column in the parameter plane; for a dart along a row or an
  /// automatic dart (a slit along mesh edges), U of its edge vertex
  double column_mm = 0;
  double intake_mm = 0;  ///< width of the opening at the edge in 2D
  double length_mm = 0;  ///< edge to apex in 3D
};

/// A named stretch of a piece's boundary: vertex indices in boundary order.
struct BoundarySegment {
  std::string name;           ///< "hem", "side_left", "princess", "yoke_centre", "dart_side_a", ...
  std::vector<int> vertices;  ///< indices into the piece's vertices, in loop order
  double length_3d = 0;       ///< mm
  double length_2d = 0;       ///< mm, on the pattern
};

/// One pattern piece.
struct GarmentPiece {
  std::string name;  ///< "front_centre", "front_side_left", "yoke_front", "yoke_back_left", ...
  TriMesh mesh;      ///< #V by 3 on the garment surface (mm), #F by 3
  Points2 param;     ///< #V by 2 parameter-plane coordinates (mm)
  Points2 flat;      ///< #V by 2 the pattern (mm), grain along +y
  std::vector<int> boundary;  ///< the sew line: vertex indices, counter-clockwise on the pattern
  std::vector<BoundarySegment> segments;
  std::vector<Dart> darts;
  FlattenStrain strain;
  Points2 cut_line;  ///< #C by 2, the sew line offset by the seam allowance (darts bridged)
  std::array<Vec2, 2> grain{};               ///< grain line end points on the pattern
  std::vector<std::array<Vec2, 2>> notches;  ///< short marks from the cut line inwards
};

/// Two boundary segments sewn together (or the two legs of a dart).
struct GarmentSeam {
  std::string piece_a, segment_a, piece_b, segment_b;
  double length_a = 0, length_b = 0;  ///< 2D lengths, mm
};

/// Garment girth against body girth plus ease at one level.
struct GirthCheck {
  std::string level;   ///< "bust", "waist", "hip"
  double z = 0;        ///< mm
  double body = 0;     ///< body girth (convex hull), mm
  double ease = 0;     ///< mm
  double garment = 0;  ///< girth of the stitched 3D garment's slice, mm
};

/// The garment and its diagnostics.
struct Garment {
  GarmentType type = GarmentType::bodice;
  std::vector<GarmentPiece> pieces;
  std::vector<GarmentSeam> seams;
  std::vector<GirthCheck> girths;
  TriMesh stitched;  ///< the pieces welded along their seams
  int stitched_boundary_loops =
      0;               ///< open edges of the stitched garment (neck, armholes, hem, waist)
  double seconds = 0;  ///< wall time of make_garment
  /// One line per piece, seam and girth.
  std::string brief_report() const;
};

/// \brief Make a garment prototype for a body.
/// \pre validate_model passes for the built-in topology
/// \throw InvalidInputError for out-of-range options (negative ease, spacing
/// outside [4, 40] mm, ...), SolverError when a piece cannot be triangulated
Garment make_garment(const FeatureModel& model, const GarmentOptions& opts = {});

/// Girth of the horizontal slice of a mesh at height z: the convex-hull
/// perimeter of its crossing points (a tape round the garment), mm.
double mesh_slice_girth(const TriMesh& mesh, double z);

}  // namespace sartor::modeling
