#pragma once
/// \file Garment files: the 3D garment (Draco GLB and OBJ), each pattern piece as
/// SVG in millimetres (cut line, sew line, grain line, notches, piece name), the
/// whole set as one DXF in the ASTM D6673 / AAMA layer convention (layer 1 cut
/// boundary and piece text, 4 notches, 7 grain line, 14 sew line; one BLOCK per
/// piece, placed by an INSERT), an SVG preview of the set, and a JSON summary.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "modeling/garment/make_garment.h"

namespace sartor::modeling {

/// \brief The DXF text of a garment's patterns (AutoCAD R12 / AC1009 entities, as
/// AAMA/ASTM D6673 exchange files use): one BLOCK per piece named after it, with
/// the cut line (closed POLYLINE, layer 1), "Piece Name:" and "Quantity:" TEXT
/// (layer 1), notches (LINE, layer 4), grain line (LINE, layer 7) and sew line
/// (closed POLYLINE, layer 14); the blocks laid out side by side in ENTITIES.
/// Units are millimetres.
std::string garment_dxf(const Garment& garment);

/// The SVG of one piece, millimetre units (1 user unit = 1 mm).
std::string piece_svg(const GarmentPiece& piece);

/// An SVG preview of every piece laid out side by side, millimetre units.
std::string garment_preview_svg(const Garment& garment);

/// Closed sew-line length of a piece on the pattern (mm), dart legs included.
double sew_line_length(const GarmentPiece& piece);

/// Diagnostics of a garment as JSON: pieces (vertices, triangles, darts, strain,
/// boundary segments), seams, girth checks, timing.
nlohmann::json garment_summary(const Garment& garment);

/// \brief Write every garment file into `dir` (created when missing):
/// garment.glb, garment.obj, <piece>.svg, pattern.dxf, preview.svg and
/// garment.json. Every file's content is made before the first is written, and
/// each is written to a temporary name and renamed.
/// \return the paths written
/// \throw IoError naming the path that could not be written
std::vector<std::filesystem::path> write_garment(const Garment& garment,
                                                 const std::filesystem::path& dir);

}  // namespace sartor::modeling
