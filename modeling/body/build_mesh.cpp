#include "modeling/body/build_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "modeling/body/check_mesh.h"

#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"

namespace sartor::modeling {

Points ring_points(const Section& s, const std::vector<double>& angles) {
  const Points2 contour = section_contour(s.radii, s.tension);
  const std::vector<double> r = polar_resample(contour, angles);
  const Vec3 side = s.side();
  Points out(int(angles.size()), 3);
  for (int k = 0; k < int(angles.size()); ++k)
    out.row(k) = (s.centre + r[k] * (std::cos(angles[k]) * s.reference + std::sin(angles[k]) * side)).transpose();
  return out;
}

namespace {

Section ring_section(const Topology& t, const FeatureModel& model, const BodyTemplate::Ring& ring) {
  const int a = ring.section_a, b = ring.section_b;
  if (ring.f == 0) return model.sections[a];
  const int part = t.sections[a].part;
  const int prev = a > 0 && t.sections[a - 1].part == part ? a - 1 : a;
  const int next = b + 1 < int(t.sections.size()) && t.sections[b + 1].part == part ? b + 1 : b;
  return interpolate_sections_smooth(model.sections[prev], model.sections[a], model.sections[b],
                                     model.sections[next], ring.f);
}

// Angles of a junction ring's points about its centroid in a section's frame,
// unwrapped to increase; equal angles from the first point's when the ring is
// not star-shaped there.
std::vector<double> junction_angles(const Points& loop, const Section& s) {
  const int n = int(loop.rows());
  const Vec3 side = s.side();
  // About the loop's own centroid: the section's centre may project outside a
  // junction loop that lies on the parent's side (an armhole).
  const Vec3 centre = loop.colwise().mean().transpose();
  std::vector<double> a(n);
  bool ok = true;
  for (int k = 0; k < n; ++k) {
    const Vec3 d = loop.row(k).transpose() - centre;
    const double raw = std::atan2(d.dot(side), d.dot(s.reference));
    if (k == 0) {
      a[k] = raw;
      continue;
    }
    double step = std::remainder(raw - a[k - 1], 2 * M_PI);
    if (step <= 1e-6) ok = false;
    a[k] = a[k - 1] + step;
  }
  const double total = a[n - 1] + std::remainder(a[0] - a[n - 1], 2 * M_PI) - a[0];
  if (!ok || std::abs(total - 2 * M_PI) > 1e-3) {
    for (int k = 1; k < n; ++k) a[k] = a[0] + 2 * M_PI * k / n;
  }
  return a;
}

}  // namespace

BodyRings evaluate_rings(const FeatureModel& model, const BodyTemplate& tmpl) {
  const Topology& t = tmpl.topology();
  const int n_parts = int(t.parts.size());
  BodyRings out;
  out.frames.resize(n_parts);
  out.points.resize(n_parts);
  out.angles.resize(n_parts);
  out.poles.assign(n_parts, Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));

  for (int p = 0; p < n_parts; ++p) {
    const auto& spec = t.parts[p];
    const auto& rings = tmpl.parts()[p].rings;
    auto& frames = out.frames[p];
    auto& pts = out.points[p];
    frames.resize(rings.size());
    pts.resize(rings.size());
    for (int r = 0; r < int(rings.size()); ++r)
      if (!rings[r].is_junction) frames[r] = ring_section(t, model, rings[r]);

    if (p == 0) {
      out.angles[p].resize(spec.ring_samples);
      for (int k = 0; k < spec.ring_samples; ++k) out.angles[p][k] = 2 * M_PI * k / spec.ring_samples;
    } else {
      const int parent = t.part(spec.parent);
      Points loop(spec.ring_samples, 3);
      if (spec.attach == "top" || spec.attach == "end") {
        loop = out.points[parent].back();
        out.angles[p] = out.angles[parent];
      } else {
        const auto& torso = out.points[0];
        const int S = t.parts[0].ring_samples;
        if (spec.attach == "armhole_left" || spec.attach == "armhole_right") {
          const auto& hole = tmpl.armhole(spec.attach == "armhole_left" ? 0 : 1);
          for (int k = 0; k < int(hole.size()); ++k) loop.row(k) = torso[hole[k].first].row(hole[k].second);
        } else {
          // The legs' junction rings in template order (see template_mesh.cpp).
          const int m = t.crotch_seam_samples;
          const auto& ring0 = torso[0];
          int k = 0;
          if (spec.attach == "crotch_left") {
            loop.row(k++) = ring0.row(0);
            for (int i = 0; i < m; ++i) loop.row(k++) = out.seam.row(i);
            for (int c = S / 2; c >= 1; --c) loop.row(k++) = ring0.row(c);
          } else {
            for (int c = 0; c > -S / 2; --c) loop.row(k++) = ring0.row((c + S) % S);
            loop.row(k++) = ring0.row(S / 2);
            for (int i = m - 1; i >= 0; --i) loop.row(k++) = out.seam.row(i);
          }
        }
        out.angles[p] = junction_angles(loop, frames[1]);
      }
      pts[0] = loop;
      frames[0] = frames[1];
      frames[0].centre = loop.colwise().mean().transpose();
    }
    for (int r = 0; r < int(rings.size()); ++r)
      if (!rings[r].is_junction) pts[r] = ring_points(frames[r], out.angles[p]);

    if (p == 0) {
      // Crotch seam: straight across the crotch ring from its front centre to its
      // back centre, shared by the two legs.
      const int m = t.crotch_seam_samples;
      const Vec3 f = pts[0].row(0).transpose(), b = pts[0].row(spec.ring_samples / 2).transpose();
      out.seam.resize(m, 3);
      for (int i = 0; i < m; ++i) out.seam.row(i) = (f + (b - f) * double(i + 1) / (m + 1)).transpose();
    }
    if (spec.cap) {
      // The tip closes the last section with a low dome: its pole lies
      // kCapHeight mean radii out along the normal.
      const Section& last = frames.back();
      out.poles[p] = last.centre + last.normal * (kCapHeight * last.radii.mean());
    }
  }
  return out;
}

TriMesh assemble_ring_mesh(const BodyRings& rings, const BodyTemplate& tmpl) {
  TriMesh mesh;
  mesh.vertices.resize(tmpl.vertex_count(), 3);
  const auto& src = tmpl.sources();
  for (int v = 0; v < int(src.size()); ++v) {
    const auto& s = src[v];
    if (s.seam >= 0) mesh.vertices.row(v) = rings.seam.row(s.seam);
    else if (s.pole_of >= 0) mesh.vertices.row(v) = rings.poles[s.pole_of].transpose();
    else mesh.vertices.row(v) = rings.points[s.part][s.ring].row(s.sample);
  }
  mesh.faces = tmpl.faces();
  return mesh;
}

UntangleReport untangle_mesh(TriMesh& mesh, double step, int max_rounds) {
  if (!(step > 0 && step <= 1)) throw InvalidInputError("untangle_mesh: step must lie in (0, 1]");
  UntangleReport rep;
  const int nv = int(mesh.vertices.rows());
  // Every intersecting pair is wanted: each of its faces' vertices moves.
  const CheckMeshOptions all_pairs{.max_reported_pairs = std::numeric_limits<int>::max()};
  MeshCheck check = check_mesh(mesh, all_pairs);
  rep.initial_crossings = rep.final_crossings = check.self_intersections;
  if (check.self_intersections == 0) return rep;

  std::vector<std::vector<int>> neighbours(nv);
  for (int f = 0; f < mesh.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int a = mesh.faces(f, j), b = mesh.faces(f, (j + 1) % 3);
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
  for (auto& n : neighbours) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }

  const Points start = mesh.vertices;
  // Once clean, a few more rounds over every vertex that took part draw the sheets
  // apart by more than rounding (0.5 mm of Draco quantisation in the database),
  // where stopping at the first clean round would leave them touching.
  constexpr int kSettleRounds = 3;
  int settle = kSettleRounds;
  std::vector<char> involved(nv), ever(nv, 0);
  while ((check.self_intersections > 0 || settle > 0) && rep.rounds < max_rounds) {
    if (check.self_intersections > 0) {
      std::fill(involved.begin(), involved.end(), 0);
      for (const auto& [a, b] : check.intersecting_pairs)
        for (int f : {a, b})
          for (int j = 0; j < 3; ++j) involved[mesh.faces(f, j)] = ever[mesh.faces(f, j)] = 1;
    } else {
      involved = ever;
      --settle;
    }
    Points next = mesh.vertices;
    for (int v = 0; v < nv; ++v) {
      if (!involved[v] || neighbours[v].empty()) continue;
      Vec3 mean = Vec3::Zero();
      for (int u : neighbours[v]) mean += mesh.vertices.row(u).transpose();
      mean /= double(neighbours[v].size());
      next.row(v) += step * (mean.transpose() - mesh.vertices.row(v));
    }
    mesh.vertices = std::move(next);
    ++rep.rounds;
    check = check_mesh(mesh, all_pairs);
  }
  rep.final_crossings = check.self_intersections;
  for (int v = 0; v < nv; ++v) {
    const double d = (mesh.vertices.row(v) - start.row(v)).norm();
    rep.moved_vertices += d > 0;
    rep.max_shift_mm = std::max(rep.max_shift_mm, d);
  }
  return rep;
}

TriMesh assemble_mesh(const BodyRings& rings, const BodyTemplate& tmpl) {
  TriMesh mesh = assemble_ring_mesh(rings, tmpl);
  untangle_mesh(mesh);
  return mesh;
}

TriMesh build_mesh(const FeatureModel& model, const BodyTemplate& tmpl) {
  return assemble_mesh(evaluate_rings(model, tmpl), tmpl);
}

OMesh build_openmesh(const FeatureModel& model, const BodyTemplate& tmpl) {
  const TriMesh m = build_mesh(model, tmpl);
  OMesh om = tmpl.openmesh();
  for (auto vh : om.vertices()) {
    const auto row = m.vertices.row(vh.idx());
    om.set_point(vh, OMesh::Point(row(0), row(1), row(2)));
  }
  return om;
}

}  // namespace sartor::modeling
