#include "modeling/garment/triangulate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {

double orient(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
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

}  // namespace

Faces bowyer_watson(const Points2& points) {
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
    if (t.alive && t.v[0] < n && t.v[1] < n && t.v[2] < n) out.push_back(t.v);
  Faces f(out.size(), 3);
  for (std::size_t k = 0; k < out.size(); ++k) f.row(k) << out[k][0], out[k][1], out[k][2];
  return f;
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
                                     const TriangulateOptions& opts) {
  const int nb = int(boundary.rows()), ni = int(interior.rows());
  auto fail = [&](const std::string& what) {
    throw SolverError("garment piece " + piece + ": triangulation " + what);
  };
  if (nb < 3) fail("needs a boundary of at least 3 points");
  PieceTriangulation out;
  out.points.resize(nb + ni, 2);
  out.points << boundary, interior;
  out.boundary_count = nb;
  const Faces all = bowyer_watson(out.points);
  std::vector<std::array<int, 3>> kept;
  for (int f = 0; f < all.rows(); ++f) {
    const Vec2 c =
        (out.points.row(all(f, 0)) + out.points.row(all(f, 1)) + out.points.row(all(f, 2)))
            .transpose() /
        3;
    if (point_in_polygon(boundary, c))
      kept.push_back({all(f, 0), all(f, 1), all(f, 2)});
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
           " (boundary too coarse for the interior points)");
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
