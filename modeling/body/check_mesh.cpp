#include "modeling/body/check_mesh.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

// ---- topology ------------------------------------------------------------------

struct EdgeUse {
  std::uint64_t key;  // (min vertex << 32) | max vertex
  int face;
  bool forward;  // the face runs min -> max along this edge
};

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::uint32_t> parent_;
};

// ---- triangle-triangle intersection -----------------------------------------------
// Closed triangles intersect when an edge of one meets the other (two
// non-coplanar triangles meet along a segment of the planes' common line whose
// end points lie on edges of the triangles), or, for coplanar ones, when edges
// cross or one holds a vertex of the other. Only signs of orientation
// determinants are used, as in Devillers & Guigue, "Faster triangle-triangle
// intersection tests" (INRIA RR-4488, 2002).
//
// The signs must be exact: faces of a cylinder strip are coplanar, and rounded
// determinants of nearly coplanar faces have random signs, which reports
// crossings that are not there. So positions are snapped to a grid of 2^-k mm
// (k chosen so every coordinate fits in 31 bits: 1e-6 mm for a body) and the
// determinants are evaluated exactly in 128-bit integers.

__extension__ typedef __int128 Int128;

struct IPoint {
  std::int64_t x, y, z;
};
using ITri = std::array<IPoint, 3>;

IPoint sub(const IPoint& a, const IPoint& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }

struct INormal {
  Int128 x, y, z;
};

// Differences of snapped points fit in 32 bits, so products fit in 64 and the
// triple products in about 99 bits.
INormal cross(const IPoint& u, const IPoint& v) {
  return {Int128(u.y) * v.z - Int128(u.z) * v.y, Int128(u.z) * v.x - Int128(u.x) * v.z,
          Int128(u.x) * v.y - Int128(u.y) * v.x};
}

int sign(Int128 x) { return (x > 0) - (x < 0); }

int dot_sign(const INormal& n, const IPoint& d) { return sign(n.x * d.x + n.y * d.y + n.z * d.z); }

/// Sign of the volume of tetrahedron abcd: (b - a) x (c - a) . (d - a).
int orient3d(const IPoint& a, const IPoint& b, const IPoint& c, const IPoint& d) {
  return dot_sign(cross(sub(b, a), sub(c, a)), sub(d, a));
}

struct IPoint2 {
  std::int64_t x, y;
};

int orient2d(const IPoint2& a, const IPoint2& b, const IPoint2& c) {
  return sign(Int128(b.x - a.x) * (c.y - a.y) - Int128(b.y - a.y) * (c.x - a.x));
}

bool on_segment_2d(const IPoint2& a, const IPoint2& b, const IPoint2& p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

bool segments_meet_2d(const IPoint2& a, const IPoint2& b, const IPoint2& c, const IPoint2& d) {
  const int o1 = orient2d(a, b, c), o2 = orient2d(a, b, d);
  const int o3 = orient2d(c, d, a), o4 = orient2d(c, d, b);
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  return (o1 == 0 && on_segment_2d(a, b, c)) || (o2 == 0 && on_segment_2d(a, b, d)) ||
         (o3 == 0 && on_segment_2d(c, d, a)) || (o4 == 0 && on_segment_2d(c, d, b));
}

bool point_in_triangle_2d(const IPoint2& p, const std::array<IPoint2, 3>& t) {
  const int s0 = orient2d(t[0], t[1], p), s1 = orient2d(t[1], t[2], p),
            s2 = orient2d(t[2], t[0], p);
  return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

// Drop the coordinate along which the plane's normal is largest; any axis
// with a nonzero normal component keeps the exact orientation signs.
int dropped_axis(const INormal& n) {
  auto abs128 = [](Int128 x) { return x < 0 ? -x : x; };
  const Int128 ax = abs128(n.x), ay = abs128(n.y), az = abs128(n.z);
  if (ax >= ay && ax >= az) return 0;
  return ay >= az ? 1 : 2;
}

IPoint2 project(const IPoint& p, int drop) {
  if (drop == 0) return {p.y, p.z};
  if (drop == 1) return {p.z, p.x};
  return {p.x, p.y};
}

bool segment_meets_triangle_in_plane(const IPoint& p, const IPoint& q, const ITri& t,
                                     const INormal& n) {
  const int drop = dropped_axis(n);
  const std::array<IPoint2, 3> t2 = {project(t[0], drop), project(t[1], drop), project(t[2], drop)};
  const IPoint2 p2 = project(p, drop), q2 = project(q, drop);
  if (point_in_triangle_2d(p2, t2) || point_in_triangle_2d(q2, t2)) return true;
  for (int k = 0; k < 3; ++k)
    if (segments_meet_2d(p2, q2, t2[k], t2[(k + 1) % 3])) return true;
  return false;
}

// Segment pq against triangle t; sp, sq are the sides of p and q of t's plane.
bool segment_meets_triangle(const IPoint& p, const IPoint& q, int sp, int sq, const ITri& t,
                            const INormal& n) {
  if (sp * sq > 0) return false;
  if (sp == 0 && sq == 0) return segment_meets_triangle_in_plane(p, q, t, n);
  // The segment reaches the plane; its line crosses the triangle when it passes
  // all three edges on the same side.
  const int s0 = orient3d(p, q, t[0], t[1]);
  const int s1 = orient3d(p, q, t[1], t[2]);
  const int s2 = orient3d(p, q, t[2], t[0]);
  return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

bool coplanar_triangles_meet(const ITri& a, const ITri& b, const INormal& n) {
  const int drop = dropped_axis(n);
  const std::array<IPoint2, 3> a2 = {project(a[0], drop), project(a[1], drop), project(a[2], drop)};
  const std::array<IPoint2, 3> b2 = {project(b[0], drop), project(b[1], drop), project(b[2], drop)};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segments_meet_2d(a2[i], a2[(i + 1) % 3], b2[j], b2[(j + 1) % 3])) return true;
  return point_in_triangle_2d(a2[0], b2) || point_in_triangle_2d(b2[0], a2);
}

/// Do two non-degenerate closed triangles intersect (touching counts)?
bool triangles_meet(const ITri& a, const ITri& b, const INormal& na, const INormal& nb) {
  // Each triangle's vertices against the other's plane; all on one side: apart.
  std::array<int, 3> sa, sb;
  for (int k = 0; k < 3; ++k) {
    sa[k] = dot_sign(nb, sub(a[k], b[0]));
    sb[k] = dot_sign(na, sub(b[k], a[0]));
  }
  auto one_side = [](const std::array<int, 3>& s) { return s[0] * s[1] > 0 && s[0] * s[2] > 0; };
  if (one_side(sa) || one_side(sb)) return false;
  if (sa[0] == 0 && sa[1] == 0 && sa[2] == 0) return coplanar_triangles_meet(a, b, nb);
  for (int k = 0; k < 3; ++k) {
    const int l = (k + 1) % 3;
    if (segment_meets_triangle(a[k], a[l], sa[k], sa[l], b, nb)) return true;
    if (segment_meets_triangle(b[k], b[l], sb[k], sb[l], a, na)) return true;
  }
  return false;
}

// ---- broad phase: a uniform grid of face boxes --------------------------------------

int count_self_intersections(const Points& v, const Faces& f, int max_pairs,
                             std::vector<std::pair<int, int>>& pairs) {
  const auto nf = static_cast<std::size_t>(f.rows());
  const auto nv = static_cast<std::size_t>(v.rows());

  // Snap to the grid: centre on the bounding box, scale by a power of two.
  const Vec3 vlo = v.colwise().minCoeff().transpose(), vhi = v.colwise().maxCoeff().transpose();
  const Vec3 mid = 0.5 * (vlo + vhi);
  const double half = std::max(0.5 * (vhi - vlo).maxCoeff(), 1e-300);
  const double scale = std::ldexp(1.0, static_cast<int>(std::floor(std::log2(0x1p30 / half))));
  std::vector<IPoint> q(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    q[i] = {std::llround((v(e, 0) - mid.x()) * scale), std::llround((v(e, 1) - mid.y()) * scale),
            std::llround((v(e, 2) - mid.z()) * scale)};
  }

  // Boxes in snapped units (exact in doubles), so the grid never drops a pair
  // the exact test would find.
  std::vector<Vec3> lo(nf), hi(nf);
  std::vector<INormal> normal(nf);
  std::vector<char> usable(nf);
  Vec3 glo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 ghi = -glo;
  double mean_extent = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const IPoint& a = q[static_cast<std::size_t>(f(e, 0))];
    const IPoint& b = q[static_cast<std::size_t>(f(e, 1))];
    const IPoint& c = q[static_cast<std::size_t>(f(e, 2))];
    lo[i] = Vec3(static_cast<double>(std::min({a.x, b.x, c.x})),
                 static_cast<double>(std::min({a.y, b.y, c.y})),
                 static_cast<double>(std::min({a.z, b.z, c.z})));
    hi[i] = Vec3(static_cast<double>(std::max({a.x, b.x, c.x})),
                 static_cast<double>(std::max({a.y, b.y, c.y})),
                 static_cast<double>(std::max({a.z, b.z, c.z})));
    normal[i] = cross(sub(b, a), sub(c, a));
    // Faces with no area (after snapping) have no plane; leave them out.
    usable[i] = normal[i].x != 0 || normal[i].y != 0 || normal[i].z != 0;
    glo = glo.cwiseMin(lo[i]);
    ghi = ghi.cwiseMax(hi[i]);
    mean_extent += (hi[i] - lo[i]).maxCoeff();
  }
  mean_extent /= static_cast<double>(nf);
  const Vec3 extent = (ghi - glo).cwiseMax(1.0);

  // Cells about the size of a face, at most ~4 per face.
  double h = std::max({mean_extent, extent.maxCoeff() * 1e-6, 1.0});
  std::array<long, 3> dims{};
  for (;;) {
    double cells = 1;
    for (int k = 0; k < 3; ++k) {
      dims[k] = std::max(1L, static_cast<long>(std::ceil(extent[k] / h)));
      cells *= static_cast<double>(dims[k]);
    }
    if (cells <= 4.0 * static_cast<double>(nf) + 64) break;
    h *= 1.25;
  }
  auto cell_of = [&](const Vec3& p, int k) {
    return std::clamp(static_cast<long>((p[k] - glo[k]) / h), 0L, dims[k] - 1);
  };
  auto cell_id = [&](long x, long y, long z) {
    return static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
  };

  // Faces per cell in compressed rows (count, prefix sum, fill).
  const auto ncells = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
  std::vector<std::uint32_t> start(ncells + 1, 0);
  auto for_cells = [&](std::size_t i, auto&& fn) {
    const long x0 = cell_of(lo[i], 0), x1 = cell_of(hi[i], 0);
    const long y0 = cell_of(lo[i], 1), y1 = cell_of(hi[i], 1);
    const long z0 = cell_of(lo[i], 2), z1 = cell_of(hi[i], 2);
    for (long z = z0; z <= z1; ++z)
      for (long y = y0; y <= y1; ++y)
        for (long x = x0; x <= x1; ++x) fn(cell_id(x, y, z));
  };
  for (std::size_t i = 0; i < nf; ++i)
    if (usable[i]) for_cells(i, [&](std::size_t c) { ++start[c + 1]; });
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  std::vector<std::uint32_t> members(start.back());
  for (std::size_t i = 0; i < nf; ++i)
    if (usable[i])
      for_cells(i, [&](std::size_t c) { members[fill[c]++] = static_cast<std::uint32_t>(i); });

  int count = 0;
  for (long z = 0; z < dims[2]; ++z)
    for (long y = 0; y < dims[1]; ++y)
      for (long x = 0; x < dims[0]; ++x) {
        const std::size_t c = cell_id(x, y, z);
        for (std::uint32_t p = start[c]; p < start[c + 1]; ++p) {
          const std::uint32_t i = members[p];
          for (std::uint32_t r = p + 1; r < start[c + 1]; ++r) {
            const std::uint32_t j = members[r];
            const Vec3 olo = lo[i].cwiseMax(lo[j]), ohi = hi[i].cwiseMin(hi[j]);
            if ((olo.array() > ohi.array()).any()) continue;
            // Test each pair once: in the cell that holds the low corner of the
            // overlap of the two boxes.
            if (cell_of(olo, 0) != x || cell_of(olo, 1) != y || cell_of(olo, 2) != z) continue;
            bool shares = false;
            for (int a = 0; a < 3; ++a)
              for (int b = 0; b < 3; ++b) shares |= f(i, a) == f(j, b);
            if (shares) continue;
            const ITri ti = {q[static_cast<std::size_t>(f(i, 0))],
                             q[static_cast<std::size_t>(f(i, 1))],
                             q[static_cast<std::size_t>(f(i, 2))]};
            const ITri tj = {q[static_cast<std::size_t>(f(j, 0))],
                             q[static_cast<std::size_t>(f(j, 1))],
                             q[static_cast<std::size_t>(f(j, 2))]};
            if (!triangles_meet(ti, tj, normal[i], normal[j])) continue;
            if (count < max_pairs) pairs.emplace_back(int(std::min(i, j)), int(std::max(i, j)));
            ++count;
          }
        }
      }
  return count;
}

}  // namespace

std::string MeshCheck::brief_report() const {
  std::string si = checked_self_intersections
                       ? fmt::format("{} self-intersecting face pairs", self_intersections)
                       : std::string("self-intersections not searched");
  return fmt::format(
      "{}, {}, {}; V-E+F = {}; {} boundary, {} non-manifold edges, {} non-manifold vertices; "
      "{}; volume {:.6g} mm^3, area {:.6g} mm^2",
      is_closed ? "closed" : "open", is_manifold ? "manifold" : "non-manifold",
      is_consistently_oriented ? "consistently oriented" : "inconsistently oriented",
      euler_characteristic, boundary_edges, nonmanifold_edges, nonmanifold_vertices, si, volume_mm3,
      area_mm2);
}

MeshCheck check_mesh(const TriMesh& mesh, const CheckMeshOptions& opts) {
  const Points& v = mesh.vertices;
  const Faces& f = mesh.faces;
  const auto nf = static_cast<std::size_t>(f.rows());
  if (nf > 0 && (f.minCoeff() < 0 || f.maxCoeff() >= v.rows()))
    throw InvalidInputError(
        fmt::format("check_mesh: a face refers to a vertex outside 0..{}", v.rows() - 1));
  if (nf >= (1u << 30)) throw InvalidInputError("check_mesh: more than 2^30 faces");
  MeshCheck out;

  // Every face edge once, sorted so the uses of an undirected edge sit together.
  std::vector<EdgeUse> uses;
  uses.reserve(3 * nf);
  int degenerate_faces = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const int a = f(i, 0), b = f(i, 1), c = f(i, 2);
    if (a == b || b == c || c == a) ++degenerate_faces;
    const std::array<std::array<int, 2>, 3> e = {{{a, b}, {b, c}, {c, a}}};
    for (const auto& [p, q] : e) {
      if (p == q) continue;
      const auto lo = static_cast<std::uint64_t>(std::min(p, q));
      const auto hi = static_cast<std::uint64_t>(std::max(p, q));
      uses.push_back({(lo << 32) | hi, static_cast<int>(i), p < q});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });

  // Corners (3 per face) around one vertex join when their faces share an edge at
  // that vertex; a vertex is manifold when its corners form one fan.
  UnionFind fans(3 * nf);
  auto corner = [&](int face, int vertex) {
    for (int k = 0; k < 3; ++k)
      if (f(face, k) == vertex) return static_cast<std::uint32_t>(3 * face + k);
    SARTOR_ASSERT(false, "edge vertex not in its face");
    return 0u;
  };
  int edges = 0;
  bool opposed = true;
  for (std::size_t s = 0; s < uses.size();) {
    std::size_t e = s;
    while (e < uses.size() && uses[e].key == uses[s].key) ++e;
    ++edges;
    const std::size_t n = e - s;
    if (n == 1) ++out.boundary_edges;
    if (n >= 3) ++out.nonmanifold_edges;
    if (n == 2) {
      if (uses[s].forward == uses[s + 1].forward) opposed = false;
      const int a = static_cast<int>(uses[s].key >> 32);
      const int b = static_cast<int>(uses[s].key & 0xffffffffu);
      fans.unite(corner(uses[s].face, a), corner(uses[s + 1].face, a));
      fans.unite(corner(uses[s].face, b), corner(uses[s + 1].face, b));
    }
    s = e;
  }

  std::vector<std::int64_t> fan_of(static_cast<std::size_t>(v.rows()), -1);
  std::vector<char> bad_vertex(static_cast<std::size_t>(v.rows()), 0);
  int referenced = 0;
  for (std::size_t i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k) {
      const auto vi = static_cast<std::size_t>(f(i, k));
      const std::uint32_t root = fans.find(static_cast<std::uint32_t>(3 * i + k));
      if (fan_of[vi] < 0) {
        fan_of[vi] = root;
        ++referenced;
      } else if (fan_of[vi] != root && !bad_vertex[vi]) {
        bad_vertex[vi] = 1;
        ++out.nonmanifold_vertices;
      }
    }

  out.euler_characteristic = referenced - edges + static_cast<int>(nf);
  out.is_closed = nf > 0 && out.boundary_edges == 0 && out.nonmanifold_edges == 0;
  out.is_manifold = nf > 0 && out.nonmanifold_edges == 0 && out.nonmanifold_vertices == 0 &&
                    degenerate_faces == 0;
  out.is_consistently_oriented = nf > 0 && opposed && out.nonmanifold_edges == 0;

  // Volume by the divergence theorem about the vertex centroid, which keeps the
  // terms small for a body far from the origin.
  Vec3 centre = Vec3::Zero();
  if (referenced > 0) {
    for (Eigen::Index i = 0; i < v.rows(); ++i)
      if (fan_of[static_cast<std::size_t>(i)] >= 0) centre += v.row(i).transpose();
    centre /= referenced;
  }
  double vol6 = 0, area2 = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const Vec3 a = v.row(f(i, 0)).transpose() - centre, b = v.row(f(i, 1)).transpose() - centre,
               c = v.row(f(i, 2)).transpose() - centre;
    vol6 += a.dot(b.cross(c));
    area2 += (b - a).cross(c - a).norm();
  }
  out.volume_mm3 = vol6 / 6;
  out.area_mm2 = area2 / 2;

  if (opts.find_self_intersections && nf > 1) {
    out.self_intersections =
        count_self_intersections(v, f, opts.max_reported_pairs, out.intersecting_pairs);
    out.checked_self_intersections = true;
  } else if (opts.find_self_intersections) {
    out.checked_self_intersections = true;
  }
  return out;
}

double winding_number(const TriMesh& mesh, const Vec3& p) {
  double w = 0;
  for (int f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)).transpose() - p,
               b = mesh.vertices.row(mesh.faces(f, 1)).transpose() - p,
               c = mesh.vertices.row(mesh.faces(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    w += 2 * std::atan2(a.dot(b.cross(c)),
                        la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb);
  }
  return w / (4 * std::numbers::pi);
}

}  // namespace sartor::modeling
