#pragma once
/// \file A simulated body scanner: towers of depth cameras around the subject cast
/// rays at the body mesh; occluded and grazing surface is missed (holes), range
/// noise is added along each ray, and stray points and dense noise clusters appear
/// away from the body. The subject stands at a random yaw and offset.
///
/// The booth: `towers` towers stand evenly around the booth axis (x = y = 0) at
/// tower_distance_mm; each carries `cameras_per_tower` pinhole depth cameras that
/// split the height 0..2100 mm into equal bands and look at the axis, the bottom
/// camera tilted down to the feet and the top one tilted up to the head. Rays are
/// cast on a square angular grid whose pitch is calibrated (a coarse pass, then
/// scaled) so the body gets about target_points points. Each ray keeps its first
/// hit only (occlusion), and only when the angle between ray and surface normal
/// is below grazing_limit_deg.

#include <cstdint>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// A dimple in the body's surface that the mesh is too coarse to hold (the navel:
/// the feature model's rings lie 30-50 mm apart there and its samples 14 mm):
/// rays that hit the mesh within radius_mm of the axis through `centre` along
/// `normal` (outward, unit) reach depth_mm (1 - (r / radius_mm)^2)^2 deeper along
/// the normal, r the distance from the axis (depth_mm at most radius_mm). In the
/// body's frame, before the pose.
struct SurfaceDimple {
  Vec3 centre = Vec3::Zero();
  Vec3 normal = Vec3::UnitX();
  double radius_mm = 0;
  double depth_mm = 0;
};

/// Options of the simulated scanner. Defaults model a four-tower booth.
struct ScanSimOptions {
  int towers = 4;                       ///< camera towers evenly around the subject
  int cameras_per_tower = 4;            ///< depth cameras stacked up each tower
  double tower_distance_mm = 1200;      ///< from the booth centre to each tower
  std::size_t target_points = 400'000;  ///< approximate body points returned
  double range_noise_mm = 1.0;          ///< sd of Gaussian noise along the ray
  double grazing_limit_deg = 80;        ///< rays more oblique than this miss
  double stray_fraction = 0.004;        ///< uniform stray points in the booth cylinder
                                        ///< (radius 0.92 tower_distance_mm, z 0..2200 mm),
                                        ///< as a share of the body points
  int noise_clusters = 3;               ///< dense clusters of noise points
  int cluster_points = 300;             ///< points in each cluster (Gaussian blob, sd 15-30 mm)
  double cluster_min_distance_mm = 500; ///< every cluster point this far or more from the
                                        ///< body surface
  double cluster_max_distance_mm = 900; ///< and no farther
  bool random_pose = true;              ///< random yaw in [0, 360) and xy offset
  double max_offset_mm = 50;            ///< offset range when random_pose
  double yaw_deg = 0;                   ///< fixed yaw when !random_pose
  bool floor_patch = false;             ///< add a patch of floor points around the feet:
                                        ///< a disc of radius 450 mm at z = 0 (plus range
                                        ///< noise), 5% as many points as the body
  std::vector<SurfaceDimple> dimples{}; ///< the body's details the mesh does not hold
                                        ///< (SynthesisResult::navel)
};

/// What the scanner did, beside the points.
struct ScanSimResult {
  Points points;              ///< #P by 3, millimetres, body + noise, shuffled
  std::size_t body_points = 0;     ///< points on the body surface
  std::size_t stray_points = 0;    ///< uniform stray points
  std::size_t cluster_points = 0;  ///< points in dense noise clusters
  std::size_t floor_points = 0;    ///< floor patch points
  double yaw_deg = 0;              ///< yaw applied to the subject (about z)
  Vec3 offset = Vec3::Zero();      ///< offset applied after the yaw (z = 0)
  double missed_area_fraction = 0; ///< share of the surface area no camera saw, by whole
                                   ///< triangles: a face with any kept hit counts as seen
};

/// \brief Scan a mesh (mm, z up, soles at z = 0, facing +x).
/// \param body #V by 3 vertices (mm) and #F by 3 outward faces.
/// \param seed seeds all randomness; the same seed gives the same scan (with any
/// thread count and standard library).
/// \return the points in random order, with how many are body, floor, stray and
/// cluster points. The body is posed first: yaw about the z axis through the
/// origin, then the xy offset.
/// \throw InvalidInputError for an empty mesh, bad face indices, invalid options
/// ("Violated constraint: ScanSimOptions::towers >= 1"), or a body that reaches
/// the towers or that no camera sees.
ScanSimResult simulate_scan(const TriMesh& body, const ScanSimOptions& opts = {},
                            std::uint64_t seed = 1);

namespace detail {
/// \brief The point of triangle (a, b, c) closest to p (a for a degenerate
/// triangle). Shared with the tests that measure points against a mesh.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);
}  // namespace detail

}  // namespace sartor::modeling
