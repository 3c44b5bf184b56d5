#pragma once
/// \file The parametric feature model (Wang, Qin & Guan): per cross-section a frame
/// (centre, normal along the part's axis, reference direction for angle 0), key
/// points as radii at equal angles, and one cardinal-spline tension; plus named
/// landmarks. Every model has the fixed topology of schema/topology.json, so it
/// converts to and from a flat vector for statistics.

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modeling/core/topology.h"
#include "modeling/core/types.h"

namespace sartor::modeling {

/// One cross-section. Key point k lies at angle 2 pi k / K in the plane through
/// `centre` normal to `normal`: centre + r_k (cos a reference + sin a side()).
struct Section {
  Vec3 centre = Vec3::Zero();       ///< mm
  Vec3 normal = Vec3::UnitZ();      ///< unit, from the part's root towards its tip
  Vec3 reference = Vec3::UnitX();   ///< unit, perpendicular to normal: angle 0
  Eigen::VectorXd radii;            ///< K key-point radii, mm
  double tension = 0;               ///< cardinal-spline tension t (s = (1 - t) / 2)

  /// normal x reference: the direction of angle pi / 2.
  Vec3 side() const { return normal.cross(reference); }
  /// The 3D point at in-plane angle `angle` (radians) and radius `r` (mm).
  Vec3 at(double angle, double r) const;
};

/// A body as a feature model.
struct FeatureModel {
  int topology_version = 0;
  std::vector<Section> sections;          ///< one per topology section, same order
  std::map<std::string, Vec3> landmarks;  ///< derived points (mm), see compute_landmarks

  /// Flat vector: per section centre, normal, reference, radii, tension.
  Eigen::VectorXd to_vector() const;
  /// \brief Inverse of to_vector; normals and references are re-orthonormalised.
  /// \throw InvalidInputError when the length does not match the topology.
  static FeatureModel from_vector(const Topology& topology, const Eigen::VectorXd& v);
};

/// A model with every section at the origin, unit radii and zero tension.
FeatureModel empty_model(const Topology& topology);

/// \brief Interpolate two sections (centre, frame, radii and tension) at f in [0, 1]:
/// the assistant sections of Wang-Qin-Guan between two anthropometric ones.
Section interpolate_sections(const Section& a, const Section& b, double f);

/// \brief Smooth assistant section between `a` and `b` at f in [0, 1]: a monotone
/// piecewise-cubic (Fritsch-Butland) interpolation through the neighbouring
/// sections `prev` and `next` (pass `a` or `b` again at a part's ends), so the
/// body is smooth along each part without overshoot: a girth between two sections
/// never exceeds the larger of them.
Section interpolate_sections_smooth(const Section& prev, const Section& a, const Section& b,
                                    const Section& next, double f);

/// \brief Check a model against its topology: section count, radii per section,
/// finite values, unit frames, positive radii.
/// \throw InvalidInputError naming the first bad section.
void validate_model(const Topology& topology, const FeatureModel& model);

}  // namespace sartor::modeling
