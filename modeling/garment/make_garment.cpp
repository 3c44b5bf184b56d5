#include "modeling/garment/make_garment.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <numbers>
#include <optional>
#include <set>
#include <thread>
#include <unordered_map>

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "modeling/garment/bspline.h"

namespace sartor::modeling {

GarmentType parse_garment_type(const std::string& name) {
  if (name == "bodice") return GarmentType::bodice;
  if (name == "skirt") return GarmentType::skirt;
  if (name == "dress") return GarmentType::dress;
  throw InvalidInputError("garment type '" + name + "': expected bodice, skirt or dress");
}

std::string to_string(GarmentType type) {
  switch (type) {
    case GarmentType::bodice:
      return "bodice";
    case GarmentType::skirt:
      return "skirt";
    case GarmentType::dress:
      return "dress";
  }
  return "?";
}

double mesh_slice_girth(const TriMesh& mesh, double z) {
  std::vector<Vec2> pts;
  const auto& V = mesh.vertices;
  for (int v = 0; v < V.rows(); ++v)
    if (std::abs(V(v, 2) - z) <= 1e-6) pts.emplace_back(V(v, 0), V(v, 1));
  for (int f = 0; f < mesh.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
      const double da = V(a, 2) - z, db = V(b, 2) - z;
      if (std::abs(da) <= 1e-6 || std::abs(db) <= 1e-6 || (da > 0) == (db > 0)) continue;
      const double s = da / (da - db);
      pts.emplace_back(V(a, 0) + s * (V(b, 0) - V(a, 0)), V(a, 1) + s * (V(b, 1) - V(a, 1)));
    }
  if (pts.size() < 3) return 0;
  Points2 p(pts.size(), 2);
  for (std::size_t i = 0; i < pts.size(); ++i) p.row(i) = pts[i].transpose();
  return hull_perimeter(p);
}

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kNormalSmoothing = 2;     // steps over the body normals the cloth's gap is laid along
constexpr int kArmTubeRings = 4;        // arm rings from the junction the armhole is cut round
constexpr double kArmholeMargin = 0.5;  // columns kept between the arm and the cut
constexpr double kArmholeMaxWiden = 1.5;  // of the template half width
constexpr double kArmholeMaxRise = 0.3;   // of the way from the acromion row to the neck

// ---------------------------------------------------------------------------
// The cloth surface: rings of the body's torso, each bridged by its convex hull
// and moved out by the uniform gap r = R / (2 pi) (Dong & Yuan), so its girth is
// C + R; resampled at N = 4Q columns, a quarter between each of the centre front,
// left side, centre back and right side.

// The offset of a convex polygon (CCW) by r: its edges moved out by r, joined by
// arcs (the Minkowski sum with a disk), sampled densely.
Points2 offset_convex(const Points2& hull, double r) {
  const int n = int(hull.rows());
  std::vector<Vec2> out;
  for (int i = 0; i < n; ++i) {
    const Vec2 prev = hull.row((i + n - 1) % n), cur = hull.row(i), next = hull.row((i + 1) % n);
    const Vec2 e0 = (cur - prev).normalized(), e1 = (next - cur).normalized();
    double a0 = std::atan2(-e0.x(), e0.y()), a1 = std::atan2(-e1.x(), e1.y());  // outward normals
    if (a1 < a0) a1 += 2 * kPi;
    const int steps = std::max(1, int(std::ceil((a1 - a0) / (2.0 * kPi / 180))));
    for (int k = 0; k <= steps; ++k) {
      const double a = a0 + (a1 - a0) * k / steps;
      out.push_back(cur + r * Vec2(std::cos(a), std::sin(a)));
    }
  }
  Points2 p(out.size(), 2);
  for (std::size_t i = 0; i < out.size(); ++i) p.row(i) = out[i].transpose();
  return p;
}

// Arc-length position on a closed polygon where the ray from the origin at
// angle a leaves it.
double ray_arc_position(const Points2& poly, const std::vector<double>& cum, double a) {
  const Vec2 d(std::cos(a), std::sin(a));
  const int n = int(poly.rows());
  double best_t = -1, pos = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2 p = poly.row(i), q = poly.row((i + 1) % n);
    const Vec2 e = q - p;
    const double den = d.x() * (-e.y()) - d.y() * (-e.x());
    if (std::abs(den) < 1e-15) continue;
    // Solve t d = p + s e.
    const double t = (p.x() * (-e.y()) - p.y() * (-e.x())) / den;
    const double s = (d.x() * p.y() - d.y() * p.x()) / den;
    if (s < -1e-12 || s > 1 + 1e-12 || t <= 0) continue;
    if (t > best_t) best_t = t, pos = cum[i] + std::clamp(s, 0.0, 1.0) * e.norm();
  }
  SARTOR_ASSERT(best_t > 0, "garment ring does not surround its centre");
  return pos;
}

// Q points per quarter on the closed polygon, equal in arc length between the
// anchors at angles 0, pi/2, pi, 3pi/2.
Points2 resample_quarters(const Points2& poly, int Q) {
  const int n = int(poly.rows());
  std::vector<double> cum(n + 1, 0);
  for (int i = 0; i < n; ++i) cum[i + 1] = cum[i] + (poly.row((i + 1) % n) - poly.row(i)).norm();
  const double L = cum[n];
  double anchor[5];
  for (int q = 0; q < 4; ++q) anchor[q] = ray_arc_position(poly, cum, q * kPi / 2);
  for (int q = 1; q < 4; ++q)
    while (anchor[q] < anchor[q - 1]) anchor[q] += L;
  anchor[4] = anchor[0] + L;
  Points2 out(4 * Q, 2);
  int seg = 0;
  for (int q = 0; q < 4; ++q)
    for (int i = 0; i < Q; ++i) {
      double s = anchor[q] + (anchor[q + 1] - anchor[q]) * i / Q;
      s = std::fmod(s, L);
      if (s < 0) s += L;
      seg = int(std::upper_bound(cum.begin(), cum.end(), s) - cum.begin()) - 1;
      seg = std::clamp(seg, 0, n - 1);
      const double f = (s - cum[seg]) / std::max(cum[seg + 1] - cum[seg], 1e-12);
      out.row(q * Q + i) = (1 - f) * poly.row(seg) + f * poly.row((seg + 1) % n);
    }
  return out;
}

// The garment ring of a body section (#S by 2 about its centre) for girth ease R:
// 4Q columns whose polygon's perimeter is hull + R (the gap is tuned a little
// above R / (2 pi) so the chords of the columns do not lose length).
Points2 garment_ring(const Points2& body, double R, int Q, double* gap) {
  const Points2 hull = convex_hull(body);
  const double target = polygon_perimeter(hull) + R;
  double r = R / (2 * kPi);
  Points2 ring;
  for (int it = 0; it < 6; ++it) {
    ring = resample_quarters(offset_convex(hull, r), Q);
    const double err = target - polygon_perimeter(ring);
    if (std::abs(err) < 1e-4) break;
    r += err / (2 * kPi);
  }
  if (gap) *gap = r;
  return ring;
}

// The arm near the shoulder as a closed mesh: its rings from the junction (the
// body's armhole on the torso) to ring `rings`, each end closed by a fan to its
// centre.
TriMesh arm_tube(const std::vector<Points>& arm, int rings) {
  rings = std::min(rings, int(arm.size()) - 1);
  const int m = int(arm[0].rows());
  TriMesh t;
  t.vertices.resize((rings + 1) * m + 2, 3);
  for (int r = 0; r <= rings; ++r) t.vertices.middleRows(r * m, m) = arm[r];
  const int c0 = (rings + 1) * m, c1 = c0 + 1;
  t.vertices.row(c0) = arm[0].colwise().mean();
  t.vertices.row(c1) = arm[rings].colwise().mean();
  std::vector<std::array<int, 3>> f;
  for (int r = 0; r < rings; ++r)
    for (int i = 0; i < m; ++i) {
      const int a = r * m + i, b = r * m + (i + 1) % m, c = a + m, d = b + m;
      f.push_back({a, b, d}), f.push_back({a, d, c});
    }
  for (int i = 0; i < m; ++i) f.push_back({i, (i + 1) % m, c0});
  for (int i = 0; i < m; ++i) f.push_back({rings * m + i, rings * m + (i + 1) % m, c1});
  t.faces.resize(int(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i) t.faces.row(i) << f[i][0], f[i][1], f[i][2];
  return t;
}

struct Row {
  double t = 0;  // torso ring coordinate (ring + fraction); < 0 below the crotch
  double z = 0;  // height of a horizontal row, mm
  bool horizontal = true;
  bool locked = false;  // a measurement level: its points are fixed
};

struct Surface {
  int Q = 0, N = 0;
  double cs = 0;  // U per column, mm
  std::vector<Row> rows;
  std::vector<std::vector<Vec3>> grid;  // [row][column]
  std::vector<double> V;                // parameter height of each row, mm
  std::vector<double> ease;             // girth ease at each row

  Vec3 at(double U, double Vq) const {
    double s = U / cs;
    s = std::fmod(s, double(N));
    if (s < 0) s += N;
    int j0 = int(std::floor(s));
    double fs = s - j0;
    if (j0 >= N) j0 -= N;
    const int j1 = (j0 + 1) % N;
    int k = int(std::upper_bound(V.begin(), V.end(), Vq) - V.begin()) - 1;
    k = std::clamp(k, 0, int(V.size()) - 2);
    const double fk = std::clamp((Vq - V[k]) / (V[k + 1] - V[k]), 0.0, 1.0);
    const Vec3 a = (1 - fs) * grid[k][j0] + fs * grid[k][j1];
    const Vec3 b = (1 - fs) * grid[k + 1][j0] + fs * grid[k + 1][j1];
    if (fk == 0) return a;
    if (fk == 1) return b;
    return (1 - fk) * a + fk * b;
  }
  int row_of_t(double t) const {
    int best = 0;
    for (int k = 0; k < int(rows.size()); ++k)
      if (std::abs(rows[k].t - t) < std::abs(rows[best].t - t)) best = k;
    return best;
  }
};

double mean_z(const Points& p) { return p.col(2).mean(); }

// t of a horizontal level, as torso_slice finds it.
double t_of_z(const BodyRings& R, double z) {
  const auto& torso = R.points[0];
  const int n = int(torso.size()) - 1;
  int r = 0;
  while (r + 1 < n && mean_z(torso[r + 1]) < z) ++r;
  const double z0 = mean_z(torso[r]), z1 = mean_z(torso[r + 1]);
  return r + std::clamp((z - z0) / std::max(z1 - z0, 1e-9), 0.0, 1.0);
}

struct Levels {
  double bust, waist, hip, crotch, hem;
  double t_bust, t_waist, t_hip, t_armpit, t_across, t_acromion, t_top;
};

// A row at a level takes that level's ease although its height, the mean of
// its ring's points, can come out a rounding error under it: where the bust
// and waist levels meet (seed 139's fifth woman, whose bust band's largest
// girth lies at its foot, on her belly, where her waist band's smallest lies
// too), her one row there took the waist's 60 mm and the check the bust's 80.
double ease_at(const Ease& e, const Levels& L, double z) {
  constexpr double kTol = 1e-6;  // mm
  if (z >= L.bust - kTol) return e.bust;
  if (z >= L.waist - kTol)
    return e.waist + (e.bust - e.waist) * std::max(z - L.waist, 0.0) / (L.bust - L.waist);
  if (z >= L.hip - kTol)
    return e.hip + (e.waist - e.hip) * std::max(z - L.hip, 0.0) / (L.waist - L.hip);
  return e.hip;
}

// Parameter plane: U along the columns at their mean spacing, V the mean
// distance between rows, so the plane is close to the cloth's lengths.
void parameterize(Surface& S) {
  double spacing = 0;
  for (const auto& g : S.grid)
    for (int j = 0; j < S.N; ++j) spacing += (g[(j + 1) % S.N] - g[j]).norm();
  S.cs = spacing / (double(S.grid.size()) * S.N);
  S.V.assign(S.rows.size(), 0);
  for (std::size_t k = 1; k < S.rows.size(); ++k) {
    double d = 0;
    for (int j = 0; j < S.N; ++j) d += (S.grid[k][j] - S.grid[k - 1][j]).norm();
    S.V[k] = S.V[k - 1] + d / S.N;
  }
}

// Column j's heights from row kb up made to rise by at least kMinRise a row,
// as close to the old ones as can be (see build_surface); row kb stays.
void lift_column(std::vector<std::vector<Vec3>>& grid, int kb, int j) {
  constexpr double kMinRise = 0.5;  // mm
  const int n = int(grid.size());
  bool folded = false;
  for (int k = kb + 1; k < n; ++k)
    folded = folded || grid[k][j].z() < grid[k - 1][j].z() + kMinRise;
  if (!folded) return;
  // Pool adjacent violators; the first block (the bust row) weighs as if fixed.
  struct Block {
    double sum, weight;
    int count;
  };
  std::vector<Block> blocks;
  for (int k = kb; k < n; ++k) {
    const double w = k == kb ? 1e12 : 1.0;
    blocks.push_back({w * grid[k][j].z(), w, 1});
    while (blocks.size() >= 2) {
      const Block& b = blocks.back();
      const Block& a = blocks[blocks.size() - 2];
      if (a.sum / a.weight < b.sum / b.weight) break;
      const Block merged{a.sum + b.sum, a.weight + b.weight, a.count + b.count};
      blocks.pop_back(), blocks.back() = merged;
    }
  }
  std::vector<double> z;
  for (const Block& b : blocks) z.insert(z.end(), b.count, b.sum / b.weight);
  // Level runs spread to the next row that rises above the run's start.
  for (int i = 1; i < int(z.size());) {
    if (z[i] >= z[i - 1] + kMinRise) {
      ++i;
      continue;
    }
    int e = i;
    while (e < int(z.size()) && z[e] < z[i - 1] + (e - i + 1) * kMinRise) ++e;
    const double lo = z[i - 1];
    const double hi = e < int(z.size()) ? z[e] : lo + (e - i + 1) * kMinRise;
    for (int m = i; m < e; ++m) z[m] = lo + (hi - lo) * (m - i + 1) / (e - i + 1);
    i = e;
  }
  for (int k = kb + 1; k < n; ++k) grid[k][j].z() = z[k - kb];
}

Surface build_surface(const BodyRings& R, const BodyTemplate& T, const Levels& L,
                      const GarmentOptions& opts) {
  const auto& torso = R.points[0];
  const int top = int(torso.size()) - 1;
  const double h = opts.grid_spacing_mm;
  Surface S;
  // Columns: about h apart on the largest torso ring of the garment.
  double max_girth = 0;
  for (int r = 0; r <= top; ++r)
    max_girth = std::max(max_girth, hull_perimeter(Points2(torso[r].leftCols(2))));
  S.Q = std::max(6, int(std::lround((max_girth + opts.ease.bust) / (4 * h))));
  S.N = 4 * S.Q;

  // Rows: each ring interval split to about h, the measurement levels inserted
  // exactly, rows too close to them dropped (a hem row needs room for its edges).
  std::vector<Row> rows;
  std::vector<int> splits(top, 1);
  for (int r = 0; r < top; ++r) {
    double d = 0;
    for (int j = 0; j < torso[r].rows(); ++j)
      d = std::max(d, (torso[r + 1].row(j) - torso[r].row(j)).norm());
    splits[r] = std::max(1, int(std::ceil(d / h)));
    for (int i = 0; i < splits[r]; ++i) rows.push_back({r + double(i) / splits[r]});
  }
  rows.push_back({double(top)});
  // Rings the feature curves are tied to stay.
  const std::vector<double> kept{L.t_armpit, L.t_across, L.t_acromion, double(top)};
  for (double tl : {L.t_bust, L.t_waist, L.t_hip}) {
    const double step_t = 1.0 / splits[std::clamp(int(std::floor(tl)), 0, top - 1)];
    std::erase_if(rows, [&](const Row& row) {
      if (row.locked) return false;  // an earlier level's row stays
      for (double k : kept)
        if (std::abs(row.t - k) < 1e-9) return false;
      return std::abs(row.t - tl) < 0.6 * step_t;
    });
    rows.push_back({tl, 0, true, true});
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.t < b.t; });
  // Rows tied to the measurement levels must not be dropped again; merge duplicates.
  std::vector<Row> uniq;
  for (const Row& row : rows) {
    if (!uniq.empty() && std::abs(uniq.back().t - row.t) < 1e-9) {
      uniq.back().locked = uniq.back().locked || row.locked;
      continue;
    }
    uniq.push_back(row);
  }
  rows = uniq;
  // Below the bust the rows are horizontal slices, so they must rise with t.
  // The torso's lowest rings can fold (seed 71's first man: the crotch ring's
  // mean height is 25 mm over the next ring's and 8 mm over his hip level), and
  // rows following them would cross the hip row: the skirt's slice at the hip
  // cut three rows (2.4 mm over body + ease) and its pieces folded (17% strain).
  // Between two measurement rows, a row stays only where it lies between them
  // and over the row kept before it; under the lowest, only where it lies under
  // the row kept above it.
  // Mean height of the torso between its rings (rows' t >= 0).
  auto ring_z = [&](double t) {
    const int r = std::min(int(std::floor(t)), top - 1);
    const double f = t - r;
    return (1 - f) * mean_z(torso[r]) + f * mean_z(torso[r + 1]);
  };
  {
    constexpr double kMinRise = 0.5;  // mm
    std::vector<char> keep(rows.size(), 1);
    std::vector<int> locked;  // the measurement rows up to the bust
    for (int k = 0; k < int(rows.size()) && rows[k].t < L.t_bust + 1e-9; ++k)
      if (rows[k].locked) locked.push_back(k);
    for (std::size_t i = 0; i + 1 < locked.size(); ++i) {
      const double z_hi = ring_z(rows[locked[i + 1]].t);
      double last = ring_z(rows[locked[i]].t);
      for (int m = locked[i] + 1; m < locked[i + 1]; ++m) {
        const double z = ring_z(rows[m].t);
        if (z > last + kMinRise && z < z_hi - kMinRise)
          last = z;
        else
          keep[m] = 0;
      }
    }
    if (!locked.empty()) {
      double last = ring_z(rows[locked[0]].t);
      for (int m = locked[0] - 1; m >= 0; --m) {
        const double z = ring_z(rows[m].t);
        if (z < last - kMinRise)
          last = z;
        else
          keep[m] = 0;
      }
    }
    std::vector<Row> kept_rows;
    for (std::size_t k = 0; k < rows.size(); ++k)
      if (keep[k]) kept_rows.push_back(rows[k]);
    rows = std::move(kept_rows);
  }
  // Below the crotch (a skirt's hem): straight rows under the hip, from the
  // lowest row kept.
  const double z0 = std::min(mean_z(torso[0]), ring_z(rows.front().t));
  if (L.hem < z0 - 1) {
    const int n = std::max(1, int(std::ceil((z0 - L.hem) / h)));
    std::vector<Row> below;
    for (int i = n; i >= 1; --i) below.push_back({-double(i) / n, z0 - (z0 - L.hem) * i / n});
    rows.insert(rows.begin(), below.begin(), below.end());
  }

  const Points2 hip_slice = torso_slice(R, L.hip);
  const Vec2 hip_centre = hip_slice.colwise().mean().transpose();
  // Above the armpit the rows are tilted rings, and a gap in a ring's own plane
  // is not a gap from the body where the surface leans towards that plane: on
  // the upper chest the surface falls back towards the neck, the top rings rise
  // 36-79 mm from front to back, and the in-plane offset of their front points
  // runs forwards and down, into the chest (seed 3's first woman: every front
  // point from the across level to the neckline 3-8 mm inside the body). There
  // the gap is laid along the body's normal instead, from the cloth point's foot
  // on the ring's hull. The normals are the body mesh's (as build_mesh makes it,
  // so where the rings fold they are the untangled surface's): the hull rows'
  // own normals turn over where the rings fold (seed 43's third woman), and
  // cloth laid along them went 12 mm into her back.
  const bool any_tilted = std::any_of(rows.begin(), rows.end(),
                                      [&](const Row& row) { return row.t > L.t_armpit + 1e-9; });
  Points vertex_normal;
  if (any_tilted) {
    const TriMesh mesh = assemble_mesh(R, T);
    vertex_normal = Points::Zero(mesh.vertices.rows(), 3);
    for (int f = 0; f < mesh.faces.rows(); ++f) {
      const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)).transpose(),
                 b = mesh.vertices.row(mesh.faces(f, 1)).transpose(),
                 c = mesh.vertices.row(mesh.faces(f, 2)).transpose();
      const Vec3 n = (b - a).cross(c - a);  // area-weighted
      for (int e = 0; e < 3; ++e) vertex_normal.row(mesh.faces(f, e)) += n.transpose();
    }
  }
  // Tilted rows: [row][column].
  std::vector<std::vector<Vec3>> foot(rows.size()), normal(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    Row& row = rows[k];
    Vec3 c, ref(1, 0, 0), side(0, 1, 0);
    Points2 body;
    if (row.t < 0) {
      c = Vec3(hip_centre.x(), hip_centre.y(), row.z);
      body = hip_slice.rowwise() - hip_centre.transpose();
    } else {
      const int r = std::min(int(std::floor(row.t)), top - 1);
      const double f = row.t - r;
      const Points P = (1 - f) * torso[r] + f * torso[r + 1];
      c = P.colwise().mean().transpose();
      row.horizontal = row.t <= L.t_armpit + 1e-9;
      if (row.horizontal) {
        row.z = c.z();
        body = P.leftCols(2).rowwise() - c.head<2>().transpose();
        if (row.z < L.hip - 1e-9) {
          // Below the hip a skirt hangs straight: the hull of this slice and the hip's.
          Points2 both(body.rows() + hip_slice.rows(), 2);
          both << body, (hip_slice.rowwise() - c.head<2>().transpose());
          body = both;
        }
      } else {
        const Section fr = interpolate_sections(R.frames[0][r], R.frames[0][r + 1], f);
        ref = fr.reference, side = fr.side();
        body.resize(P.rows(), 2);
        for (int j = 0; j < P.rows(); ++j) {
          const Vec3 d = P.row(j).transpose() - c;
          body(j, 0) = d.dot(ref), body(j, 1) = d.dot(side);
        }
        row.z = c.z();
      }
    }
    const double e = ease_at(opts.ease, L, row.z);
    const Points2 ring = garment_ring(body, e, S.Q, nullptr);
    std::vector<Vec3> g(S.N);
    for (int j = 0; j < S.N; ++j) g[j] = c + ring(j, 0) * ref + ring(j, 1) * side;
    if (row.horizontal)
      for (auto& p : g) p.z() = row.z;
    if (!row.horizontal) {
      // Each cloth point's foot: its nearest point on the hull, and there the
      // body's normal, from the ring sample nearest the foot (none inside the
      // armholes, where the arm covers the ring).
      const Points2 hull = convex_hull(body);
      const int r = std::min(int(std::floor(row.t)), top - 1);
      const double f = row.t - r;
      foot[k].resize(S.N), normal[k].assign(S.N, Vec3::Zero());
      for (int j = 0; j < S.N; ++j) {
        const Vec2 q = ring.row(j).transpose();
        Vec2 best = hull.row(0).transpose();
        for (int i = 0; i < hull.rows(); ++i) {
          const Vec2 a = hull.row(i).transpose(), b = hull.row((i + 1) % hull.rows()).transpose();
          const Vec2 x = a + std::clamp((q - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-18),
                                        0.0, 1.0) *
                                 (b - a);
          if ((x - q).squaredNorm() < (best - q).squaredNorm()) best = x;
        }
        foot[k][j] = c + best.x() * ref + best.y() * side;
        Eigen::Index sample = 0;
        (body.rowwise() - best.transpose()).rowwise().squaredNorm().minCoeff(&sample);
        const int va = T.parts()[0].rings[r].vertices[sample],
                  vb = T.parts()[0].rings[r + 1].vertices[sample];
        if (va < 0 || vb < 0) continue;
        const Vec3 n = (1 - f) * vertex_normal.row(va).normalized().transpose() +
                       f * vertex_normal.row(vb).normalized().transpose();
        if (n.norm() > 1e-9) normal[k][j] = n.normalized();
      }
    }
    S.grid.push_back(std::move(g));
    S.ease.push_back(e);
  }
  S.rows = rows;
  {
    // The normals smoothed over their neighbours (kNormalSmoothing steps), so
    // the gap does not turn with every ring sample and the columns' kinks, and
    // the armholes' columns take their neighbours'. The direction moves from the
    // ring's plane to the normal between the armpit and the across level, where
    // the rows turn from horizontal to tilted.
    for (int it = 0; it < kNormalSmoothing; ++it) {
      auto next = normal;
      for (std::size_t k = 0; k < rows.size(); ++k)
        for (int j = 0; j < int(normal[k].size()); ++j) {
          Vec3 m = 2 * normal[k][j] + normal[k][(j + 1) % S.N] + normal[k][(j + S.N - 1) % S.N];
          if (k > 0 && !normal[k - 1].empty()) m += normal[k - 1][j];
          if (k + 1 < rows.size() && !normal[k + 1].empty()) m += normal[k + 1][j];
          if (m.norm() > 1e-9) next[k][j] = m.normalized();
        }
      normal = std::move(next);
    }
    // The mesh's faces turn outwards; should a template turn them in, the
    // normals would point where the in-plane gaps mostly do not.
    double agree = 0;
    for (std::size_t k = 0; k < rows.size(); ++k)
      for (int j = 0; j < int(normal[k].size()); ++j)
        agree += normal[k][j].dot(S.grid[k][j] - foot[k][j]);
    if (agree < 0)
      for (auto& row : normal)
        for (auto& n : row) n = -n;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const double w =
          std::clamp((rows[k].t - L.t_armpit) / std::max(L.t_across - L.t_armpit, 1e-9), 0.0, 1.0);
      for (int j = 0; j < int(normal[k].size()); ++j) {
        const Vec3 gap = S.grid[k][j] - foot[k][j];
        const double r = gap.norm();
        if (r < 1e-9 || normal[k][j].norm() < 0.5) continue;
        S.grid[k][j] = foot[k][j] + r * ((1 - w) * gap / r + w * normal[k][j]).normalized();
      }
    }
  }
  // Cloth bridges vertical hollows too (under the bust, the small of the back):
  // between the measurement levels each horizontal row moves out towards the
  // mean of the rows above and below, never in.
  for (int it = 0; it < 30; ++it)
    for (std::size_t k = 1; k + 1 < rows.size(); ++k) {
      if (rows[k].locked || !rows[k].horizontal || !rows[k - 1].horizontal ||
          !rows[k + 1].horizontal)
        continue;
      Vec2 c = Vec2::Zero();
      for (const auto& p : S.grid[k]) c += p.head<2>();
      c /= S.N;
      for (int j = 0; j < S.N; ++j) {
        const Vec2 m = 0.5 * (S.grid[k - 1][j].head<2>() + S.grid[k + 1][j].head<2>());
        if ((m - c).norm() > (S.grid[k][j].head<2>() - c).norm()) S.grid[k][j].head<2>() = m;
      }
    }
  // Cloth has no creases where the body's rings meet: umbrella steps along
  // each column spread the bends over neighbouring rows (measurement rows stay).
  for (int it = 0; it < opts.surface_smoothing; ++it) {
    auto next = S.grid;
    for (std::size_t k = 1; k + 1 < rows.size(); ++k) {
      if (rows[k].locked) continue;
      // Above the armpit the rows are tilted rings: they move in 3D, which
      // rounds the creases where the cloth turns over the shoulders to the neck.
      const bool tilted = !rows[k].horizontal;
      for (int j = 0; j < S.N; ++j) {
        const Vec3 m = 0.5 * (S.grid[k - 1][j] + S.grid[k + 1][j]);
        if (tilted)
          next[k][j] = 0.5 * (S.grid[k][j] + m);
        else
          next[k][j].head<2>() = 0.5 * (S.grid[k][j].head<2>() + m.head<2>());
      }
    }
    S.grid = std::move(next);
  }
  // Where the body's torso rings fold over one another (a man whose chest
  // height lies above his axilla height, as on 1.4% of ANSUR II men), rows above
  // the bust level sit at or under it. Cloth does not fold, so such a column's
  // heights above the bust row become the nearest rising sequence (isotonic
  // regression, pool-adjacent-violators, the bust row held), and rows left level
  // with their neighbours are spread evenly to the next that rises. On other
  // bodies every column already rises at least kMinRise a row; nothing moves.
  int kb = -1;
  for (int k = 0; k < int(rows.size()); ++k)
    if (rows[k].locked && std::abs(rows[k].t - L.t_bust) < 1e-9) kb = k;
  if (kb >= 0)
    for (int j = 0; j < S.N; ++j) lift_column(S.grid, kb, j);
  parameterize(S);
  return S;
}

// ---------------------------------------------------------------------------
// Pieces in the parameter plane.

struct Curve {
  std::string name;
  Points2 pts;  // in traversal order
};

Points2 reversed(const Points2& p) { return p.colwise().reverse(); }
Points2 mirrored(const Points2& p, double shift = 0) {
  Points2 m = p;
  m.col(0) = -m.col(0).array() + shift;
  return m;
}
Points2 shifted(const Points2& p, double du) {
  Points2 m = p;
  m.col(0).array() += du;
  return m;
}
Points2 pts2(std::initializer_list<Vec2> list) {
  Points2 p(list.size(), 2);
  int i = 0;
  for (const Vec2& v : list) p.row(i++) = v.transpose();
  return p;
}

// A boundary point's segments (a corner belongs to two).
using Tags = std::vector<std::string>;

struct PieceSpec {
  std::string name;
  std::vector<Curve> loop;  // counter-clockwise, each curve's last point is the next's first
  double centre_u = 0;      // grain column
  double u_lo = 0, u_hi = 0, v_lo = 0, v_hi = 0;
  struct DartSpec {
    std::string name;
    double u;       // column (or, along a row, the row's V)
    double v_edge;  // where it opens (along a row: U)
    double v_apex;
    bool along_row = false;
  };
  std::vector<std::vector<DartSpec>> darts;  // candidate groups (a pair, or one), in order of use
  bool mirrored = false;  // symmetric about centre_u: automatic darts come in mirrored pairs
};

// Two boundary segments to be sewn together.
struct SeamSpec {
  std::string piece_a, segment_a, piece_b, segment_b;
};

bool has_tag(const Tags& t, const std::string& s) {
  return std::find(t.begin(), t.end(), s) != t.end();
}

struct BuiltPiece {
  GarmentPiece piece;
  std::vector<Tags> tags;  // per vertex
};

// Boundary loop of a disk mesh from its faces (counter-clockwise), starting at `start`.
std::vector<int> boundary_loop(const Faces& F, int nv, int start) {
  std::set<std::pair<int, int>> half;
  for (int f = 0; f < F.rows(); ++f)
    for (int e = 0; e < 3; ++e) half.insert({F(f, e), F(f, (e + 1) % 3)});
  std::vector<int> next(nv, -1);
  for (const auto& [a, b] : half)
    if (!half.count({b, a})) next[a] = b;
  std::vector<int> loop;
  if (next[start] < 0) return loop;
  int v = start;
  do {
    loop.push_back(v);
    v = next[v];
  } while (v != start && v >= 0 && int(loop.size()) <= nv);
  return loop;
}

void rebuild_segments(BuiltPiece& bp, const std::vector<std::string>& names) {
  GarmentPiece& P = bp.piece;
  P.segments.clear();
  const auto& loop = P.boundary;
  const int n = int(loop.size());
  for (const std::string& s : names) {
    BoundarySegment seg{s, {}, 0, 0};
    // Start after a vertex without the tag so runs come out whole.
    int start = 0;
    for (int i = 0; i < n; ++i)
      if (!has_tag(bp.tags[loop[i]], s)) {
        start = i;
        break;
      }
    for (int k = 0; k < n; ++k) {
      const int a = loop[(start + k) % n], b = loop[(start + k + 1) % n];
      if (has_tag(bp.tags[a], s) && has_tag(bp.tags[b], s)) {
        if (seg.vertices.empty() || seg.vertices.back() != a) seg.vertices.push_back(a);
        seg.vertices.push_back(b);
        seg.length_3d += (P.mesh.vertices.row(a) - P.mesh.vertices.row(b)).norm();
        if (P.flat.rows() == P.mesh.vertices.rows())
          seg.length_2d += (P.flat.row(a) - P.flat.row(b)).norm();
      }
    }
    P.segments.push_back(seg);
  }
}

class GarmentBuilder {
 public:
  GarmentBuilder(const FeatureModel& model, const GarmentOptions& opts) : opts_(opts) {
    const BodyTemplate& T = BodyTemplate::builtin();
    rings_ = evaluate_rings(model, T);
    meas_ = measure_rings(rings_, T);
    const auto& lv = meas_.levels;
    const auto& topo = T.topology();
    L_.bust = lv.at("bust_level"), L_.waist = lv.at("waist_level"), L_.hip = lv.at("hip_level");
    L_.crotch = mean_z(rings_.points[0][0]);
    const double knee =
        0.5 * (meas_.landmarks.at("knee_left").z() + meas_.landmarks.at("knee_right").z());
    L_.hem = opts.skirt_length_mm > 0 ? L_.waist - opts.skirt_length_mm : 0.5 * (L_.crotch + knee);
    if (!(L_.hem < L_.hip - 2 * opts.grid_spacing_mm))
      throw InvalidInputError(fmt::format(
          "garment: skirt length {:.0f} mm ends above the hip (waist to hip is {:.0f} mm)",
          L_.waist - L_.hem, L_.waist - L_.hip));
    if (L_.hem < 50)
      throw InvalidInputError(
          fmt::format("garment: skirt length {:.0f} mm reaches the floor", L_.waist - L_.hem));
    L_.t_bust = t_of_z(rings_, L_.bust), L_.t_waist = t_of_z(rings_, L_.waist),
    L_.t_hip = t_of_z(rings_, L_.hip);
    L_.t_armpit = T.torso_ring(topo.section("armpit"));
    L_.t_across = T.torso_ring(topo.section("across"));
    L_.t_acromion = T.torso_ring(topo.section("acromion"));
    L_.t_top = double(rings_.points[0].size() - 1);
    S_ = build_surface(rings_, T, L_, opts);
    armhole_half_columns_ = double(topo.armhole_half_width) / topo.parts[0].ring_samples * S_.N;
    hang_from_yokes();
    point_rows_ = rows_for_points();
    fit_armhole();
  }

  Garment build() {
    Garment g;
    g.type = opts_.type;
    std::vector<PieceSpec> specs;
    std::vector<SeamSpec> seams;
    const bool bodice = opts_.type != GarmentType::skirt, skirt = opts_.type != GarmentType::bodice;
    std::optional<Princess> princess;
    if (bodice) {
      const LeftCurves c = left_curves();
      princess = princess_columns(c);
      bodice_specs(c, *princess, specs, seams);
    }
    // A dress's skirt is sewn to the bodice panels: its waist in the same parts.
    if (skirt) skirt_specs(opts_.type == GarmentType::dress ? &*princess : nullptr, specs, seams);
    g.pieces = build_pieces(specs);
    auto seam = [&](const std::string& pa, const std::string& sa, const std::string& pb,
                    const std::string& sb) {
      g.seams.push_back({pa, sa, pb, sb, seg_len(g, pa, sa), seg_len(g, pb, sb)});
    };
    for (const SeamSpec& s : seams) seam(s.piece_a, s.segment_a, s.piece_b, s.segment_b);
    for (const auto& p : g.pieces)
      for (const auto& d : p.darts) seam(p.name, d.name + "_a", p.name, d.name + "_b");
    stitch(g);
    auto check = [&](const std::string& name, double z) {
      const double body = meas_.values[name + "_girth"];
      g.girths.push_back(
          {name, z, body, ease_at(opts_.ease, L_, z), mesh_slice_girth(g.stitched, z)});
    };
    if (bodice) check("bust", L_.bust);
    check("waist", L_.waist);
    if (skirt) check("hip", L_.hip);
    return g;
  }

 private:
  double V_of_t(double t) const { return S_.V[S_.row_of_t(t)]; }

  double seg_len(const Garment& g, const std::string& piece, const std::string& seg) const {
    for (const auto& p : g.pieces)
      if (p.name == piece)
        for (const auto& s : p.segments)
          if (s.name == seg) return s.length_2d;
    SARTOR_ASSERT(false, piece + "." + seg + " not found");
    return 0;
  }

  // Grid-aligned boundary stretches: a row between columns, a column between rows.
  Points2 row_points(double v, double u0, double u1) const {
    const int j0 = int(std::lround(u0 / S_.cs)), j1 = int(std::lround(u1 / S_.cs));
    const int step = j1 >= j0 ? 1 : -1;
    Points2 p(std::abs(j1 - j0) + 1, 2);
    for (int j = j0, i = 0;; j += step, ++i) {
      p.row(i) << j * S_.cs, v;
      if (j == j1) break;
    }
    return p;
  }
  Points2 column_points(double u, double v0, double v1) const {
    std::vector<double> vs{v0};
    const double lo = std::min(v0, v1), hi = std::max(v0, v1);
    const double gap = 0.3 * opts_.grid_spacing_mm;
    for (double v : S_.V)
      if (v > lo + gap && v < hi - gap) vs.push_back(v);
    if (v1 < v0)
      std::sort(vs.begin() + 1, vs.end(), std::greater<>());
    else
      std::sort(vs.begin() + 1, vs.end());
    vs.push_back(v1);
    Points2 p(vs.size(), 2);
    for (std::size_t i = 0; i < vs.size(); ++i) p.row(i) << u, vs[i];
    return p;
  }
  // The grid columns strictly between a and b on their common row, with a and b
  // at the ends (a column closer than 0.3 of a column to an end is left out).
  Points2 row_between(const Vec2& a, const Vec2& b) const {
    std::vector<Vec2> pts{a};
    const double step = b.x() > a.x() ? 1 : -1, gap = 0.3 * S_.cs;
    for (long j = std::lround(a.x() / S_.cs) - long(step);; j += long(step)) {
      const double u = double(j) * S_.cs;
      if (step * (u - b.x()) > -gap) break;
      if (step * (u - a.x()) > gap) pts.emplace_back(u, a.y());
    }
    pts.push_back(b);
    Points2 p(pts.size(), 2);
    for (std::size_t i = 0; i < pts.size(); ++i) p.row(i) = pts[i].transpose();
    return p;
  }
  // V of the garment armhole's lowest point: armhole_drop below the body's
  // armpit, but never below the bust row: on a body whose bust level lies
  // close under the armpit (seen on surrogate bodies, 9 mm), a deeper armhole
  // would cut the garment's sides away at the bust and its bust girth would
  // come out short of body + ease (by 10-26 mm).
  double armhole_v() const {
    const double Vb = V_of_t(L_.t_bust), Vpit = V_of_t(L_.t_armpit);
    return std::min(Vpit, std::max(Vpit - opts_.armhole_drop_mm, Vb + 0.5 * opts_.grid_spacing_mm));
  }

  // Between the bust row and the yoke seams the cloth hangs from the seam: in
  // each column the rows there move out (never in) to the upper hull of the
  // column's profile (distance from the rows' centres against height), with
  // the bust row (it carries the bust girth) and the yoke row where they are.
  // On the synthetic men the chest, bust and armpit rings crowd within a few
  // millimetres under the armpit and the cloth following them steps in by 4-7
  // mm at the sides; cloth bridges such a step rather than following it, and
  // the bend it keeps lies on the yoke seam, where two pieces meet.
  void hang_from_yokes() {
    const int kb = S_.row_of_t(L_.t_bust);
    const double Vap = armhole_v(), Vac = V_of_t(L_.t_across);
    auto row_index = [&](double v) {
      for (int k = 0; k < int(S_.V.size()); ++k)
        if (S_.V[k] == v) return k;
      return -1;
    };
    yoke_k_front_ = row_index(yoke_row(Vap, Vac, opts_.yoke_front_level));
    yoke_k_back_ = row_index(yoke_row(Vap, Vac, opts_.yoke_back_level));
    std::vector<Vec2> centre(S_.grid.size(), Vec2::Zero());
    for (std::size_t k = 0; k < S_.grid.size(); ++k) {
      for (const auto& p : S_.grid[k]) centre[k] += p.head<2>();
      centre[k] /= S_.N;
    }
    for (int j = 0; j < S_.N; ++j) {
      const int ky = (j >= S_.Q && j <= 3 * S_.Q) ? yoke_k_back_ : yoke_k_front_;
      if (ky <= kb + 1) continue;
      // Distances from centres on the straight line between the bust row's
      // centre and the yoke row's: the centres of the tilted rings in between
      // can jump (by 2-3 mm a row where the rings crowd under the armpit), and
      // a profile against them hides the step the cloth must bridge.
      const double zb = S_.grid[kb][j].z(), zy = S_.grid[ky][j].z();
      std::vector<double> z, d;
      std::vector<Vec2> cl;
      for (int k = kb; k <= ky; ++k) {
        z.push_back(S_.grid[k][j].z());
        const double s = std::clamp((z.back() - zb) / std::max(zy - zb, 1e-9), 0.0, 1.0);
        cl.push_back(centre[kb] + s * (centre[ky] - centre[kb]));
        d.push_back((S_.grid[k][j].head<2>() - cl.back()).norm());
      }
      bool monotone = true;
      for (std::size_t i = 1; i < z.size(); ++i) monotone = monotone && z[i] > z[i - 1];
      if (!monotone) continue;
      // Upper hull (monotone chain) of the points (z, d).
      std::vector<int> hull;
      for (int i = 0; i < int(z.size()); ++i) {
        while (hull.size() >= 2) {
          const int a = hull[hull.size() - 2], b = hull.back();
          const double cross = (z[b] - z[a]) * (d[i] - d[a]) - (d[b] - d[a]) * (z[i] - z[a]);
          if (cross >= 0)
            hull.pop_back();  // b lies on or under the chord a-i
          else
            break;
        }
        hull.push_back(i);
      }
      for (std::size_t h = 0; h + 1 < hull.size(); ++h)
        for (int i = hull[h] + 1; i < hull[h + 1]; ++i) {
          const int a = hull[h], b = hull[h + 1];
          const double target = d[a] + (d[b] - d[a]) * (z[i] - z[a]) / (z[b] - z[a]);
          if (target <= d[i] || d[i] < 1e-9) continue;
          Vec3& p = S_.grid[kb + i][j];
          const Vec2 c = cl[i];
          p.head<2>() = c + (p.head<2>() - c) * (target / d[i]);
        }
    }
    parameterize(S_);
  }

  // Rows crowd where the body's rings fold or meet under the armpit (1-2 mm
  // apart in V); such a row's points make millimetre edges, so a row closer
  // than kRowGap spacings to a row already used gives a piece no interior
  // points. Measurement rows are always used.
  std::vector<char> rows_for_points() const {
    const int n = int(S_.V.size());
    const double gap = kRowGap * opts_.grid_spacing_mm;
    std::vector<char> use(n, 0);
    std::vector<double> used;
    for (int k = 0; k < n; ++k)
      if (S_.rows[k].locked) use[k] = 1, used.push_back(S_.V[k]);
    for (int k = 0; k < n; ++k) {
      if (use[k]) continue;
      use[k] = std::all_of(used.begin(), used.end(),
                           [&](double v) { return std::abs(v - S_.V[k]) >= gap; });
      if (use[k]) used.push_back(S_.V[k]);
    }
    return use;
  }

  // V of the grid row nearest `fraction` of the way from the garment armpit to
  // the across level, at least half a grid spacing above the armpit.
  double yoke_row(double v_armpit, double v_across, double fraction) const {
    const double target = v_armpit + fraction * (v_across - v_armpit),
                 lo = v_armpit + 0.5 * opts_.grid_spacing_mm;
    double best = -1;
    for (double v : S_.V)
      if (v >= lo && v <= std::max(v_across, lo) &&
          (best < 0 || std::abs(v - target) < std::abs(best - target)))
        best = v;
    if (best < 0)
      for (double v : S_.V)
        if (v > v_armpit && (best < 0 || v < best)) best = v;
    return best;
  }
  double curve_spacing() const {
    double dv = 1e300;
    for (std::size_t k = 1; k < S_.V.size(); ++k) dv = std::min(dv, S_.V[k] - S_.V[k - 1]);
    return 0.45 * std::min(S_.cs, std::max(dv, 0.5 * S_.cs));
  }

  // The garment armhole of the left half, through its lowest point (armhole_v),
  // a point each side a third of the way up to the across level, its widest
  // points there (front and back), a point each side between them and the
  // shoulder point.
  struct ArmholeShape {
    double front = 0, back = 0;  // half widths at the across level, mm of U
    double top = 0;              // V of the shoulder point
  };
  CubicBSpline armhole_spline(const ArmholeShape& s) const {
    const double Qc = S_.Q * S_.cs, Vap = armhole_v(), Vac = V_of_t(L_.t_across);
    const double a = (armhole_half_columns_ + 1) * S_.cs, f = s.front, b = s.back, Vt = s.top;
    return CubicBSpline(pts2({{Qc, Vap},
                              {Qc - 0.8 * a, Vap + 0.3 * (Vac - Vap)},
                              {Qc - f, Vac},
                              {Qc - 0.7 * f, Vac + 0.6 * (Vt - Vac)},
                              {Qc, Vt},
                              {Qc + 0.7 * b, Vac + 0.6 * (Vt - Vac)},
                              {Qc + b, Vac},
                              {Qc + 0.8 * a, Vap + 0.3 * (Vac - Vap)}}),
                        true);
  }

  // The armhole is cut round the arm. Its template shape (half the body's
  // armhole width at the across level, the shoulder point on the acromion row)
  // leaves the cloth's edge inside the arm where the gap carries the cloth out
  // over the shoulder (seed 3's bodices: 549 of 17,165 sampled vertices, all on
  // the armhole's edges, up to 12.7 mm deep). So the cloth's grid points inside
  // either arm (its rings near the shoulder, closed) are found, and while one
  // above the across level lies on the cloth or closer than kArmholeMargin
  // columns to the cut, the armhole widens on its side (front or back) and,
  // for one in its upper half, its top rises: within kArmholeMaxWiden of the
  // template half width and kArmholeMaxRise of the way from the acromion row
  // to the neck. Below the across level the armhole keeps its template shape:
  // widened there too, seed 61's fifth man's back side panel (whose top is the
  // armhole's lower part) went to 5% strain. The cloth there touches the arm
  // where it hangs close to the chest, at the armhole's lowest point.
  void fit_armhole() {
    const double a = (armhole_half_columns_ + 1) * S_.cs;
    const double Vacro = V_of_t(L_.t_acromion), Vtop = S_.V.back(), Vac = V_of_t(L_.t_across);
    armhole_ = {a, a, Vacro};
    const Topology& topo = BodyTemplate::builtin().topology();
    const int span = int(std::ceil(kArmholeMaxWiden * a / S_.cs)) + 2;
    std::vector<Vec2> in_arm;  // (U, V) in the left half's frame
    for (int side = 0; side < 2; ++side) {
      const auto tube =
          arm_tube(rings_.points[topo.part(side == 0 ? "arm_left" : "arm_right")], kArmTubeRings);
      const int jc = side == 0 ? S_.Q : 3 * S_.Q;
      for (int k = 0; k < int(S_.V.size()); ++k) {
        if (S_.V[k] < Vac) continue;
        for (int dj = -span; dj <= span; ++dj) {
          const int j = ((jc + dj) % S_.N + S_.N) % S_.N;
          if (std::abs(winding_number(tube, S_.grid[k][j])) <= 0.5) continue;
          in_arm.emplace_back((side == 0 ? S_.Q + dj : S_.Q - dj) * S_.cs, S_.V[k]);
        }
      }
    }
    if (in_arm.empty()) return;
    const double margin = kArmholeMargin * S_.cs, Qc = S_.Q * S_.cs;
    const double top_max = Vacro + kArmholeMaxRise * (Vtop - Vacro);
    for (int it = 0; it < 100; ++it) {
      const Points2 poly = armhole_spline(armhole_).sample(0, 8, 0.25 * S_.cs);
      bool front = false, back = false, top = false;
      for (const Vec2& p : in_arm) {
        double d = 1e300;
        for (int i = 0; i < poly.rows(); ++i) {
          const Vec2 x = poly.row(i).transpose(), y = poly.row((i + 1) % poly.rows()).transpose();
          const double s =
              std::clamp((p - x).dot(y - x) / std::max((y - x).squaredNorm(), 1e-18), 0.0, 1.0);
          d = std::min(d, (x + s * (y - x) - p).norm());
        }
        if (point_in_polygon(poly, p) && d >= margin) continue;
        (p.x() < Qc ? front : back) = true;
        top = top || p.y() > Vac + 0.5 * (armhole_.top - Vac);
      }
      bool moved = false;
      auto widen = [&](double& half) {
        if (half < kArmholeMaxWiden * a - 1e-9)
          half = std::min(kArmholeMaxWiden * a, half + 0.02 * a), moved = true;
      };
      if (front) widen(armhole_.front);
      if (back) widen(armhole_.back);
      if (top && armhole_.top < top_max - 1e-9)
        armhole_.top = std::min(top_max, armhole_.top + 0.1 * S_.cs), moved = true;
      if (!moved) break;
    }
  }

  // Feature points and curves of the left half (Dong & Yuan's side neck,
  // shoulder point, armhole and neck points), mirrored for the right.
  struct LeftCurves {
    Points2 armhole_front, armhole_top, armhole_back;  // A->Yf, F->P->B, Yb->A
    Points2 armhole_front_yoke, armhole_back_yoke;     // Yf->F, B->Yb
    Points2 shoulder_front, shoulder_back;             // F->Nf, B->Nb
    Points2 neck_shoulder;                             // Nb->Nf
    Points2 neck_front, neck_back;                     // Nf(left)->Nf(right), Nb(right)->Nb(left)
    Points2 yoke_front;  // Yf(left)->Yf(right) along the front yoke row
    Points2 yoke_back;   // Yb(left)->Yb(right) along the back yoke row
    double v_armpit, v_yoke_front, v_yoke_back;
  };
  LeftCurves left_curves() const {
    LeftCurves c;
    const double Qc = S_.Q * S_.cs, cs = S_.cs;
    const double Vap = armhole_v();
    const double Vac = V_of_t(L_.t_across), Vtop = S_.V.back();
    c.v_armpit = Vap;
    const double a = (armhole_half_columns_ + 1) * cs, w = 0.5 * a;
    w_ = w;
    const double h = curve_spacing();
    const CubicBSpline arm = armhole_spline(armhole_);
    // The yoke seams run up from the armhole's top arc to the neckline, w either
    // side of the shoulder line, so they meet both at a good angle.
    auto where_u = [&](double lo, double hi, double x) {
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (arm.at(mid).x() < x ? lo : hi) = mid;
      }
      return 0.5 * (lo + hi);
    };
    const double uf = where_u(2, 4, Qc - w), ub = where_u(4, 6, Qc + w);
    c.armhole_top = arm.sample(uf, ub, h);
    const Vec2 Mf = arm.at(uf), Mb = arm.at(ub), Nf(Qc - w, Vtop), Nb(Qc + w, Vtop);
    c.shoulder_front =
        CubicBSpline(pts2({Mf, 0.5 * (Mf + Nf) - Vec2(0.15 * w, 0), Nf}), false).sample(0, 2, h);
    c.shoulder_back =
        CubicBSpline(pts2({Mb, 0.5 * (Mb + Nb) + Vec2(0.15 * w, 0), Nb}), false).sample(0, 2, h);
    // Yoke seams across the front and the back along a row of the cloth, from
    // armhole to armhole: above them the cloth wraps up to the neck, below it
    // curves round the bust or the shoulder blades; neither part alone is far
    // from developable.
    c.v_yoke_front =
        yoke_k_front_ >= 0 ? S_.V[yoke_k_front_] : yoke_row(Vap, Vac, opts_.yoke_front_level);
    c.v_yoke_back =
        yoke_k_back_ >= 0 ? S_.V[yoke_k_back_] : yoke_row(Vap, Vac, opts_.yoke_back_level);
    auto where_v = [&](double lo, double hi, double y) {  // the armhole rises from lo to hi
      const bool rising = arm.at(hi).y() > arm.at(lo).y();
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        ((arm.at(mid).y() < y) == rising ? lo : hi) = mid;
      }
      return 0.5 * (lo + hi);
    };
    const double yf = where_v(0, uf, c.v_yoke_front), yb = where_v(ub, 8, c.v_yoke_back);
    c.armhole_front = arm.sample(0, yf, h);
    c.armhole_front_yoke = arm.sample(yf, uf, h);
    c.armhole_back_yoke = arm.sample(ub, yb, h);
    c.armhole_back = arm.sample(yb, 8, h);
    const Vec2 Yf = arm.at(yf), Yb = arm.at(yb);
    c.yoke_front = row_between(Yf, Vec2(-Yf.x(), Yf.y()));
    c.yoke_back = row_between(Yb, Vec2(4 * Qc - Yb.x(), Yb.y()));
    c.neck_shoulder = CubicBSpline(pts2({Nb, Nf}), false).sample(0, 1, h);
    const double df = opts_.front_neck_drop_mm, db = opts_.back_neck_drop_mm;
    c.neck_front = CubicBSpline(pts2({Nf,
                                      {0.5 * (Qc - w), Vtop - 0.75 * df},
                                      {0, Vtop - df},
                                      {-0.5 * (Qc - w), Vtop - 0.75 * df},
                                      {-(Qc - w), Vtop}}),
                                false)
                       .sample(0, 4, h);
    // The back neckline through every half column exactly, so a neck dart can
    // start on it.
    const CubicBSpline neck_back(pts2({{3 * Qc - w, Vtop},
                                       {2 * Qc + 0.5 * (Qc - w), Vtop - 0.75 * db},
                                       {2 * Qc, Vtop - db},
                                       {2 * Qc - 0.5 * (Qc - w), Vtop - 0.75 * db},
                                       Nb}),
                                 false);
    {
      std::vector<Vec2> pts{neck_back.at(0)};
      const double half = 0.5 * cs;
      for (int k = int(std::floor((3 * Qc - w) / half)); k * half > Qc + w; --k) {
        const double x = k * half;
        if (x >= pts.back().x() - 0.3 * half || x <= Qc + w + 0.3 * half) continue;
        double lo = 0, hi = 4;  // x falls along the curve
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (neck_back.at(mid).x() > x ? lo : hi) = mid;
        }
        pts.emplace_back(x, neck_back.at(0.5 * (lo + hi)).y());
      }
      pts.push_back(neck_back.at(4));
      c.neck_back.resize(pts.size(), 2);
      for (std::size_t i = 0; i < pts.size(); ++i) c.neck_back.row(i) = pts[i].transpose();
    }
    return c;
  }

  // U of the bust point: its distance from the centre front across the chest
  // (the front between the bust points is nearly flat).
  double bust_column() const {
    const int k = S_.row_of_t(L_.t_bust);
    const Vec3 bp = meas_.landmarks.at("bust_left");
    Vec3 c = Vec3::Zero();
    for (const auto& p : S_.grid[k]) c += p;
    c /= S_.N;
    const int j = int(std::lround(std::abs(bp.y() - c.y()) / S_.cs));
    return std::clamp(j, 3, S_.Q - 5) * S_.cs;
  }

  // A row of the cloth (a polyline through grid columns) cut at the columns
  // `us`, in the row's order; each cut point ends one part and starts the next.
  std::vector<Points2> split_row(const Points2& p, const std::vector<double>& us,
                                 const std::string& what) const {
    std::vector<Points2> parts;
    int start = 0;
    std::size_t next = 0;
    for (int i = 1; i + 1 < p.rows() && next < us.size(); ++i)
      if (std::abs(p(i, 0) - us[next]) < 1e-6 * S_.cs) {
        parts.push_back(p.middleRows(start, i - start + 1));
        start = i, ++next;
      }
    SARTOR_ASSERT(next == us.size(), what + ": a seam does not meet the row on a column");
    parts.push_back(p.bottomRows(p.rows() - start));
    return parts;
  }

  // Princess lines: the columns where the front and the back are split into a
  // centre and two side panels, from the waist up to the yoke seam. A pattern
  // maker runs the front seam through the bust point and the back one over the
  // shoulder blade: the cloth's double curvature there (the cone round the
  // bust, the blade's bulge) is what no single flat piece can follow, and a
  // seam through it lets each panel's edge take its own curve (Dong & Yuan's
  // pieces bounded by feature curves). Each side panel keeps at least
  // kMinPanelColumns columns at its narrowest, under the armhole.
  struct Princess {
    double front = 0;      // U of the left front line (the right one at -front)
    double back_left = 0;  // U of the back lines, either side of the centre back
    double back_right = 0;
  };
  static constexpr long kMinPanelColumns = 3;
  Princess princess_columns(const LeftCurves& c) const {
    const double cs = S_.cs;
    const long Q = S_.Q;
    // Front: the bust point's column, but a side panel at least 3 columns wide
    // at the yoke seam.
    const long yf = long(std::floor(c.yoke_front(0, 0) / cs + 1e-9));  // last column inside
    const long jf = std::min(std::lround(bust_column() / cs), yf - kMinPanelColumns);
    // Back: half way from the centre back to the side (over the shoulder blade),
    // with the same room under the back armhole.
    const long yb = long(std::ceil(c.yoke_back(0, 0) / cs - 1e-9));
    const long jb = std::min(std::lround(0.5 * double(Q)), 2 * Q - yb - kMinPanelColumns);
    if (jf < 2 || jb < 2)
      throw SolverError(fmt::format(
          "garment: no room for the princess lines ({} front, {} back columns from the centre)", jf,
          jb));
    return {double(jf) * cs, double(2 * Q - jb) * cs, double(2 * Q + jb) * cs};
  }

  void bodice_specs(const LeftCurves& c, const Princess& pl, std::vector<PieceSpec>& specs,
                    std::vector<SeamSpec>& seams) const {
    const double Qc = S_.Q * S_.cs, Vw = V_of_t(L_.t_waist), Vb = V_of_t(L_.t_bust),
                 Vtop = S_.V.back(), h = opts_.grid_spacing_mm;
    const double P = 4 * Qc;  // period of U
    const Points2 side_left = column_points(Qc, Vw, c.v_armpit);
    const Points2 side_right = column_points(-Qc, c.v_armpit, Vw);

    // Front, from the waist to the front yoke seam, in three panels.
    const double uf = pl.front, vyf = c.v_yoke_front;
    const std::vector<Points2> yf = split_row(c.yoke_front, {uf, -uf}, "front yoke");
    const Points2 princess_front_left = column_points(uf, Vw, vyf);    // up
    const Points2 princess_front_right = column_points(-uf, vyf, Vw);  // down
    PieceSpec fc{"front_centre", {}, 0, -uf, uf, Vw, vyf, {}};
    fc.loop = {{"hem", row_points(Vw, -uf, uf)},
               {"princess_left", princess_front_left},
               {"yoke", yf[1]},
               {"princess_right", princess_front_right}};
    // Waist darts half way to the princess lines, below the bust.
    const double apex = std::max(Vb - 25, Vw + 3 * h);
    const double ud = std::round(0.5 * uf / S_.cs) * S_.cs;
    fc.darts = {{{"dart_left", ud, Vw, apex}, {"dart_right", -ud, Vw, apex}}};
    fc.mirrored = true;
    specs.push_back(fc);
    // Side fronts: under the armhole to the princess line; a bust dart along the
    // bust row from the side seam towards the bust point (a side bust dart).
    const double side_apex = uf + 1.5 * S_.cs;
    PieceSpec fl{"front_side_left", {}, 0.5 * (uf + Qc), uf, Qc, Vw, vyf, {}};
    fl.loop = {{"hem", row_points(Vw, uf, Qc)},
               {"side_left", side_left},
               {"armhole_front_left", c.armhole_front},
               {"yoke", yf[0]},
               {"princess", reversed(princess_front_left)}};
    fl.darts = {{{"dart_side", Vb, Qc, side_apex, true}}};
    specs.push_back(fl);
    PieceSpec fr{"front_side_right", {}, -0.5 * (uf + Qc), -Qc, -uf, Vw, vyf, {}};
    fr.loop = {{"hem", row_points(Vw, -Qc, -uf)},
               {"princess", reversed(princess_front_right)},
               {"yoke", yf[2]},
               {"armhole_front_right", reversed(mirrored(c.armhole_front))},
               {"side_right", side_right}};
    fr.darts = {{{"dart_side", Vb, -Qc, -side_apex, true}}};
    specs.push_back(fr);
    // Front yoke: from the yoke seam over the upper chest to the neckline,
    // between the shoulder pieces; its lower edge sewn to the three panels.
    PieceSpec fy{"yoke_front", {}, 0, -Qc, Qc, vyf, Vtop, {}};
    fy.loop = {{"yoke_right", reversed(yf[2])},
               {"yoke_centre", reversed(yf[1])},
               {"yoke_left", reversed(yf[0])},
               {"armhole_front_left", c.armhole_front_yoke},
               {"shoulder_front_left", c.shoulder_front},
               {"neckline_front", c.neck_front},
               {"shoulder_front_right", reversed(mirrored(c.shoulder_front))},
               {"armhole_front_right", reversed(mirrored(c.armhole_front_yoke))}};
    fy.mirrored = true;
    specs.push_back(fy);
    seams.push_back({"front_centre", "princess_left", "front_side_left", "princess"});
    seams.push_back({"front_centre", "princess_right", "front_side_right", "princess"});
    seams.push_back({"front_centre", "yoke", "yoke_front", "yoke_centre"});
    seams.push_back({"front_side_left", "yoke", "yoke_front", "yoke_left"});
    seams.push_back({"front_side_right", "yoke", "yoke_front", "yoke_right"});

    // Back: U from the left side (Q) over the centre back (2Q) to the right side
    // (3Q), from the waist to the back yoke seam, in three panels. The yoke row
    // is cut at the princess lines, and at the centre back for a halved yoke.
    const bool cb_seam = opts_.centre_back_seam;
    const double ubl = pl.back_left, ubr = pl.back_right, vyb = c.v_yoke_back;
    const std::vector<Points2> yb = split_row(
        c.yoke_back, cb_seam ? std::vector{ubl, 2 * Qc, ubr} : std::vector{ubl, ubr}, "back yoke");
    const Points2 princess_back_left = column_points(ubl, Vw, vyb);   // up
    const Points2 princess_back_right = column_points(ubr, Vw, vyb);  // up
    PieceSpec bc{"back_centre", {}, 2 * Qc, ubl, ubr, Vw, vyb, {}};
    bc.loop = {{"hem", row_points(Vw, ubl, ubr)}, {"princess_right", princess_back_right}};
    if (cb_seam)
      bc.loop.insert(bc.loop.end(),
                     {{"yoke_right", reversed(yb[2])}, {"yoke_left", reversed(yb[1])}});
    else
      bc.loop.push_back({"yoke", reversed(yb[1])});
    bc.loop.push_back({"princess_left", reversed(princess_back_left)});
    const double back_apex = std::min(Vw + 0.6 * (c.v_armpit - Vw), vyb - 2 * h);
    const double d2 = std::round(0.5 * (2 * Qc - ubl) / S_.cs) * S_.cs;
    bc.darts = {{{"dart_left", 2 * Qc - d2, Vw, back_apex - 20},
                 {"dart_right", 2 * Qc + d2, Vw, back_apex - 20}}};
    bc.mirrored = true;
    specs.push_back(bc);
    PieceSpec bl{"back_side_left", {}, 0.5 * (Qc + ubl), Qc, ubl, Vw, vyb, {}};
    bl.loop = {{"hem", row_points(Vw, Qc, ubl)},
               {"princess", princess_back_left},
               {"yoke", reversed(yb[0])},
               {"armhole_back_left", c.armhole_back},
               {"side_left", reversed(side_left)}};
    // An underarm dart along the bust row from the side seam towards the
    // shoulder blade: on bodies whose torso rings crowd under the armpit the
    // cloth steps in above the bust row at the sides, a crease along the row
    // that a slit along it opens (its two legs take the different curves of
    // the cloth below and above the crease).
    const double back_dart = 0.6 * (ubl - Qc - 1.5 * S_.cs);
    bl.darts = {{{"dart_side", Vb, Qc, Qc + back_dart, true}}};
    specs.push_back(bl);
    PieceSpec br{"back_side_right", {}, 0.5 * (ubr + 3 * Qc), ubr, 3 * Qc, Vw, vyb, {}};
    br.loop = {{"hem", row_points(Vw, ubr, 3 * Qc)},
               {"side_right", shifted(reversed(side_right), P)},
               {"armhole_back_right", shifted(reversed(mirrored(c.armhole_back)), P)},
               {"yoke", reversed(yb.back())},
               {"princess", reversed(princess_back_right)}};
    br.darts = {{{"dart_side", Vb, 3 * Qc, 3 * Qc - back_dart, true}}};
    specs.push_back(br);
    for (const char* side : {"left", "right"}) {
      const std::string s = side;
      seams.push_back({"front_side_" + s, "side_" + s, "back_side_" + s, "side_" + s});
      seams.push_back({"back_centre", "princess_" + s, "back_side_" + s, "princess"});
    }

    // Back yoke: from the back yoke seam over the top of the shoulder blades to
    // the back neckline; with a centre back seam, in two halves.
    if (cb_seam) {
      // The back neckline passes through the centre back column exactly.
      const std::vector<Points2> neck = split_row(c.neck_back, {2 * Qc}, "back neckline");
      const Points2& neck_right = neck[0];  // Nb(right) -> CB
      const Points2& neck_left = neck[1];   // CB -> Nb(left)
      const Points2 cb = column_points(2 * Qc, vyb, neck_left(0, 1));
      PieceSpec yl{"yoke_back_left", {}, 1.5 * Qc, Qc, 2 * Qc, vyb, Vtop, {}};
      yl.loop = {{"yoke_side", yb[0]},
                 {"yoke_centre", yb[1]},
                 {"centre_back", cb},
                 {"neckline_back", neck_left},
                 {"shoulder_back_left", reversed(c.shoulder_back)},
                 {"armhole_back_left", c.armhole_back_yoke}};
      specs.push_back(yl);
      PieceSpec yr{"yoke_back_right", {}, 2.5 * Qc, 2 * Qc, 3 * Qc, vyb, Vtop, {}};
      yr.loop = {{"yoke_centre", yb[2]},
                 {"yoke_side", yb[3]},
                 {"armhole_back_right", shifted(reversed(mirrored(c.armhole_back_yoke)), P)},
                 {"shoulder_back_right", shifted(mirrored(c.shoulder_back), P)},
                 {"neckline_back", neck_right},
                 {"centre_back", reversed(cb)}};
      specs.push_back(yr);
      for (const char* side : {"left", "right"}) {
        const std::string s = side;
        seams.push_back({"back_side_" + s, "yoke", "yoke_back_" + s, "yoke_side"});
        seams.push_back({"back_centre", "yoke_" + s, "yoke_back_" + s, "yoke_centre"});
        seams.push_back(
            {"yoke_back_" + s, "shoulder_back_" + s, "shoulder_" + s, "shoulder_back_" + s});
      }
      seams.push_back({"yoke_back_left", "centre_back", "yoke_back_right", "centre_back"});
    } else {
      PieceSpec by{"yoke_back", {}, 2 * Qc, Qc, 3 * Qc, vyb, Vtop, {}};
      by.loop = {{"yoke_side_left", yb[0]},
                 {"yoke_centre", yb[1]},
                 {"yoke_side_right", yb[2]},
                 {"armhole_back_right", shifted(reversed(mirrored(c.armhole_back_yoke)), P)},
                 {"shoulder_back_right", shifted(mirrored(c.shoulder_back), P)},
                 {"neckline_back", c.neck_back},
                 {"shoulder_back_left", reversed(c.shoulder_back)},
                 {"armhole_back_left", c.armhole_back_yoke}};
      // Neck darts: from the back neckline down over the top of the shoulder
      // blades, ending above the yoke seam.
      auto neck_v = [&](double u) {
        for (int i = 0; i < c.neck_back.rows(); ++i)
          if (std::abs(c.neck_back(i, 0) - u) < 1e-6 * S_.cs) return c.neck_back(i, 1);
        return -1.0;
      };
      const double dn = std::round(0.55 * (S_.Q - (w_ / S_.cs))) * S_.cs;
      const double neck_apex = std::max(Vtop - 0.45 * (Vtop - V_of_t(L_.t_across)), vyb + 1.5 * h);
      if (neck_apex < Vtop - 2 * h)
        by.darts = {{{"dart_neck_left", 2 * Qc - dn, neck_v(2 * Qc - dn), neck_apex},
                     {"dart_neck_right", 2 * Qc + dn, neck_v(2 * Qc + dn), neck_apex}}};
      by.mirrored = true;
      specs.push_back(by);
      for (const char* side : {"left", "right"}) {
        const std::string s = side;
        seams.push_back({"back_side_" + s, "yoke", "yoke_back", "yoke_side_" + s});
        seams.push_back({"yoke_back", "shoulder_back_" + s, "shoulder_" + s, "shoulder_back_" + s});
      }
      seams.push_back({"back_centre", "yoke", "yoke_back", "yoke_centre"});
    }

    // Shoulder pieces between the shoulder seams, over the shoulder line.
    PieceSpec sl{"shoulder_left", {}, Qc, 0, 2 * Qc, V_of_t(L_.t_across) - 10, Vtop, {}};
    sl.loop = {{"armhole_top_left", c.armhole_top},
               {"shoulder_back_left", c.shoulder_back},
               {"neckline_shoulder_left", c.neck_shoulder},
               {"shoulder_front_left", reversed(c.shoulder_front)}};
    specs.push_back(sl);
    PieceSpec sr{"shoulder_right", {}, -Qc, -2 * Qc, 0, sl.v_lo, Vtop, {}};
    sr.loop = {{"armhole_top_right", reversed(mirrored(c.armhole_top))},
               {"shoulder_front_right", mirrored(c.shoulder_front)},
               {"neckline_shoulder_right", reversed(mirrored(c.neck_shoulder))},
               {"shoulder_back_right", reversed(mirrored(c.shoulder_back))}};
    specs.push_back(sr);
    for (const char* side : {"left", "right"}) {
      const std::string s = side;
      seams.push_back(
          {"yoke_front", "shoulder_front_" + s, "shoulder_" + s, "shoulder_front_" + s});
    }
  }

  // The skirt; for a dress (`princess` given) its waist in the parts the bodice
  // panels are sewn to.
  void skirt_specs(const Princess* princess, std::vector<PieceSpec>& specs,
                   std::vector<SeamSpec>& seams) const {
    const double Qc = S_.Q * S_.cs, Vw = V_of_t(L_.t_waist), Vh = V_of_t(L_.t_hip),
                 Vhem = S_.V.front();
    const double P = 4 * Qc;
    const Points2 side_left = column_points(Qc, Vhem, Vw);
    const Points2 side_right = column_points(-Qc, Vw, Vhem);
    const double depth = std::max(0.65 * (Vw - Vh), 3 * opts_.grid_spacing_mm);
    const double apex = Vw - depth;
    auto col = [&](double f) { return std::round(f * S_.Q) * S_.cs; };
    PieceSpec f{"skirt_front", {}, 0, -Qc, Qc, Vhem, Vw, {}};
    f.loop = {{"hem", row_points(Vhem, -Qc, Qc)}, {"side_left", side_left}};
    if (princess) {
      const double uf = princess->front;
      f.loop.insert(f.loop.end(), {{"waist_left", row_points(Vw, Qc, uf)},
                                   {"waist_centre", row_points(Vw, uf, -uf)},
                                   {"waist_right", row_points(Vw, -uf, -Qc)}});
    } else {
      f.loop.push_back({"waist", row_points(Vw, Qc, -Qc)});
    }
    f.loop.push_back({"side_right", side_right});
    f.darts = {{{"dart_left", col(0.5), Vw, apex}, {"dart_right", -col(0.5), Vw, apex}},
               {{"dart_left_2", col(0.78), Vw, Vw - 0.75 * depth},
                {"dart_right_2", -col(0.78), Vw, Vw - 0.75 * depth}}};
    f.mirrored = true;
    specs.push_back(f);
    PieceSpec b{"skirt_back", {}, 2 * Qc, Qc, 3 * Qc, Vhem, Vw, {}};
    b.loop = {{"hem", row_points(Vhem, Qc, 3 * Qc)},
              {"side_right", shifted(reversed(side_right), P)}};
    if (princess) {
      const double ubl = princess->back_left, ubr = princess->back_right;
      b.loop.insert(b.loop.end(), {{"waist_right", row_points(Vw, 3 * Qc, ubr)},
                                   {"waist_centre", row_points(Vw, ubr, ubl)},
                                   {"waist_left", row_points(Vw, ubl, Qc)}});
    } else {
      b.loop.push_back({"waist", row_points(Vw, 3 * Qc, Qc)});
    }
    b.loop.push_back({"side_left", reversed(side_left)});
    // The back's darts reach further down, towards the buttocks' fullness.
    const double back_apex = Vw - std::max(0.85 * (Vw - Vh), 3 * opts_.grid_spacing_mm);
    b.darts = {{{"dart_left", 2 * Qc - col(0.4), Vw, back_apex},
                {"dart_right", 2 * Qc + col(0.4), Vw, back_apex}},
               {{"dart_left_2", 2 * Qc - col(0.72), Vw, Vw - 0.8 * depth},
                {"dart_right_2", 2 * Qc + col(0.72), Vw, Vw - 0.8 * depth}}};
    b.mirrored = true;
    specs.push_back(b);
    for (const char* side : {"left", "right"}) {
      const std::string s = side;
      seams.push_back({"skirt_front", "side_" + s, "skirt_back", "side_" + s});
    }
    if (princess)
      for (const char* part : {"centre", "side_left", "side_right"}) {
        const std::string p = part;
        const std::string waist = p == "centre" ? "waist_centre" : "waist_" + p.substr(5);
        seams.push_back({"front_" + p, "hem", "skirt_front", waist});
        seams.push_back({"back_" + p, "hem", "skirt_back", waist});
      }
  }

  // Thrown out of build_piece when its try is no longer wanted.
  struct Cancelled {};

  GarmentPiece build_piece(const PieceSpec& spec, const FlattenOptions& flatten,
                           const std::atomic<bool>* cancel = nullptr) const {
    BuiltPiece bp;
    GarmentPiece& P = bp.piece;
    P.name = spec.name;
    // The boundary loop from its curves; shared corners once, tagged with both.
    std::vector<Vec2> bpts;
    std::vector<Tags> btags;
    std::vector<std::string> names;
    for (const Curve& c : spec.loop) {
      names.push_back(c.name);
      for (int i = 0; i < c.pts.rows(); ++i) {
        const Vec2 p = c.pts.row(i).transpose();
        if (!bpts.empty() && (bpts.back() - p).norm() < 1e-6) {
          btags.back().push_back(c.name);
          continue;
        }
        bpts.push_back(p);
        btags.push_back({c.name});
      }
    }
    if ((bpts.front() - bpts.back()).norm() < 1e-6) {
      for (const auto& t : btags.back()) btags.front().push_back(t);
      bpts.pop_back(), btags.pop_back();
    } else {
      SARTOR_ASSERT(false, spec.name + ": boundary curves do not close");
    }
    Points2 boundary(bpts.size(), 2);
    for (std::size_t i = 0; i < bpts.size(); ++i) boundary.row(i) = bpts[i].transpose();
    // Interior points: the grid's columns and rows inside, away from the boundary;
    // rows off the measurement levels jittered a little in V so no four points
    // are cocircular (Bowyer-Watson's degenerate case).
    std::set<long> dart_cols;
    for (const auto& pair : spec.darts)
      for (const auto& d : pair)
        if (!d.along_row) dart_cols.insert(std::lround(d.u / S_.cs));
    std::vector<Vec2> ipts;
    std::vector<VertexLock> locks;
    // The parameter plane shrinks to under half its width in 3D near the front
    // neck, so an interior point is also kept 0.4 grid spacings from the
    // boundary on the surface: nearer, it makes 1-2 mm edges whose strain no
    // dart relieves (5% on one woman's front yoke). A measurement row keeps its
    // points by that rule: a side bust dart runs along the bust row, and where
    // the armhole passes 2 mm over it (bust level at the axilla) the sheared
    // surface brings the armhole within 3 mm in 3D of points 9 mm off in the
    // plane, and the dart's line would break.
    constexpr double kClearance3d = 0.4;
    const double keep3 = kClearance3d * S_.cs;
    std::vector<Vec3> b3;
    b3.reserve(bpts.size());
    for (const Vec2& q : bpts) b3.push_back(S_.at(q.x(), q.y()));
    const int j0 = int(std::floor(spec.u_lo / S_.cs)), j1 = int(std::ceil(spec.u_hi / S_.cs));
    for (int k = 0; k < int(S_.V.size()); ++k) {
      if (!point_rows_[k]) continue;
      if (S_.V[k] < spec.v_lo - 1 || S_.V[k] > spec.v_hi + 1) continue;
      const double dv = k + 1 < int(S_.V.size()) ? S_.V[k + 1] - S_.V[k] : S_.V[k] - S_.V[k - 1];
      for (int j = j0; j <= j1; ++j) {
        Vec2 p(j * S_.cs, S_.V[k]);
        if (!S_.rows[k].locked) {
          const unsigned hsh = unsigned(j) * 73856093u ^ unsigned(k) * 19349663u;
          p.y() += ((hsh % 1000) / 1000.0 - 0.5) * 0.06 * dv;
        }
        if (!point_in_polygon(boundary, p)) continue;
        const double keep = 0.6 * std::min(S_.cs, std::max(dv, 0.5 * S_.cs));
        const Vec3 x = S_.at(p.x(), p.y());
        bool near = false;
        for (std::size_t i = 0; i < bpts.size(); ++i)
          if ((bpts[i] - p).norm() < keep || (!S_.rows[k].locked && (b3[i] - x).norm() < keep3)) {
            near = true;
            break;
          }
        if (near) continue;
        ipts.push_back(p);
        locks.push_back(S_.rows[k].locked    ? VertexLock::fixed
                        : dart_cols.count(j) ? VertexLock::vertical_only
                                             : VertexLock::free);
      }
    }
    Points2 interior(ipts.size(), 2);
    for (std::size_t i = 0; i < ipts.size(); ++i) interior.row(i) = ipts[i].transpose();
    const PieceTriangulation tri = triangulate_piece(
        spec.name, boundary, interior, locks, row_segments(boundary, interior), opts_.triangulate);
    P.param = tri.points;
    P.mesh.faces = tri.faces;
    P.mesh.vertices.resize(P.param.rows(), 3);
    for (int v = 0; v < P.param.rows(); ++v)
      P.mesh.vertices.row(v) = S_.at(P.param(v, 0), P.param(v, 1)).transpose();
    bp.tags = btags;
    bp.tags.resize(P.param.rows());

    // Flatten; cut darts pair by pair while the strain is over the limit.
    auto flatten_now = [&]() {
      if (cancel && cancel->load()) throw Cancelled{};
      // Every named stretch of the boundary keeps its 3D length on the pattern,
      // so seams and dart legs sewn together are equal by construction.
      const std::vector<int> loop = boundary_loop(P.mesh.faces, int(P.param.rows()), 0);
      std::vector<LengthConstraint> lengths;
      for (const std::string& name : names) {
        LengthConstraint c;
        double l3 = 0;
        for (std::size_t i = 0; i < loop.size(); ++i) {
          const int a = loop[i], b = loop[(i + 1) % loop.size()];
          if (!has_tag(bp.tags[a], name) || !has_tag(bp.tags[b], name)) continue;
          c.edges.push_back({a, b});
          l3 += (P.mesh.vertices.row(a) - P.mesh.vertices.row(b)).norm();
        }
        c.length_mm = l3;
        if (!c.edges.empty()) lengths.push_back(std::move(c));
      }
      const FlattenResult fr = flatten_piece(
          P.mesh, P.flat.rows() == P.param.rows() ? P.flat : P.param, flatten, lengths);
      P.flat = fr.uv;
      P.strain = fr.strain;
    };
    flatten_now();
    for (const auto& pair : spec.darts) {
      if (P.strain.max <= opts_.strain_limit && P.strain.rms <= opts_.strain_rms_limit &&
          P.strain.area_change <= opts_.area_change_limit)
        break;
      if (std::any_of(pair.begin(), pair.end(),
                      [&](const PieceSpec::DartSpec& d) { return dart_line(P, d).empty(); }))
        continue;
      for (const auto& d : pair) cut_dart(bp, d, names);
      flatten_now();
    }
    // Dong & Yuan: darts where the strain would exceed the limit. Where the
    // planned darts are not enough, a slit runs from the boundary along mesh
    // edges to the most strained vertex (and its mirror image on a symmetric
    // piece), and the piece is flattened again.
    // A cut is kept when it lowers the piece's excess over the limits (summed
    // over the three figures) by 5%; one that does not is undone, and the next
    // most strained region (away from the apexes tried) is tried instead, up to
    // kAutoDartTries times, so one slit that opens the wrong way (raising the
    // largest strain while lowering the RMS) neither stays nor ends the search.
    std::vector<Vec3> tried;  // apexes whose slits did not help, on the surface
    for (int k = 0; k < opts_.max_auto_darts; ++k) {
      const double excess_before = limit_excess(P.strain);
      if (excess_before <= 0) break;
      bool kept = false;
      for (int attempt = 0; attempt < kAutoDartTries + kNearDartTries && !kept; ++attempt) {
        const BuiltPiece before = bp;
        const std::vector<std::string> names_before = names;
        Vec3 apex_at;
        // Deep apexes first; then, where the strain sits close to the edge (under
        // the armhole), shorter darts.
        const bool deep = attempt < kAutoDartTries;
        if (!auto_dart(bp, spec, names, tried, deep ? 2.5 : 1.5, apex_at)) {
          if (!deep) break;
          attempt = kAutoDartTries - 1;  // no deep apex left: on to the shorter darts
          continue;
        }
        flatten_now();
        kept = limit_excess(P.strain) < 0.95 * excess_before;
        if (!kept) {
          bp = before, names = names_before;
          tried.push_back(apex_at);
        }
      }
      if (!kept) break;
    }
    P.boundary = boundary_loop(P.mesh.faces, int(P.param.rows()), 0);
    SARTOR_ASSERT(!P.boundary.empty(), spec.name + ": no boundary loop");
    orient_pattern(P, spec);
    rebuild_segments(bp, names);
    for (Dart& d : P.darts) {
      // Intake: the gap between the two legs at the edge.
      const BoundarySegment* a = nullptr;
      const BoundarySegment* b = nullptr;
      for (const auto& s : P.segments) {
        if (s.name == d.name + "_a") a = &s;
        if (s.name == d.name + "_b") b = &s;
      }
      if (a && b && a->vertices.size() >= 2 && b->vertices.size() >= 2) {
        auto edge_end = [&](const BoundarySegment* s) {
          for (const auto& t : bp.tags[s->vertices.front()])
            if (t.rfind("dart_", 0) != 0) return s->vertices.front();
          return s->vertices.back();
        };
        d.intake_mm = (P.flat.row(edge_end(a)) - P.flat.row(edge_end(b))).norm();
        d.length_mm = a->length_3d;
      }
    }
    finish_outline(bp);
    return P;
  }

  // The measurement rows (bust, waist, hip) as edges of the piece's mesh: each
  // two neighbouring points of a row, where the segment between them lies inside
  // the piece. Without them a triangle could span the bust row from a row the
  // hanging cloth moved out, and the garment's girth there would grow.
  std::vector<std::pair<int, int>> row_segments(const Points2& boundary,
                                                const Points2& interior) const {
    const int nb = int(boundary.rows()), n = nb + int(interior.rows());
    auto at = [&](int i) -> Vec2 {
      return i < nb ? Vec2(boundary.row(i).transpose()) : Vec2(interior.row(i - nb).transpose());
    };
    auto crosses_boundary = [&](const Vec2& a, const Vec2& b) {
      for (int i = 0; i < nb; ++i)
        if (segments_cross(a, b, boundary.row(i).transpose(),
                           boundary.row((i + 1) % nb).transpose()))
          return true;
      return false;
    };
    std::vector<std::pair<int, int>> out;
    for (int k = 0; k < int(S_.V.size()); ++k) {
      if (!S_.rows[k].locked) continue;
      std::vector<int> on;
      for (int i = 0; i < n; ++i)
        if (std::abs(at(i).y() - S_.V[k]) < 1e-9) on.push_back(i);
      std::sort(on.begin(), on.end(), [&](int a, int b) { return at(a).x() < at(b).x(); });
      for (std::size_t i = 0; i + 1 < on.size(); ++i) {
        const int a = on[i], b = on[i + 1];
        if (a < nb && b < nb && (std::abs(a - b) == 1 || std::abs(a - b) == nb - 1)) continue;
        const Vec2 pa = at(a), pb = at(b);
        if ((pb - pa).norm() > 1.5 * S_.cs) continue;  // a gap in the row
        if (!point_in_polygon(boundary, 0.5 * (pa + pb)) || crosses_boundary(pa, pb)) continue;
        out.emplace_back(a, b);
      }
    }
    return out;
  }

  // Every piece, on opts_.jobs threads (the pieces are independent: each is
  // triangulated, flattened and darted on its own). The first failing piece,
  // in the specs' order, is the one reported.
  //
  // The darts a piece gets depend on its first flattenings, so a piece left
  // over a limit (or with folded triangles) is built again with other numbers
  // of minimax rounds (kRetryMinimaxRounds, in order, until one meets the
  // limits), and the pattern least over them is kept; folded triangles count
  // first (a pattern that overlaps itself). Any one number for all pieces is
  // worse: 5 rounds put 36 of 6,240 pieces of 24 bench seeds over a limit
  // instead of 10; as a retry, 0.
  //
  // A thread with no piece left to start builds, ahead of need, the next retry
  // of a piece still being built, and a retry left needless by an earlier one
  // that met the limits stops at its next flattening. Seed 89's fourth woman:
  // her skirt's back (19 darts) took 0.7 s and then its retry 1.3 s, while the
  // other thread had finished the front in 0.3 s; her skirt took 1.6-2.1 s and
  // her dress 2.1-2.4 s, now 1.6-1.8 and 1.6-1.9 s. The pattern kept is the
  // one the retries in order would keep.
  std::vector<GarmentPiece> build_pieces(const std::vector<PieceSpec>& specs) const {
    const int n = int(specs.size());
    std::vector<FlattenOptions> tries{opts_.flatten};
    for (int rounds : kRetryMinimaxRounds)
      if (rounds != opts_.flatten.minimax_rounds) {
        tries.push_back(opts_.flatten);
        tries.back().minimax_rounds = rounds;
      }
    const int m = int(tries.size());
    enum class State { free, running, done };
    std::vector<std::vector<State>> state(n, std::vector<State>(m, State::free));
    std::vector<std::vector<std::optional<GarmentPiece>>> built(
        n, std::vector<std::optional<GarmentPiece>>(m));
    std::vector<std::exception_ptr> error(n);
    std::deque<std::atomic<bool>> cancel(std::size_t(n) * m);  // [piece * m + try]
    auto clean = [&](const FlattenStrain& st) { return limit_excess(st) <= 0 && st.folded == 0; };
    auto worse = [&](const FlattenStrain& a, const FlattenStrain& b) {
      return std::pair(a.folded, limit_excess(a)) > std::pair(b.folded, limit_excess(b));
    };
    // The try a piece keeps among those built so far, in order, and whether it
    // is final (met the limits, or every try is built).
    auto kept = [&](int i, bool* final) {
      int best = -1;
      for (int c = 0; c < m; ++c) {
        if (state[i][c] != State::done) {
          *final = false;
          return best;
        }
        if (best < 0 || worse(built[i][best]->strain, built[i][c]->strain)) best = c;
        if (clean(built[i][best]->strain)) break;
      }
      *final = true;
      return best;
    };
    std::mutex mutex;
    std::condition_variable changed;
    int running = 0;
    // The next try to build: the first one a piece needs (every earlier one
    // built and none met the limits), else the first not started after one
    // being built.
    auto pick = [&](int* piece, int* attempt) {
      int ahead_piece = -1, ahead_try = -1;
      for (int i = 0; i < n; ++i) {
        if (error[i]) continue;
        int best = -1;
        bool needed = true;
        for (int c = 0; c < m; ++c) {
          if (best >= 0 && clean(built[i][best]->strain)) break;
          if (state[i][c] == State::free) {
            if (needed) {
              *piece = i, *attempt = c;
              return true;
            }
            if (ahead_piece < 0) ahead_piece = i, ahead_try = c;
            break;
          }
          if (state[i][c] == State::running) {
            needed = false;
            continue;
          }
          if (best < 0 || worse(built[i][best]->strain, built[i][c]->strain)) best = c;
        }
      }
      if (ahead_piece < 0) return false;
      *piece = ahead_piece, *attempt = ahead_try;
      return true;
    };
    auto work = [&]() {
      std::unique_lock lock(mutex);
      for (;;) {
        int i = -1, c = -1;
        if (!pick(&i, &c)) {
          if (running == 0) return;
          changed.wait(lock);
          continue;
        }
        state[i][c] = State::running, ++running;
        lock.unlock();
        std::optional<GarmentPiece> piece;
        std::exception_ptr failed;
        try {
          piece = build_piece(specs[i], tries[c], &cancel[std::size_t(i) * m + c]);
        } catch (const Cancelled&) {
        } catch (...) {
          failed = std::current_exception();
        }
        lock.lock();
        // A try that met the limits makes the later ones of its piece needless.
        if (piece && clean(piece->strain))
          for (int later = c + 1; later < m; ++later) cancel[std::size_t(i) * m + later] = true;
        built[i][c] = std::move(piece), state[i][c] = State::done, --running;
        if (failed && !error[i]) error[i] = failed;
        changed.notify_all();
      }
    };
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const int threads = std::clamp(opts_.jobs > 0 ? opts_.jobs : int(hw), 1, std::max(n, 1));
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    for (const auto& e : error)
      if (e) std::rethrow_exception(e);
    std::vector<GarmentPiece> out(n);
    for (int i = 0; i < n; ++i) {
      bool final = false;
      const int best = kept(i, &final);
      SARTOR_ASSERT(final && best >= 0, specs[i].name + ": a try was not built");
      out[i] = std::move(*built[i][best]);
    }
    return out;
  }

  // The vertices a dart's slit runs through, from its edge vertex on; empty when
  // the piece has no edge vertex or no line of vertices there (then the dart
  // does not fit this body, e.g. a bust level above the garment's armhole).
  std::vector<int> dart_line(const GarmentPiece& P, const PieceSpec::DartSpec& d) const {
    const double tol = 1e-6 * S_.cs;
    const bool upward = d.v_apex > d.v_edge;
    const int line = d.along_row ? 1 : 0, run = 1 - line;
    std::vector<int> col;
    for (int v = 0; v < P.param.rows(); ++v) {
      if (std::abs(P.param(v, line) - d.u) > tol) continue;
      const double vv = P.param(v, run);
      if (upward ? (vv >= d.v_edge - tol) : (vv <= d.v_edge + tol)) col.push_back(v);
    }
    std::sort(col.begin(), col.end(), [&](int a, int b) {
      return upward ? P.param(a, run) < P.param(b, run) : P.param(a, run) > P.param(b, run);
    });
    if (col.size() < 3 || std::abs(P.param(col[0], run) - d.v_edge) > tol) return {};
    // The slit must run along mesh edges up to its apex.
    std::set<std::pair<int, int>> edges;
    for (int f = 0; f < P.mesh.faces.rows(); ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = P.mesh.faces(f, e), b = P.mesh.faces(f, (e + 1) % 3);
        edges.insert({std::min(a, b), std::max(a, b)});
      }
    for (std::size_t i = 0; i + 1 < col.size(); ++i) {
      if (!edges.count({std::min(col[i], col[i + 1]), std::max(col[i], col[i + 1])})) return {};
      if (upward ? P.param(col[i + 1], run) >= d.v_apex : P.param(col[i + 1], run) <= d.v_apex)
        break;
    }
    return col;
  }

  void cut_dart(BuiltPiece& bp, const PieceSpec::DartSpec& d,
                std::vector<std::string>& names) const {
    GarmentPiece& P = bp.piece;
    const double tol = 1e-6 * S_.cs;
    const bool upward = d.v_apex > d.v_edge;
    // Along a column the line is U = d.u and the slit runs in V; along a row the
    // other way round.
    const int line = d.along_row ? 1 : 0, run = 1 - line;
    std::vector<int> col;
    for (int v = 0; v < P.param.rows(); ++v) {
      if (std::abs(P.param(v, line) - d.u) > tol) continue;
      const double vv = P.param(v, run);
      if (upward ? (vv >= d.v_edge - tol) : (vv <= d.v_edge + tol)) col.push_back(v);
    }
    std::sort(col.begin(), col.end(), [&](int a, int b) {
      return upward ? P.param(a, run) < P.param(b, run) : P.param(a, run) > P.param(b, run);
    });
    if (col.size() < 3 || std::abs(P.param(col[0], run) - d.v_edge) > tol)
      throw SolverError(fmt::format(
          "garment piece {}: dart {} finds no line of vertices ({} on the line, first at {:.2f}, "
          "edge at {:.2f})",
          P.name, d.name, col.size(), col.empty() ? 0.0 : P.param(col[0], run), d.v_edge));
    std::size_t apex = 1;
    while (apex + 1 < col.size() &&
           (upward ? P.param(col[apex], run) < d.v_apex : P.param(col[apex], run) > d.v_apex))
      ++apex;
    // The slit must run along mesh edges.
    std::set<std::pair<int, int>> edges;
    for (int f = 0; f < P.mesh.faces.rows(); ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = P.mesh.faces(f, e), b = P.mesh.faces(f, (e + 1) % 3);
        edges.insert({std::min(a, b), std::max(a, b)});
      }
    for (std::size_t i = 0; i < apex; ++i)
      if (!edges.count({std::min(col[i], col[i + 1]), std::max(col[i], col[i + 1])}))
        throw SolverError("garment piece " + P.name + ": dart " + d.name +
                          " does not follow mesh edges");
    const std::string ta = d.name + "_a", tb = d.name + "_b";
    std::map<int, int> dup;
    const int nv = int(P.param.rows());
    P.param.conservativeResize(nv + int(apex), 2);
    const bool warm = P.flat.rows() == nv;  // the next flattening starts from this one
    if (warm) P.flat.conservativeResize(nv + int(apex), 2);
    P.mesh.vertices.conservativeResize(nv + int(apex), 3);
    for (std::size_t i = 0; i < apex; ++i) {
      const int v = col[i], w = nv + int(i);
      dup[v] = w;
      P.param.row(w) = P.param.row(v);
      if (warm) P.flat.row(w) = P.flat.row(v);
      P.mesh.vertices.row(w) = P.mesh.vertices.row(v);
      Tags t = i == 0 ? bp.tags[v] : Tags{};
      t.push_back(tb);
      bp.tags.push_back(t);
      bp.tags[v].push_back(ta);
    }
    bp.tags[col[apex]].push_back(ta);
    bp.tags[col[apex]].push_back(tb);
    for (int f = 0; f < P.mesh.faces.rows(); ++f) {
      Vec2 c = Vec2::Zero();
      bool touches = false;
      for (int e = 0; e < 3; ++e) {
        c += P.param.row(P.mesh.faces(f, e)).transpose() / 3;
        touches = touches || dup.count(P.mesh.faces(f, e));
      }
      if (!touches || c[line] < d.u) continue;
      for (int e = 0; e < 3; ++e)
        if (auto it = dup.find(P.mesh.faces(f, e)); it != dup.end())
          P.mesh.faces(f, e) = it->second;
    }
    names.push_back(ta), names.push_back(tb);
    P.darts.push_back({d.name, d.along_row ? d.v_edge : d.u, 0, 0});
  }

  // Edge strain |l2D / l3D - 1| averaged (RMS) over each vertex's edges.
  std::vector<double> vertex_strain(const GarmentPiece& P) const {
    const int nv = int(P.mesh.vertices.rows());
    std::vector<double> sum(nv, 0);
    std::vector<int> cnt(nv, 0);
    for (int f = 0; f < P.mesh.faces.rows(); ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = P.mesh.faces(f, e), b = P.mesh.faces(f, (e + 1) % 3);
        const double l3 = (P.mesh.vertices.row(a) - P.mesh.vertices.row(b)).norm();
        const double eps = (P.flat.row(a) - P.flat.row(b)).norm() / std::max(l3, 1e-12) - 1;
        sum[a] += eps * eps, sum[b] += eps * eps, ++cnt[a], ++cnt[b];
      }
    for (int v = 0; v < nv; ++v) sum[v] = cnt[v] ? std::sqrt(sum[v] / cnt[v]) : 0;
    return sum;
  }

  static constexpr int kRetryMinimaxRounds[] = {5, 4, 6};  // see build_pieces
  static constexpr double kRowGap = 0.25;   // rows closer than this (spacings) give no points
  static constexpr int kAutoDartTries = 5;  // regions tried for one automatic dart
  static constexpr int kNearDartTries = 3;  // then regions nearer the edge (shorter darts)

  // How far a pattern is over the limits: the sum of each figure's excess over
  // its limit, relative to the limit (0 when all three are met).
  double limit_excess(const FlattenStrain& s) const {
    return std::max(0.0, s.rms / opts_.strain_rms_limit - 1) +
           std::max(0.0, s.max / opts_.strain_limit - 1) +
           std::max(0.0, s.area_change / opts_.area_change_limit - 1);
  }

  // One automatic dart (two on a symmetric piece) towards the most strained
  // vertex at least two grid spacings away from every apex in `tried`; false
  // when none fits. `apex_at` is where its (first) apex lies on the surface.
  bool auto_dart(BuiltPiece& bp, const PieceSpec& spec, std::vector<std::string>& names,
                 const std::vector<Vec3>& tried, double depth_spacings, Vec3& apex_at) const {
    GarmentPiece& P = bp.piece;
    const int nv = int(P.mesh.vertices.rows());
    std::vector<char> on_boundary(nv, 0);  // ends of open edges (darts cut so far included)
    {
      std::map<std::pair<int, int>, int> count;
      for (int f = 0; f < P.mesh.faces.rows(); ++f)
        for (int e = 0; e < 3; ++e) {
          const int a = P.mesh.faces(f, e), b = P.mesh.faces(f, (e + 1) % 3);
          ++count[{std::min(a, b), std::max(a, b)}];
        }
      for (const auto& [e, c] : count)
        if (c == 1) on_boundary[e.first] = on_boundary[e.second] = 1;
    }
    // The strain smoothed over each vertex's neighbours, and the distance to the
    // boundary: a dart's apex lies inside (2.5 grid spacings in), where the
    // strain is highest, so the slit opens a region and not one triangle.
    std::vector<std::vector<int>> adj(nv);
    for (int f = 0; f < P.mesh.faces.rows(); ++f)
      for (int e = 0; e < 3; ++e) adj[P.mesh.faces(f, e)].push_back(P.mesh.faces(f, (e + 1) % 3));
    const std::vector<double> raw = vertex_strain(P);
    std::vector<double> score(nv, 0);
    for (int v = 0; v < nv; ++v) {
      double s = raw[v];
      for (int w : adj[v]) s += raw[w];
      score[v] = s / double(1 + adj[v].size());
    }
    // Distance along edges to the boundary (multi-source Dijkstra).
    std::vector<double> depth(nv, 1e300);
    using Item = std::pair<double, int>;
    std::vector<Item> heap;
    for (int v = 0; v < nv; ++v)
      if (on_boundary[v]) depth[v] = 0, heap.push_back({0.0, v});
    std::make_heap(heap.begin(), heap.end(), std::greater<>());
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), std::greater<>());
      const auto [d, v] = heap.back();
      heap.pop_back();
      if (d > depth[v]) continue;
      for (int w : adj[v]) {
        const double nd = d + (P.mesh.vertices.row(v) - P.mesh.vertices.row(w)).norm();
        if (nd < depth[w]) {
          depth[w] = nd;
          heap.push_back({nd, w});
          std::push_heap(heap.begin(), heap.end(), std::greater<>());
        }
      }
    }
    const double min_depth = depth_spacings * opts_.grid_spacing_mm;  // a dart at least this long
    int apex = -1;
    const double away = 2 * opts_.grid_spacing_mm;
    auto untried = [&](int v) {
      for (const Vec3& t : tried)
        if ((P.mesh.vertices.row(v).transpose() - t).norm() < away) return false;
      return true;
    };
    for (int v = 0; v < nv; ++v)
      if (depth[v] >= min_depth && (apex < 0 || score[v] > score[apex]) && untried(v)) apex = v;
    if (apex < 0) return false;
    apex_at = P.mesh.vertices.row(apex).transpose();
    std::vector<int> apexes{apex};
    if (spec.mirrored) {
      const Vec2 m(2 * spec.centre_u - P.param(apex, 0), P.param(apex, 1));
      int best = -1;
      for (int v = 0; v < nv; ++v)
        if (depth[v] >= min_depth && v != apex &&
            (best < 0 ||
             (P.param.row(v).transpose() - m).norm() < (P.param.row(best).transpose() - m).norm()))
          best = v;
      if (best >= 0 && (P.param.row(best).transpose() - m).norm() > 0.5 * S_.cs &&
          std::abs(P.param(apex, 0) - spec.centre_u) > S_.cs)
        apexes.push_back(best);
    }
    bool any = false;
    for (int a : apexes) {
      const std::string name = fmt::format("dart_auto_{}", P.darts.size() + 1);
      any = cut_slit(bp, a, name, names) || any;
    }
    return any;
  }

  // Cut the piece along the shortest path (in 3D) from a plain boundary vertex
  // (on one seam, not a corner, not a dart) through interior vertices to `apex`.
  bool cut_slit(BuiltPiece& bp, int apex, const std::string& name,
                std::vector<std::string>& names) const {
    GarmentPiece& P = bp.piece;
    const int nv = int(P.mesh.vertices.rows()), nf = int(P.mesh.faces.rows());
    std::map<std::pair<int, int>, std::vector<int>> edge_faces;
    for (int f = 0; f < nf; ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = P.mesh.faces(f, e), b = P.mesh.faces(f, (e + 1) % 3);
        edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
      }
    std::vector<char> on_boundary(nv, 0);
    std::vector<std::vector<int>> adj(nv);
    for (const auto& [e, fs] : edge_faces) {
      if (fs.size() == 1) on_boundary[e.first] = on_boundary[e.second] = 1;
      adj[e.first].push_back(e.second), adj[e.second].push_back(e.first);
    }
    if (on_boundary[apex]) return false;
    auto plain_start = [&](int v) {
      if (!on_boundary[v] || bp.tags[v].size() != 1 || bp.tags[v][0].rfind("dart_", 0) == 0)
        return false;
      // Both boundary neighbours on the same seam: not next to a corner.
      for (int w : adj[v])
        if (on_boundary[w] && edge_faces.at({std::min(v, w), std::max(v, w)}).size() == 1 &&
            (bp.tags[w].size() != 1 || bp.tags[w][0] != bp.tags[v][0]))
          return false;
      return true;
    };
    // Dijkstra from the apex; interior vertices relax, plain boundary vertices end.
    std::vector<double> dist(nv, 1e300);
    std::vector<int> prev(nv, -1);
    using Item = std::pair<double, int>;
    std::vector<Item> heap{{0.0, apex}};
    dist[apex] = 0;
    int start = -1;
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), std::greater<>());
      const auto [d, v] = heap.back();
      heap.pop_back();
      if (d > dist[v]) continue;
      if (on_boundary[v]) {
        start = v;
        break;
      }
      for (int w : adj[v]) {
        if (on_boundary[w] && !plain_start(w)) continue;
        const double nd = d + (P.mesh.vertices.row(v) - P.mesh.vertices.row(w)).norm();
        if (nd < dist[w]) {
          dist[w] = nd, prev[w] = v;
          heap.push_back({nd, w});
          std::push_heap(heap.begin(), heap.end(), std::greater<>());
        }
      }
    }
    if (start < 0) return false;
    std::vector<int> path;  // start ... apex
    for (int v = start; v >= 0; v = prev[v]) path.push_back(v);
    if (path.size() < 3) return false;
    // Faces on the left of the directed path take the duplicated vertices: the
    // faces round the cut vertices, joined across edges that are not the path.
    const std::set<int> cut(path.begin(), path.end() - 1);
    std::set<std::pair<int, int>> path_edges;
    for (std::size_t i = 0; i + 1 < path.size(); ++i)
      path_edges.insert({std::min(path[i], path[i + 1]), std::max(path[i], path[i + 1])});
    std::vector<int> parent(nf, -1);
    std::function<int(int)> find = [&](int x) {
      return parent[x] == x ? x : parent[x] = find(parent[x]);
    };
    for (int f = 0; f < nf; ++f)
      for (int e = 0; e < 3; ++e)
        if (cut.count(P.mesh.faces(f, e))) parent[f] = f;
    for (const auto& [e, fs] : edge_faces) {
      if (fs.size() != 2 || path_edges.count(e) || !(cut.count(e.first) || cut.count(e.second)))
        continue;
      parent[find(fs[0])] = find(fs[1]);
    }
    int left = -1, right = -1;
    for (int f : edge_faces.at({std::min(path[0], path[1]), std::max(path[0], path[1])}))
      for (int e = 0; e < 3; ++e)
        if (P.mesh.faces(f, e) == path[0])
          (P.mesh.faces(f, (e + 1) % 3) == path[1] ? left : right) = f;
    if (left < 0 || right < 0 || find(left) == find(right)) return false;
    const int side = find(left);
    const int n_new = int(path.size()) - 1;
    const bool warm = P.flat.rows() == nv;
    P.param.conservativeResize(nv + n_new, 2);
    P.mesh.vertices.conservativeResize(nv + n_new, 3);
    if (warm) P.flat.conservativeResize(nv + n_new, 2);
    std::map<int, int> dup;
    const std::string ta = name + "_a", tb = name + "_b";
    for (int i = 0; i < n_new; ++i) {
      const int v = path[i], w = nv + i;
      dup[v] = w;
      P.param.row(w) = P.param.row(v);
      P.mesh.vertices.row(w) = P.mesh.vertices.row(v);
      if (warm) P.flat.row(w) = P.flat.row(v);
      Tags t = i == 0 ? bp.tags[v] : Tags{};
      t.push_back(tb);
      bp.tags.push_back(t);
      bp.tags[v].push_back(ta);
    }
    bp.tags[apex].push_back(ta), bp.tags[apex].push_back(tb);
    for (int f = 0; f < nf; ++f) {
      if (parent[f] < 0 || find(f) != side) continue;
      for (int e = 0; e < 3; ++e)
        if (auto it = dup.find(P.mesh.faces(f, e)); it != dup.end())
          P.mesh.faces(f, e) = it->second;
    }
    names.push_back(ta), names.push_back(tb);
    P.darts.push_back({name, P.param(start, 0), 0, 0});
    return true;
  }

  // Grain along +y: the pattern turned so the cloth's vertical (V) runs up.
  void orient_pattern(GarmentPiece& P, const PieceSpec& spec) const {
    (void)spec;
    Vec2 up = Vec2::Zero();
    for (int f = 0; f < P.mesh.faces.rows(); ++f) {
      const int a = P.mesh.faces(f, 0), b = P.mesh.faces(f, 1), c = P.mesh.faces(f, 2);
      Eigen::Matrix2d Pm, Um;
      Pm << (P.param.row(b) - P.param.row(a)).transpose(),
          (P.param.row(c) - P.param.row(a)).transpose();
      Um << (P.flat.row(b) - P.flat.row(a)).transpose(),
          (P.flat.row(c) - P.flat.row(a)).transpose();
      const double area = std::abs(Pm.determinant());
      if (area < 1e-12) continue;
      up += area * (Um * Pm.inverse()).col(1);
    }
    const double ang = kPi / 2 - std::atan2(up.y(), up.x());
    Eigen::Matrix2d rot;
    rot << std::cos(ang), -std::sin(ang), std::sin(ang), std::cos(ang);
    Points2 flat = (P.flat * rot.transpose()).eval();
    const Vec2 lo = flat.colwise().minCoeff().transpose();
    flat.rowwise() -= lo.transpose();
    P.flat = flat;
  }

  // Cut line, grain line and notches on the pattern.
  void finish_outline(BuiltPiece& bp) const {
    GarmentPiece& P = bp.piece;
    const double sa = opts_.seam_allowance_mm;
    auto is_dart_only = [&](int v) {
      for (const auto& t : bp.tags[v])
        if (t.rfind("dart_", 0) != 0) return false;
      return !bp.tags[v].empty();
    };
    std::vector<Vec2> sew;
    for (int v : P.boundary)
      if (!is_dart_only(v)) sew.push_back(P.flat.row(v).transpose());
    const int n = int(sew.size());
    auto edge_normal = [](const Vec2& a, const Vec2& b) {
      const Vec2 d = (b - a).normalized();
      return Vec2(d.y(), -d.x());
    };
    P.cut_line.resize(n, 2);
    for (int i = 0; i < n; ++i) {
      const Vec2 n0 = edge_normal(sew[(i + n - 1) % n], sew[i]),
                 n1 = edge_normal(sew[i], sew[(i + 1) % n]);
      Vec2 m = n0 + n1;
      if (m.norm() < 1e-9) m = n1;
      m.normalize();
      const double c = std::max(m.dot(n1), 1.0 / 3);
      P.cut_line.row(i) = (sew[i] + m * (sa / c)).transpose();
    }
    // Grain: through the middle of the piece, along +y, 60% of its height.
    const Vec2 lo = P.flat.colwise().minCoeff().transpose(),
               hi = P.flat.colwise().maxCoeff().transpose();
    const double x = 0.5 * (lo.x() + hi.x());
    P.grain = {Vec2(x, lo.y() + 0.2 * (hi.y() - lo.y())),
               Vec2(x, lo.y() + 0.8 * (hi.y() - lo.y()))};
    // Notches: the middle of every seam segment, and the legs of each dart.
    const double depth = std::min(6.0, sa);
    auto notch_at = [&](const Vec2& p, const Vec2& nrm) {
      P.notches.push_back({p + nrm * sa, p + nrm * (sa - depth)});
    };
    for (const auto& s : P.segments) {
      if (s.vertices.size() < 2 || s.name.rfind("dart_", 0) == 0 ||
          s.name.rfind("neckline", 0) == 0 || s.name.rfind("armhole", 0) == 0 ||
          (s.name == "hem" && P.name.rfind("skirt", 0) == 0))
        continue;
      double half = 0.5 * s.length_2d, acc = 0;
      for (std::size_t i = 0; i + 1 < s.vertices.size(); ++i) {
        const Vec2 a = P.flat.row(s.vertices[i]).transpose(),
                   b = P.flat.row(s.vertices[i + 1]).transpose();
        const double l = (b - a).norm();
        if (l < 1e-9) continue;
        if (acc + l >= half) {
          notch_at(a + (b - a) * ((half - acc) / l), edge_normal(a, b));
          break;
        }
        acc += l;
      }
    }
    for (const auto& s : P.segments) {
      if (s.name.rfind("dart_", 0) != 0 || s.vertices.size() < 2) continue;
      // The leg's end on the piece's edge (the vertex that also has an edge tag).
      const bool first_on_edge = !is_dart_only(s.vertices.front());
      const int v = first_on_edge ? s.vertices.front() : s.vertices.back();
      const int w = first_on_edge ? s.vertices[1] : s.vertices[s.vertices.size() - 2];
      const Vec2 p = P.flat.row(v).transpose(),
                 along = (p - P.flat.row(w).transpose()).normalized();
      notch_at(p, along);
    }
  }

  // Weld the pieces where their seams meet (identical points on the surface).
  void stitch(Garment& g) const {
    std::map<std::array<long long, 3>, int> index;
    std::vector<Vec3> verts;
    std::vector<std::array<int, 3>> faces;
    for (const auto& p : g.pieces) {
      std::vector<int> remap(p.mesh.vertices.rows());
      for (int v = 0; v < p.mesh.vertices.rows(); ++v) {
        const Vec3 x = p.mesh.vertices.row(v).transpose();
        const std::array<long long, 3> key{std::llround(x.x() * 1e4), std::llround(x.y() * 1e4),
                                           std::llround(x.z() * 1e4)};
        auto [it, fresh] = index.emplace(key, int(verts.size()));
        if (fresh) verts.push_back(x);
        remap[v] = it->second;
      }
      for (int f = 0; f < p.mesh.faces.rows(); ++f)
        faces.push_back(
            {remap[p.mesh.faces(f, 0)], remap[p.mesh.faces(f, 1)], remap[p.mesh.faces(f, 2)]});
    }
    g.stitched.vertices.resize(verts.size(), 3);
    for (std::size_t i = 0; i < verts.size(); ++i)
      g.stitched.vertices.row(i) = verts[i].transpose();
    g.stitched.faces.resize(faces.size(), 3);
    for (std::size_t i = 0; i < faces.size(); ++i)
      g.stitched.faces.row(i) << faces[i][0], faces[i][1], faces[i][2];
    // Open edges form the garment's openings; count their loops.
    std::map<std::pair<int, int>, int> count;
    for (const auto& f : faces)
      for (int e = 0; e < 3; ++e)
        ++count[{std::min(f[e], f[(e + 1) % 3]), std::max(f[e], f[(e + 1) % 3])}];
    std::vector<int> parent(verts.size());
    for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = int(i);
    std::function<int(int)> find = [&](int x) {
      return parent[x] == x ? x : parent[x] = find(parent[x]);
    };
    std::set<int> on_boundary;
    for (const auto& [e, c] : count)
      if (c == 1) {
        on_boundary.insert(e.first), on_boundary.insert(e.second);
        parent[find(e.first)] = find(e.second);
      }
    std::set<int> roots;
    for (int v : on_boundary) roots.insert(find(v));
    g.stitched_boundary_loops = int(roots.size());
  }

  GarmentOptions opts_;
  BodyRings rings_;
  BodyMeasurement meas_;
  Levels L_{};
  Surface S_;
  double armhole_half_columns_ = 4;
  // Rows of the yoke seams, fixed when the cloth is hung from them.
  int yoke_k_front_ = -1, yoke_k_back_ = -1;
  std::vector<char> point_rows_;  // [row]: gives pieces interior points (rows_for_points)
  mutable double w_ = 0;          // half width of a shoulder piece at the neck, set by left_curves
  ArmholeShape armhole_{};        // set by fit_armhole
};

void validate(const GarmentOptions& o) {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw InvalidInputError("garment options: violated constraint " + what);
  };
  need(o.ease.bust >= 0 && o.ease.bust <= 400, "0 <= ease.bust <= 400 mm");
  need(o.ease.waist >= 0 && o.ease.waist <= 400, "0 <= ease.waist <= 400 mm");
  need(o.ease.hip >= 0 && o.ease.hip <= 400, "0 <= ease.hip <= 400 mm");
  need(o.seam_allowance_mm >= 0 && o.seam_allowance_mm <= 50, "0 <= seam_allowance <= 50 mm");
  need(o.grid_spacing_mm >= 4 && o.grid_spacing_mm <= 40, "4 <= grid_spacing <= 40 mm");
  need(o.armhole_drop_mm >= 0 && o.armhole_drop_mm <= 80, "0 <= armhole_drop <= 80 mm");
  need(o.front_neck_drop_mm >= 0 && o.front_neck_drop_mm <= 120, "0 <= front_neck_drop <= 120 mm");
  need(o.back_neck_drop_mm >= 0 && o.back_neck_drop_mm <= 60, "0 <= back_neck_drop <= 60 mm");
  need(o.skirt_length_mm >= 0, "skirt_length >= 0 mm");
  need(o.strain_limit > 0 && o.strain_rms_limit > 0 && o.area_change_limit > 0,
       "strain limits > 0");
  need(o.yoke_front_level >= 0 && o.yoke_front_level <= 1, "0 <= yoke_front_level <= 1");
  need(o.yoke_back_level >= 0 && o.yoke_back_level <= 1, "0 <= yoke_back_level <= 1");
  need(o.max_auto_darts >= 0 && o.max_auto_darts <= 20, "0 <= max_auto_darts <= 20");
  need(o.flatten.iterations >= 1, "flatten.iterations >= 1");
}

}  // namespace

Garment make_garment(const FeatureModel& model, const GarmentOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(opts);
  validate_model(BodyTemplate::builtin().topology(), model);
  GarmentBuilder builder(model, opts);
  Garment g = builder.build();
  g.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return g;
}

std::string Garment::brief_report() const {
  std::string s =
      fmt::format("{} garment: {} pieces, {:.2f} s\n", to_string(type), pieces.size(), seconds);
  for (const auto& p : pieces)
    s += fmt::format(
        "  {:<16} {:5d} vertices {:5d} triangles, {} darts, strain rms {:.2f}% max {:.2f}%, area "
        "{:+.2f}%\n",
        p.name, int(p.mesh.vertices.rows()), int(p.mesh.faces.rows()), p.darts.size(),
        100 * p.strain.rms, 100 * p.strain.max, 100 * p.strain.area_change);
  for (const auto& m : seams)
    s += fmt::format("  seam {}.{} / {}.{}: {:.2f} / {:.2f} mm\n", m.piece_a, m.segment_a,
                     m.piece_b, m.segment_b, m.length_a, m.length_b);
  for (const auto& c : girths)
    s += fmt::format("  {} girth: body {:.1f} + ease {:.1f} = {:.1f}, garment {:.1f} mm\n", c.level,
                     c.body, c.ease, c.body + c.ease, c.garment);
  return s;
}

}  // namespace sartor::modeling
