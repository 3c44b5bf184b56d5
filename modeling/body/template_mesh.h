#pragma once
/// \file The template connectivity of the body mesh, built once from the topology.
/// Every body shares it: a body is a #V by 3 position array on this template.
///
/// Parts are tubes of rings (one per section and assistant section). Children are
/// joined to their parent by shared boundary curves (Wang, Qin & Guan, section IV.C):
/// the neck starts on the torso's top ring and the head, hands and feet on their
/// parent's last ring; each leg starts on half of the torso's crotch ring closed by
/// the crotch seam, which the two legs share; each arm starts on the boundary of an
/// armhole cut in the torso's side between the armhole sections. Tips are closed by
/// a pole vertex. The result is one closed, oriented, genus-0 triangle mesh.

#include <vector>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "modeling/core/topology.h"
#include "modeling/core/types.h"

namespace sartor::modeling {

/// OpenMesh's array-kernel triangle mesh with double positions.
struct OpenMeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<OpenMeshTraits>;

/// The fixed connectivity and the recipe for every vertex.
class BodyTemplate {
 public:
  /// One ring of a part: between sections a and b at fraction f (a == b, f = 0 for a
  /// named section). `vertices` has the part's ring_samples entries (or the junction
  /// loop's length); -1 marks a torso sample inside an armhole (it has no vertex).
  struct Ring {
    int section_a = -1, section_b = -1;
    double f = 0;
    bool is_junction = false;  ///< first ring of a child: positions come from the parent
    std::vector<int> vertices;
  };
  /// A part's rings from root to tip, and its pole vertex (-1 when not capped).
  struct Part {
    std::vector<Ring> rings;
    int pole = -1;
  };
  /// Where each vertex's position comes from.
  struct VertexSource {
    int part = -1, ring = -1, sample = -1;  ///< ring sample, or
    int seam = -1;                          ///< crotch-seam vertex, or
    int pole_of = -1;                       ///< pole of this part
  };

  explicit BodyTemplate(const Topology& topology);
  /// The template of builtin_topology(), built once.
  static const BodyTemplate& builtin();

  const Topology& topology() const { return topology_; }
  const std::vector<Part>& parts() const { return parts_; }
  const Faces& faces() const { return faces_; }
  int vertex_count() const { return int(sources_.size()); }
  const std::vector<VertexSource>& sources() const { return sources_; }
  /// Interior crotch-seam vertices, front to back.
  const std::vector<int>& seam() const { return seam_; }
  /// Torso (ring, column) pairs of each armhole loop in the arm's ring order
  /// (0 left, 1 right).
  const std::vector<std::pair<int, int>>& armhole(int side) const { return armhole_[side]; }
  /// Torso ring indices of the armhole's lower and upper sections.
  int armhole_lower_ring() const { return armhole_lower_ring_; }
  int armhole_upper_ring() const { return armhole_upper_ring_; }
  /// Torso ring index of a named torso section.
  int torso_ring(int section) const;
  /// Ring index in its part of a named section.
  int ring_of(int section) const;
  /// An OpenMesh mesh with this connectivity (all positions zero).
  const OMesh& openmesh() const { return omesh_; }

 private:
  Topology topology_;
  std::vector<Part> parts_;
  std::vector<VertexSource> sources_;
  std::vector<int> seam_;
  std::vector<std::pair<int, int>> armhole_[2];
  int armhole_lower_ring_ = -1, armhole_upper_ring_ = -1;
  Faces faces_;
  OMesh omesh_;
};

}  // namespace sartor::modeling
