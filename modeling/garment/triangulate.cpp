#include "modeling/garment/triangulate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {

double orient(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

// > 0 when d lies inside the circumcircle of the counter-clockwise triangle abc.
double in_circle(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const Vec2 ad = a - d, bd = b - d, cd = c - d;
  return ad.squaredNorm() * (bd.x() * cd.y() - cd.x() * bd.y()) -
         bd.squaredNorm() * (ad.x() * cd.y() - cd.x() * ad.y()) +
         cd.squaredNorm() * (ad.x() * bd.y() - bd.x() * ad.y());
}

struct Tri {
  std::array<int, 3> v;
  Vec2 centre;
  double r2;
  bool alive = true;
};

Tri make_tri(const std::vector<Vec2>& p, int a, int b, int c) {
  if (orient(p[a], p[b], p[c]) < 0) std::swap(b, c);
  const Vec2 A = p[a], B = p[b], C = p[c];
  const double d =
      2 * (A.x() * (B.y() - C.y()) + B.x() * (C.y() - A.y()) + C.x() * (A.y() - B.y()));
  Tri t{{a, b, c}, Vec2::Zero(), 0};
  if (std::abs(d) < 1e-300) {
    t.centre = (A + B + C) / 3;
    t.r2 = 1e300;  // degenerate: always in conflict, removed by the next insertion
    return t;
  }
  const double a2 = A.squaredNorm(), b2 = B.squaredNorm(), c2 = C.squaredNorm();
  t.centre = Vec2((a2 * (B.y() - C.y()) + b2 * (C.y() - A.y()) + c2 * (A.y() - B.y())) / d,
                  (a2 * (C.x() - B.x()) + b2 * (A.x() - C.x()) + c2 * (B.x() - A.x())) / d);
  t.r2 = (A - t.centre).squaredNorm();
  return t;
}

// Bowyer-Watson over `p` (whose last three points are the enclosing triangle's
// corners), inserting the others in order; the triangles keep those corners.
std::vector<std::array<int, 3>> bowyer_watson_enclosed(const std::vector<Vec2>& p) {
  const int n = int(p.size()) - 3;
  std::vector<Tri> tris{make_tri(p, n, n + 1, n + 2)};
  std::vector<int> bad;
  std::map<std::pair<int, int>, int> edge_count;
  for (int i = 0; i < n; ++i) {
    bad.clear();
    for (int t = 0; t < int(tris.size()); ++t) {
      if (!tris[t].alive) continue;
      if ((p[i] - tris[t].centre).squaredNorm() < tris[t].r2 * (1 + 1e-12)) bad.push_back(t);
    }
    if (bad.empty())
      throw SolverError("Bowyer-Watson: point " + std::to_string(i) + " lies in no circumcircle");
    // The cavity's boundary: edges of bad triangles not shared by two of them.
    edge_count.clear();
    for (int t : bad) {
      tris[t].alive = false;
      for (int k = 0; k < 3; ++k) {
        const int a = tris[t].v[k], b = tris[t].v[(k + 1) % 3];
        ++edge_count[{std::min(a, b), std::max(a, b)}];
      }
    }
    for (int t : bad)
      for (int k = 0; k < 3; ++k) {
        const int a = tris[t].v[k], b = tris[t].v[(k + 1) % 3];
        if (edge_count[{std::min(a, b), std::max(a, b)}] == 1) tris.push_back(make_tri(p, a, b, i));
      }
    // Compact now and then so the scan stays short.
    if (tris.size() > 4 * std::size_t(i + 8)) {
      std::erase_if(tris, [](const Tri& t) { return !t.alive; });
    }
  }
  std::vector<std::array<int, 3>> out;
  for (const Tri& t : tris)
    if (t.alive) out.push_back(t.v);
  return out;
}

std::vector<Vec2> with_enclosing_triangle(const Points2& points) {
  const int n = int(points.rows());
  std::vector<Vec2> p(n + 3);
  Vec2 lo(1e300, 1e300), hi(-1e300, -1e300);
  for (int i = 0; i < n; ++i) {
    p[i] = points.row(i).transpose();
    lo = lo.cwiseMin(p[i]), hi = hi.cwiseMax(p[i]);
  }
  const Vec2 mid = 0.5 * (lo + hi);
  const double span = std::max((hi - lo).maxCoeff(), 1.0) * 20;
  p[n] = mid + Vec2(-span, -span);
  p[n + 1] = mid + Vec2(span, -span);
  p[n + 2] = mid + Vec2(0, span);
  return p;
}

std::uint64_t key(int a, int b) {
  return (std::uint64_t(std::uint32_t(a)) << 32) | std::uint32_t(b);
}
std::uint64_t ukey(int a, int b) { return key(std::min(a, b), std::max(a, b)); }

// A triangulation with its directed edges indexed, for edge flips.
class FlipMesh {
 public:
  FlipMesh(const std::vector<Vec2>& p, std::vector<std::array<int, 3>> tris)
      : p_(p), t_(std::move(tris)) {
    for (int f = 0; f < int(t_.size()); ++f) index(f);
  }
  const std::vector<std::array<int, 3>>& triangles() const { return t_; }
  const Vec2& point(int i) const { return p_[i]; }
  bool has_edge(int a, int b) const { return owner_.count(key(a, b)) || owner_.count(key(b, a)); }

  // The undirected edges, each once.
  std::vector<std::pair<int, int>> edges() const {
    std::vector<std::pair<int, int>> e;
    for (const auto& t : t_)
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        if (a < b || !owner_.count(key(b, a))) e.emplace_back(a, b);
      }
    return e;
  }

  // The vertices opposite the edge a-b: c in (a, b, c), d in (b, a, d); false
  // when the edge has a triangle on one side only.
  bool opposite(int a, int b, int& c, int& d) const {
    const auto f = owner_.find(key(a, b)), g = owner_.find(key(b, a));
    if (f == owner_.end() || g == owner_.end()) return false;
    c = third(f->second, a, b), d = third(g->second, b, a);
    return true;
  }

  // True when the two triangles on a-b form a strictly convex quadrilateral,
  // so the edge can be flipped to c-d.
  bool flippable(int a, int b) const {
    int c = -1, d = -1;
    if (!opposite(a, b, c, d)) return false;
    return orient(p_[a], p_[d], p_[c]) > 0 && orient(p_[d], p_[b], p_[c]) > 0;
  }

  // Replaces a-b by c-d; returns {c, d}.
  std::pair<int, int> flip(int a, int b) {
    int c = -1, d = -1;
    opposite(a, b, c, d);
    const int f = owner_.at(key(a, b)), g = owner_.at(key(b, a));
    unindex(f), unindex(g);
    t_[f] = {a, d, c};
    t_[g] = {d, b, c};
    index(f), index(g);
    return {c, d};
  }

  // True when the edge a-b is not locally Delaunay (and can be flipped).
  bool should_flip(int a, int b) const {
    int c = -1, d = -1;
    if (!opposite(a, b, c, d) || !flippable(a, b)) return false;
    const double scale = (p_[a] - p_[b]).squaredNorm() + (p_[c] - p_[d]).squaredNorm();
    return in_circle(p_[a], p_[b], p_[c], p_[d]) > 1e-12 * scale * scale;
  }

 private:
  int third(int f, int a, int b) const {
    for (int v : t_[f])
      if (v != a && v != b) return v;
    return -1;
  }
  void index(int f) {
    for (int k = 0; k < 3; ++k) owner_[key(t_[f][k], t_[f][(k + 1) % 3])] = f;
  }
  void unindex(int f) {
    for (int k = 0; k < 3; ++k) owner_.erase(key(t_[f][k], t_[f][(k + 1) % 3]));
  }

  const std::vector<Vec2>& p_;
  std::vector<std::array<int, 3>> t_;
  std::unordered_map<std::uint64_t, int> owner_;
};

// Puts the segment a-b into the triangulation by flipping the edges that cross
// it (Sloan's edge recovery), then flips the new edges back towards Delaunay
// wherever no constraint forbids it. \throw SolverError (through `fail`) when a
// constraint crosses another or runs through a point.
template <class Fail>
void recover_edge(FlipMesh& m, int a, int b, const std::unordered_set<std::uint64_t>& constrained,
                  Fail&& fail) {
  if (m.has_edge(a, b)) return;
  auto cross_ab = [&](int u, int v) {
    return segments_cross(m.point(u), m.point(v), m.point(a), m.point(b));
  };
  std::deque<std::pair<int, int>> crossing;
  for (const auto& [u, v] : m.edges()) {
    if (u == a || u == b || v == a || v == b) continue;
    if (cross_ab(u, v)) {
      if (constrained.count(ukey(u, v)))
        fail("constraint " + std::to_string(a) + "-" + std::to_string(b) + " crosses constraint " +
             std::to_string(u) + "-" + std::to_string(v));
      crossing.emplace_back(u, v);
    }
  }
  std::vector<std::pair<int, int>> made;
  // Each pass over the list flips at least one edge of a crossing chain.
  std::size_t stalled = 0;
  while (!crossing.empty()) {
    const auto [u, v] = crossing.front();
    crossing.pop_front();
    if (!m.flippable(u, v)) {
      crossing.emplace_back(u, v);
      if (++stalled > crossing.size() + 1)
        fail("cannot recover constraint " + std::to_string(a) + "-" + std::to_string(b));
      continue;
    }
    stalled = 0;
    const auto [c, d] = m.flip(u, v);
    if (c != a && c != b && d != a && d != b && cross_ab(c, d))
      crossing.emplace_back(c, d);
    else
      made.emplace_back(c, d);
  }
  if (!m.has_edge(a, b))
    fail("constraint " + std::to_string(a) + "-" + std::to_string(b) + " runs through a point");
  // Restore the Delaunay property among the new edges (Lawson), keeping a-b.
  for (bool again = true; again;) {
    again = false;
    for (auto& e : made) {
      if (ukey(e.first, e.second) == ukey(a, b) || constrained.count(ukey(e.first, e.second)))
        continue;
      if (!m.has_edge(e.first, e.second) || !m.should_flip(e.first, e.second)) continue;
      e = m.flip(e.first, e.second);
      again = true;
    }
  }
}

}  // namespace

Faces bowyer_watson(const Points2& points) {
  const int n = int(points.rows());
  const std::vector<Vec2> p = with_enclosing_triangle(points);
  std::vector<std::array<int, 3>> out;
  for (const auto& t : bowyer_watson_enclosed(p))
    if (t[0] < n && t[1] < n && t[2] < n) out.push_back(t);
  Faces f(out.size(), 3);
  for (std::size_t k = 0; k < out.size(); ++k) f.row(k) << out[k][0], out[k][1], out[k][2];
  return f;
}

bool segments_cross(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
  const double o1 = orient(p, q, a), o2 = orient(p, q, b);
  const double o3 = orient(a, b, p), o4 = orient(a, b, q);
  return ((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0));
}

bool point_in_polygon(const Points2& poly, const Vec2& q) {
  bool inside = false;
  const int n = int(poly.rows());
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = poly.row(i).transpose(), b = poly.row(j).transpose();
    if ((a.y() > q.y()) != (b.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (q.x() < x) inside = !inside;
    }
  }
  return inside;
}

PieceTriangulation triangulate_piece(const std::string& piece, const Points2& boundary,
                                     const Points2& interior, const std::vector<VertexLock>& locks,
                                     const std::vector<std::pair<int, int>>& segments,
                                     const TriangulateOptions& opts) {
  const int nb = int(boundary.rows()), ni = int(interior.rows());
  auto fail = [&](const std::string& what) {
    throw SolverError("garment piece " + piece + ": triangulation " + what);
  };
  if (nb < 3) fail("needs a boundary of at least 3 points");
  for (int i = 0; i < ni; ++i)
    if (!point_in_polygon(boundary, interior.row(i).transpose()))
      fail("has interior point " + std::to_string(nb + i) + " outside the boundary");
  PieceTriangulation out;
  out.points.resize(nb + ni, 2);
  out.points << boundary, interior;
  out.boundary_count = nb;
  const int n = nb + ni;

  // Bowyer-Watson, then the boundary edges and the given segments recovered.
  const std::vector<Vec2> p = with_enclosing_triangle(out.points);
  FlipMesh mesh(p, bowyer_watson_enclosed(p));
  std::vector<std::pair<int, int>> constraints;
  for (int i = 0; i < nb; ++i) constraints.emplace_back(i, (i + 1) % nb);
  for (const auto& [a, b] : segments) {
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
      fail("has a segment " + std::to_string(a) + "-" + std::to_string(b) + " of no two points");
    constraints.emplace_back(a, b);
  }
  std::unordered_set<std::uint64_t> constrained;
  for (const auto& [a, b] : constraints) constrained.insert(ukey(a, b));
  for (const auto& [a, b] : constraints) {
    if (!mesh.has_edge(a, b)) ++out.recovered_edges;
    recover_edge(mesh, a, b, constrained, fail);
  }

  std::vector<std::array<int, 3>> kept;
  for (const auto& t : mesh.triangles()) {
    if (t[0] >= n || t[1] >= n || t[2] >= n) continue;  // the enclosing triangle's
    const Vec2 c = (p[t[0]] + p[t[1]] + p[t[2]]) / 3;
    if (point_in_polygon(boundary, c))
      kept.push_back(t);
    else
      ++out.removed_outside;
  }
  // Topology: every boundary edge present once, in the loop's direction; every
  // other edge shared by exactly two triangles; every vertex used; a disk.
  std::map<std::pair<int, int>, int> half;  // directed edge -> count
  for (const auto& t : kept)
    for (int k = 0; k < 3; ++k) ++half[{t[k], t[(k + 1) % 3]}];
  std::set<std::pair<int, int>> undirected;
  for (const auto& [e, c] : half) {
    if (c != 1)
      fail("has a repeated edge " + std::to_string(e.first) + "-" + std::to_string(e.second));
    undirected.insert({std::min(e.first, e.second), std::max(e.first, e.second)});
  }
  for (int i = 0; i < nb; ++i) {
    const int a = i, b = (i + 1) % nb;
    if (!half.count({a, b}) || half.count({b, a}))
      fail("lost boundary edge " + std::to_string(a) + "-" + std::to_string(b) +
           " (the boundary crosses itself)");
  }
  for (const auto& [e, c] : half) {
    const bool is_boundary = (e.second == (e.first + 1) % nb) && e.first < nb && e.second < nb;
    if (!is_boundary && !half.count({e.second, e.first}))
      fail("has an extra boundary edge " + std::to_string(e.first) + "-" +
           std::to_string(e.second));
  }
  std::vector<char> used(nb + ni, 0);
  for (const auto& t : kept)
    for (int v : t) used[v] = 1;
  for (int v = 0; v < nb + ni; ++v)
    if (!used[v]) fail("left point " + std::to_string(v) + " unused");
  const long euler = long(nb + ni) - long(undirected.size()) + long(kept.size());
  if (euler != 1) fail("is not a disk (V - E + F = " + std::to_string(euler) + ")");

  out.faces.resize(kept.size(), 3);
  for (std::size_t k = 0; k < kept.size(); ++k)
    out.faces.row(k) << kept[k][0], kept[k][1], kept[k][2];

  // Umbrella smoothing of the interior points; a move that would fold a
  // triangle is not made.
  std::vector<std::vector<int>> nbrs(nb + ni), vfaces(nb + ni);
  for (const auto& [e, c] : half) nbrs[e.first].push_back(e.second);
  for (std::size_t f = 0; f < kept.size(); ++f)
    for (int v : kept[f]) vfaces[v].push_back(int(f));
  for (int it = 0; it < opts.smoothing_iterations; ++it) {
    for (int v = nb; v < nb + ni; ++v) {
      const VertexLock lock = locks.empty() ? VertexLock::free : locks[v - nb];
      if (lock == VertexLock::fixed) continue;
      std::set<int> ring;
      for (int f : vfaces[v])
        for (int u : kept[f])
          if (u != v) ring.insert(u);
      Vec2 mean = Vec2::Zero();
      for (int u : ring) mean += out.points.row(u).transpose();
      mean /= double(ring.size());
      const Vec2 old = out.points.row(v).transpose();
      Vec2 next = old + opts.smoothing_weight * (mean - old);
      if (lock == VertexLock::vertical_only) next.x() = old.x();
      out.points.row(v) = next.transpose();
      bool ok = true;
      for (int f : vfaces[v]) {
        const auto& t = kept[f];
        const Vec2 a = out.points.row(t[0]).transpose(), b = out.points.row(t[1]).transpose(),
                   c = out.points.row(t[2]).transpose();
        if (orient(a, b, c) <= 1e-9) ok = false;
      }
      if (!ok) out.points.row(v) = old.transpose();
    }
  }
  for (const auto& t : kept) {
    const Vec2 a = out.points.row(t[0]).transpose(), b = out.points.row(t[1]).transpose(),
               c = out.points.row(t[2]).transpose();
    if (orient(a, b, c) <= 0) fail("has a folded triangle");
  }
  return out;
}

}  // namespace sartor::modeling
