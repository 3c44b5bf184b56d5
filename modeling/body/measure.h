#pragma once
/// \file Every catalogue measurement of a body, taken on the surface its feature
/// model describes (the rings of evaluate_rings, which are the mesh's vertices):
/// girths are convex-hull perimeters of horizontal torso slices or of limb sections
/// (a tape bridges hollows), breadths and depths are slice extents, lengths follow
/// fixed template lines over the surface, and the vertical trunk girth is a tape
/// pinned at shoulder, bust point, crotch and buttock that bridges hollows.
/// Definitions are in schema/measurements.json.

#include <map>
#include <string>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/core/catalogue.h"

namespace sartor::modeling {

/// Catalogue measurements of one body, in catalogue order (mm, or degrees).
struct Measurements {
  std::vector<double> values;  ///< one per catalogue entry; NaN when not measurable
  /// Value by catalogue name. \throw InvalidInputError for an unknown name.
  double operator[](const std::string& name) const;
  std::map<std::string, double> to_map() const;
};

/// Measurements with the landmarks and levels they were taken at.
struct BodyMeasurement {
  Measurements values;
  std::map<std::string, Vec3> landmarks;  ///< named points on the body, mm
  std::map<std::string, double> levels;   ///< heights of the extremal levels, mm
};

/// \brief Measure a body. \pre validate_model passes.
BodyMeasurement measure(const FeatureModel& model, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// The same from already evaluated rings.
BodyMeasurement measure_rings(const BodyRings& rings, const BodyTemplate& tmpl = BodyTemplate::builtin());

/// A horizontal slice of the torso at height z (mm): #S by 2 points (x, y), the
/// torso rings interpolated vertex by vertex.
Points2 torso_slice(const BodyRings& rings, double z);

}  // namespace sartor::modeling
