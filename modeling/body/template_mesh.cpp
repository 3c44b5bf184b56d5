#include "modeling/body/template_mesh.h"

#include <string>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {

// The rings of a part: an optional junction ring, then each section followed by
// its assistant sections (none after the last).
BodyTemplate::Ring make_ring(int a, int b, double f, bool is_junction) {
  BodyTemplate::Ring r;
  r.section_a = a, r.section_b = b, r.f = f, r.is_junction = is_junction;
  return r;
}

std::vector<BodyTemplate::Ring> part_rings(const Topology& t, int p) {
  const auto& part = t.parts[p];
  std::vector<BodyTemplate::Ring> rings;
  if (part.attach != "root") rings.push_back(make_ring(-1, -1, 0, true));
  for (int i = 0; i < part.section_count; ++i) {
    const int g = part.first_section + i;
    rings.push_back(make_ring(g, g, 0, false));
    if (i + 1 == part.section_count) break;
    const int a = t.sections[g].assistants_after;
    for (int j = 1; j <= a; ++j) rings.push_back(make_ring(g, g + 1, double(j) / (a + 1), false));
  }
  return rings;
}

}  // namespace

BodyTemplate::BodyTemplate(const Topology& topology) : topology_(topology) {
  const Topology& t = topology_;
  const int n_parts = int(t.parts.size());
  parts_.resize(n_parts);
  for (int p = 0; p < n_parts; ++p) parts_[p].rings = part_rings(t, p);

  const int torso = t.part("torso");
  SARTOR_ASSERT(torso == 0, "the torso must be the first part");
  const int S = t.parts[torso].ring_samples;
  SARTOR_ASSERT(S % 4 == 0, "torso ring samples must be a multiple of 4");
  auto& torso_rings = parts_[torso].rings;
  armhole_lower_ring_ = torso_ring(t.section(t.armhole_lower));
  armhole_upper_ring_ = torso_ring(t.section(t.armhole_upper));
  const int lo = armhole_lower_ring_, up = armhole_upper_ring_;
  const int h = t.armhole_half_width;
  const int nv = up - lo;
  SARTOR_ASSERT(nv >= 2 && nv % 2 == 0, "armhole must span an even number of torso rings");
  // Column ranges [first, last] of the hole quads of the left (+y) and right sides.
  const int left_c = S / 4, right_c = 3 * S / 4;
  auto inside_hole_vertex = [&](int r, int c) {
    if (r <= lo || r >= up) return false;
    return (c > left_c - h && c < left_c + h) || (c > right_c - h && c < right_c + h);
  };
  auto is_hole_quad = [&](int r, int c) {
    if (r < lo || r >= up) return false;
    return (c >= left_c - h && c < left_c + h) || (c >= right_c - h && c < right_c + h);
  };

  auto new_vertex = [&](VertexSource src) {
    sources_.push_back(src);
    return int(sources_.size()) - 1;
  };

  // Torso vertices, ring by ring.
  for (int r = 0; r < int(torso_rings.size()); ++r) {
    torso_rings[r].vertices.assign(S, -1);
    for (int c = 0; c < S; ++c)
      if (!inside_hole_vertex(r, c)) torso_rings[r].vertices[c] = new_vertex({.part = torso, .ring = r, .sample = c});
  }
  // Crotch seam, front to back.
  const int m = t.crotch_seam_samples;
  for (int i = 0; i < m; ++i) seam_.push_back(new_vertex({.seam = i}));

  // Armhole loops in the arm's ring order (see the header of this file's header).
  for (int side = 0; side < 2; ++side) {
    auto& loop = armhole_[side];
    const int C = side == 0 ? left_c : right_c;
    if (side == 0) {
      const int cf = C - h, cb = C + h;
      for (int r = lo + nv / 2; r > lo; --r) loop.push_back({r, cf});
      loop.push_back({lo, cf});
      for (int c = cf + 1; c < cb; ++c) loop.push_back({lo, c});
      loop.push_back({lo, cb});
      for (int r = lo + 1; r < up; ++r) loop.push_back({r, cb});
      loop.push_back({up, cb});
      for (int c = cb - 1; c > cf; --c) loop.push_back({up, c});
      loop.push_back({up, cf});
      for (int r = up - 1; r > lo + nv / 2; --r) loop.push_back({r, cf});
    } else {
      const int cf = C + h, cb = C - h;
      for (int r = lo + nv / 2; r < up; ++r) loop.push_back({r, cf});
      loop.push_back({up, cf});
      for (int c = cf - 1; c > cb; --c) loop.push_back({up, c});
      loop.push_back({up, cb});
      for (int r = up - 1; r > lo; --r) loop.push_back({r, cb});
      loop.push_back({lo, cb});
      for (int c = cb + 1; c < cf; ++c) loop.push_back({lo, c});
      loop.push_back({lo, cf});
      for (int r = lo + 1; r < lo + nv / 2; ++r) loop.push_back({r, cf});
    }
  }

  // Child parts: the junction ring reuses parent vertices, the rest are new.
  for (int p = 1; p < n_parts; ++p) {
    const auto& spec = t.parts[p];
    auto& rings = parts_[p].rings;
    const int parent = t.part(spec.parent);
    SARTOR_ASSERT(parent < p, "parents must come before their children");
    auto& junction = rings[0].vertices;
    if (spec.attach == "top" || spec.attach == "end") {
      junction = parts_[parent].rings.back().vertices;
    } else if (spec.attach == "armhole_left" || spec.attach == "armhole_right") {
      for (auto [r, c] : armhole_[spec.attach == "armhole_left" ? 0 : 1])
        junction.push_back(torso_rings[r].vertices[c]);
    } else if (spec.attach == "crotch_left") {
      const auto& ring0 = torso_rings[0].vertices;
      junction.push_back(ring0[0]);
      for (int i = 0; i < m; ++i) junction.push_back(seam_[i]);
      for (int c = S / 2; c >= 1; --c) junction.push_back(ring0[c]);
    } else if (spec.attach == "crotch_right") {
      const auto& ring0 = torso_rings[0].vertices;
      for (int c = 0; c > -S / 2; --c) junction.push_back(ring0[(c + S) % S]);
      junction.push_back(ring0[S / 2]);
      for (int i = m - 1; i >= 0; --i) junction.push_back(seam_[i]);
    } else {
      throw InvalidInputError("topology: part " + spec.name + " has unknown attach '" + spec.attach + "'");
    }
    if (int(junction.size()) != spec.ring_samples)
      throw InvalidInputError("topology: part " + spec.name + " joins its parent on a ring of " +
                              std::to_string(junction.size()) + " vertices but has ring_samples " +
                              std::to_string(spec.ring_samples));
    for (int r = 1; r < int(rings.size()); ++r) {
      rings[r].vertices.resize(spec.ring_samples);
      for (int k = 0; k < spec.ring_samples; ++k) rings[r].vertices[k] = new_vertex({.part = p, .ring = r, .sample = k});
    }
    if (spec.cap) parts_[p].pole = new_vertex({.pole_of = p});
  }

  // Faces: quads between consecutive rings (outward: rings run counter-clockwise
  // about the part normal and follow it), fans at the poles.
  std::vector<Eigen::Vector3i> faces;
  auto quad = [&](int a0, int a1, int b1, int b0) {
    faces.emplace_back(a0, a1, b1);
    faces.emplace_back(a0, b1, b0);
  };
  for (int p = 0; p < n_parts; ++p) {
    const auto& rings = parts_[p].rings;
    for (int r = 0; r + 1 < int(rings.size()); ++r) {
      const auto& A = rings[r].vertices;
      const auto& B = rings[r + 1].vertices;
      const int n = int(A.size());
      for (int k = 0; k < n; ++k) {
        if (p == torso && is_hole_quad(r, k)) continue;
        quad(A[k], A[(k + 1) % n], B[(k + 1) % n], B[k]);
      }
    }
    if (parts_[p].pole >= 0) {
      const auto& L = rings.back().vertices;
      const int n = int(L.size());
      for (int k = 0; k < n; ++k) faces.emplace_back(L[k], L[(k + 1) % n], parts_[p].pole);
    }
  }
  faces_.resize(int(faces.size()), 3);
  for (int i = 0; i < int(faces.size()); ++i) faces_.row(i) = faces[i].transpose();

  // OpenMesh refuses complex edges and inconsistent orientation: a check of the
  // template's construction that every body inherits.
  std::vector<OMesh::VertexHandle> vh(sources_.size());
  for (auto& v : vh) v = omesh_.add_vertex(OMesh::Point(0, 0, 0));
  for (const auto& f : faces) {
    auto fh = omesh_.add_face(vh[f[0]], vh[f[1]], vh[f[2]]);
    SARTOR_ASSERT(fh.is_valid(), "template face rejected by OpenMesh (non-manifold or mis-oriented)");
  }
}

const BodyTemplate& BodyTemplate::builtin() {
  static const BodyTemplate tmpl(builtin_topology());
  return tmpl;
}

int BodyTemplate::torso_ring(int section) const {
  const auto& rings = parts_[0].rings;
  for (int r = 0; r < int(rings.size()); ++r)
    if (rings[r].section_a == section && rings[r].f == 0) return r;
  throw InvalidInputError("section " + topology_.sections[section].name + " is not a torso section");
}

int BodyTemplate::ring_of(int section) const {
  const auto& rings = parts_[topology_.sections[section].part].rings;
  for (int r = 0; r < int(rings.size()); ++r)
    if (rings[r].section_a == section && rings[r].f == 0) return r;
  SARTOR_ASSERT(false, "section without a ring");
  return -1;
}

}  // namespace sartor::modeling
