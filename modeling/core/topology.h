#pragma once
/// \file The fixed feature-model topology (schema/topology.json): parts, their named
/// cross-sections, key points per section and the junctions between parts. Every
/// body, scanned or generated, has exactly this topology, so a body is a
/// fixed-length vector and a mesh is the template connectivity plus positions.

#include <string>
#include <vector>

namespace sartor::modeling {

/// One named cross-section of a part.
struct SectionSpec {
  std::string name;         ///< unique across the topology ("bust", "knee_left")
  std::string category;     ///< "joint", "primary" or "anthropometric" (Wang-Qin-Guan)
  int assistants_after = 0; ///< interpolated rings between this section and the next
  std::string description;  ///< the anthropometric level
  int part = -1;            ///< index of the owning part
};

/// One part: a generalised cylinder of sections from its root end to its tip.
struct PartSpec {
  std::string name;        ///< "torso", "arm_left", ...
  std::string parent;      ///< part it hangs from ("" for the torso)
  std::string attach;      ///< "root", "top", "end", "armhole_left", "crotch_right", ...
  int key_points = 0;      ///< key points per section, at equal angles
  int ring_samples = 0;    ///< mesh vertices per ring
  bool cap = false;        ///< closed at the tip by a pole vertex
  int first_section = 0;   ///< global index of its first section
  int section_count = 0;   ///< number of its sections
};

/// The whole topology.
struct Topology {
  std::string name;
  int version = 0;
  std::vector<PartSpec> parts;
  std::vector<SectionSpec> sections;  ///< all sections, part by part, root to tip
  std::string armhole_lower, armhole_upper;  ///< torso sections bounding the armhole
  int armhole_half_width = 0;  ///< torso ring columns either side of the side line
  int crotch_seam_samples = 0; ///< interior vertices of the crotch seam

  /// Index of a section by name. \throw InvalidInputError when unknown.
  int section(const std::string& name) const;
  /// Index of a part by name. \throw InvalidInputError when unknown.
  int part(const std::string& name) const;
  /// Length of the flat parameter vector of a FeatureModel.
  int parameter_count() const;
};

/// \brief Parse a topology from JSON text. \throw InvalidInputError when malformed.
Topology parse_topology(const std::string& json_text);

/// The topology compiled into sartor (schema/topology.json); parsed once.
const Topology& builtin_topology();

}  // namespace sartor::modeling
