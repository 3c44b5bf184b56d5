#include "modeling/scan/fit_body.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <set>
#include <span>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::modeling {
namespace {

constexpr double kPi = M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The lowest crotch height taken, as a share of the height.
constexpr double kMinCrotchShare = 0.38;
constexpr double kDefaultCrotchShare = 0.481;
// The hip (buttock) level when no rule finds it (§8): ANSUR II's mean buttock
// height over stature, both sexes weighted by their numbers.
constexpr double kDefaultHipShare = 0.508;

// ---- the cloud, bucketed by height --------------------------------------------

// Points bucketed by whole millimetres of height (a counting sort), so a slab
// touches only the points of its height range. A copy of the points in bucket
// order makes that pass a sequential read (through the index into the
// caller's matrix it was a random one: a fifth of process_scan's time went to
// slab()).
//
// A sparse scan (fewer than kDenseScanPoints: a scanner of lower resolution,
// or a decimated file) spaces its points further apart, by `sparsity()` times
// those of a dense one. Every rule was tuned on dense scans (our scanner's
// 400,000 points, the MakeHuman scans' 380,000): on a sparse one its slabs
// thicken and its gap widths grow by that factor, its point counts shrink by it
// (a slab thickened by the factor holds 1 / factor of the points), and the grid
// of a slice's connected parts coarsens by its square root (by the whole
// factor, an arm joined the torso far under the armpit: axillae 45 and 60 mm
// low at 40,000 points, against 23 and 19). So a 25,000-point scan still has
// contours to fit; on a dense scan the factor is 1 and nothing changes.

class Cloud {
 public:
  explicit Cloud(const Points& p) : P_(p) {
    const int n = int(p.rows());
    sparsity_ = std::max(1.0, std::sqrt(double(kDenseScanPoints) / std::max(1.0, double(n))));
    top_ = p.col(2).maxCoeff();
    const int nb = int(std::ceil(std::max(top_, 1.0))) + 2;
    start_.assign(nb + 1, 0);
    for (int i = 0; i < n; ++i) ++start_[bucket(p(i, 2)) + 1];
    for (int b = 0; b < nb; ++b) start_[b + 1] += start_[b];
    order_.resize(n);
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (int i = 0; i < n; ++i) order_[fill[bucket(p(i, 2))]++] = i;
    sorted_.resize(std::size_t(n));
    for (int k = 0; k < n; ++k) sorted_[std::size_t(k)] = p.row(order_[std::size_t(k)]).transpose();
  }
  const Points& points() const { return P_; }
  double top() const { return top_; }
  /// How many times further apart the points are than on a dense scan (>= 1).
  double sparsity() const { return sparsity_; }
  /// How much coarser the grid of a slab's connected parts is.
  double cell_scale() const { return std::sqrt(sparsity_); }
  /// A point count that a slab of a dense scan must reach, for this one.
  int fewest(int dense) const { return std::max(3, int(std::lround(dense / sparsity_))); }
  /// ... and one for a band of fixed thickness (its count falls with the area density).
  int fewest_in_band(int dense) const {
    return std::max(3, int(std::lround(dense / (sparsity_ * sparsity_))));
  }
  /// Calls f(index) for every point with z in [z0, z1].
  template <class F>
  void for_z(double z0, double z1, F&& f) const {
    for_z_points(z0, z1, [&](int i, const Vec3&) { f(i); });
  }
  /// Calls f(index, point) for every point with z in [z0, z1].
  template <class F>
  void for_z_points(double z0, double z1, F&& f) const {
    const int b0 = bucket(z0), b1 = bucket(z1);
    for (int k = start_[b0]; k < start_[b1 + 1]; ++k) {
      const Vec3& p = sorted_[std::size_t(k)];
      if (p.z() >= z0 && p.z() <= z1) f(order_[std::size_t(k)], p);
    }
  }
  Vec3 at(int i) const { return P_.row(i).transpose(); }

 private:
  int bucket(double z) const {
    return std::clamp(int(std::floor(z)), 0, int(start_.size()) - 2);
  }
  const Points& P_;
  double top_ = 0, sparsity_ = 1;
  std::vector<int> start_, order_;
  std::vector<Vec3> sorted_;  // the points in bucket order
};

// A plane with in-plane axes u (angle 0) and v (angle pi / 2).
struct Plane {
  Vec3 c = Vec3::Zero(), n = Vec3::UnitZ(), u = Vec3::UnitX(), v = Vec3::UnitY();
};

Plane horizontal(double z, double cx = 0, double cy = 0) {
  Plane p;
  p.c = Vec3(cx, cy, z);
  return p;
}

Plane plane_with(const Vec3& c, const Vec3& n, const Vec3& u_hint) {
  Plane p;
  p.c = c;
  p.n = n.normalized();
  p.u = (u_hint - u_hint.dot(p.n) * p.n).normalized();
  p.v = p.n.cross(p.u);
  return p;
}

// Points near a plane: in-plane coordinates (u, v) and the offset along the
// normal (d), one row each.
using Slab = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// The points within `half` of the plane and `rmax` of its centre that pass `keep`.
// `half` is for a dense scan; a sparse one's slab is thicker by its sparsity.
Slab slab(const Cloud& cloud, const Plane& pl, double half, double rmax,
             const std::function<bool(const Vec3&)>& keep = {}) {
  half *= cloud.sparsity();
  const double nz = std::min(1.0, std::abs(pl.n.z()));
  const double zr = rmax * std::sqrt(std::max(0.0, 1 - nz * nz)) + half / std::max(nz, 0.05);
  std::vector<Vec3> out;
  cloud.for_z_points(pl.c.z() - zr, pl.c.z() + zr, [&](int, const Vec3& p) {
    const Vec3 d = p - pl.c;
    const double off = d.dot(pl.n);
    if (std::abs(off) > half) return;
    const double a = d.dot(pl.u), b = d.dot(pl.v);
    if (a * a + b * b > rmax * rmax) return;
    if (keep && !keep(p)) return;
    out.emplace_back(a, b, off);
  });
  Slab q(int(out.size()), 3);
  for (int i = 0; i < int(out.size()); ++i) q.row(i) = out[i].transpose();
  return q;
}

// ---- polar contours (Wang-Chang-Yuen §5.2, eq. 4) -----------------------------

// A contour as radii in B equal angular sectors about the origin; sectors without
// points are holes, filled from their neighbours (§5.4).
struct Polar {
  std::vector<double> r;
  std::vector<char> seen;
  int holes = 0;
  int bins() const { return int(r.size()); }
  double angle(int j) const { return (j + 0.5) * 2 * kPi / bins(); }
  Vec2 point(int j) const { return r[j] * Vec2(std::cos(angle(j)), std::sin(angle(j))); }
};

// The sector of a point among B equal sectors counterclockwise from the u
// axis (sector j spans angles [2 pi j / B, 2 pi (j + 1) / B)), by the signs of
// its cross products with the sectors' edges: exact, where the sector of
// std::atan2's angle was a twentieth of process_scan's time. A cheap angle
// (within 0.004 rad, a sixteenth of the narrowest sector in use) finds the
// sector or its neighbour first.
class SectorRing {
 public:
  explicit SectorRing(int B) : B_(B), edge_(static_cast<std::size_t>(B) + 1) {
    for (int j = 0; j <= B; ++j) edge_[std::size_t(j)] = Vec2(std::cos(2 * kPi * j / B), std::sin(2 * kPi * j / B));
    edge_[std::size_t(B)] = edge_[0];
  }
  int of(double x, double y) const {
    if (B_ >= 8) {
      int j = std::min(B_ - 1, int(rough_angle(x, y) * (B_ / (2 * kPi))));
      for (int step = 0; step < 4; ++step) {
        if (cross(j, x, y) < 0) j = (j + B_ - 1) % B_;
        else if (cross(j + 1, x, y) >= 0) j = (j + 1) % B_;
        else return j;
      }
    }
    double a = std::atan2(y, x);  // a sector of 45 degrees or more, or (0, 0)
    if (a < 0) a += 2 * kPi;
    return std::min(B_ - 1, int(a / (2 * kPi) * B_));
  }

 private:
  double cross(int j, double x, double y) const {
    const Vec2& e = edge_[std::size_t(j)];
    return e.x() * y - e.y() * x;
  }
  // atan2 in [0, 2 pi) to within 0.004 rad: atan t ~ t (pi / 4 + 0.273 (1 - t))
  // on [0, 1], by octants.
  static double rough_angle(double x, double y) {
    const double ax = std::abs(x), ay = std::abs(y);
    const double mx = std::max(ax, ay);
    if (mx == 0) return 0;
    const double t = std::min(ax, ay) / mx;
    double a = t * (kPi / 4 + 0.273 * (1 - t));
    if (ay > ax) a = kPi / 2 - a;
    if (x < 0) a = kPi - a;
    if (y < 0) a = 2 * kPi - a;
    return a >= 2 * kPi ? 0 : a;
  }
  int B_;
  std::vector<Vec2> edge_;
};

// Each sector's radius is taken from its innermost points (those within `band`
// of its 10th percentile: the surface nearest the centre, not another part, an
// arm, just outside it): the radius at the plane itself, by a straight-line fit
// of radius against the offset from the plane (a surface that meets the plane
// at a grazing angle, under a bust, spreads a slab's points over a wide range of
// radii), refitted once without the points more than 3 mm off.
Polar polar(const Slab& q, int B, double band = 10, int min_count = 2) {
  struct Sample {
    double r, d;
  };
  // The points counting-sorted by sector, each sector's in the slab's order.
  const int n = int(q.rows());
  const SectorRing sectors(B);
  std::vector<int> sec(static_cast<std::size_t>(n)), first(static_cast<std::size_t>(B) + 1, 0);
  for (int i = 0; i < n; ++i) ++first[std::size_t(sec[std::size_t(i)] = sectors.of(q(i, 0), q(i, 1))) + 1];
  for (int j = 0; j < B; ++j) first[std::size_t(j) + 1] += first[std::size_t(j)];
  std::vector<Sample> all(static_cast<std::size_t>(n));
  {
    std::vector<int> fill(first.begin(), first.end() - 1);
    for (int i = 0; i < n; ++i)
      all[std::size_t(fill[std::size_t(sec[std::size_t(i)])]++)] = {std::hypot(q(i, 0), q(i, 1)), q(i, 2)};
  }
  Polar p;
  p.r.assign(B, kNaN);
  p.seen.assign(B, 0);
  std::vector<Sample> in;
  for (int j = 0; j < B; ++j) {
    const auto b = std::span(all).subspan(std::size_t(first[std::size_t(j)]),
                                          std::size_t(first[std::size_t(j) + 1] - first[std::size_t(j)]));
    if (int(b.size()) < std::max(2, min_count)) continue;
    std::sort(b.begin(), b.end(), [](const Sample& x, const Sample& y) { return x.r < y.r; });
    const double lo = b[b.size() / 10].r;
    in.clear();
    for (const auto& s : b)
      if (s.r >= lo - 3 && s.r <= lo + band) in.push_back(s);
    double r0 = in[in.size() / 2].r;
    if (in.size() >= 6) {
      for (int pass = 0; pass < 2; ++pass) {
        double n = 0, sd = 0, sr = 0, sdd = 0, sdr = 0;
        for (const auto& s : in) n += 1, sd += s.d, sr += s.r, sdd += s.d * s.d, sdr += s.d * s.r;
        const double vd = sdd - sd * sd / n;
        if (vd < 1e-6 * n) break;
        const double k = (sdr - sd * sr / n) / vd;
        const double c = (sr - k * sd) / n;
        r0 = c;
        if (pass == 0) {
          std::vector<Sample> kept;
          for (const auto& s : b)
            if (std::abs(s.r - (c + k * s.d)) < 3) kept.push_back(s);
          if (kept.size() < 6) break;
          in.swap(kept);
        }
      }
    }
    // A surface nearly parallel to the plane gives the fit no slope to stand on:
    // never beyond the radii the sector holds.
    const auto [rmin, rmax] = std::minmax_element(in.begin(), in.end(), [](const Sample& x, const Sample& y) { return x.r < y.r; });
    p.r[j] = std::clamp(r0, rmin->r, rmax->r);
    p.seen[j] = 1;
  }
  return p;
}

// Fill holes (§5.4): a short run of empty sectors by the umbrella operator,
// whose fixed point on the ring of sectors is linear interpolation; a longer one
// by the thin-plate operator, whose fixed point (least bending) is the cubic
// Hermite curve matching the radii and slopes at both ends. Returns false when
// fewer than a quarter of the sectors hold data.
bool fill_holes(Polar& p) {
  const int B = p.bins();
  int seen = 0;
  for (char s : p.seen) seen += s;
  p.holes = B - seen;
  if (seen < B / 4) return false;
  auto wrap = [B](int j) { return ((j % B) + B) % B; };
  std::vector<char> done(p.seen.begin(), p.seen.end());
  for (int j = 0; j < B; ++j) {
    if (done[j]) continue;
    int a = j - 1, b = j + 1;
    while (!p.seen[wrap(a)]) --a;
    while (!p.seen[wrap(b)]) ++b;
    const int n = b - a;
    const double ra = p.r[wrap(a)], rb = p.r[wrap(b)];
    // End slopes from the data outside the run (one-sided differences).
    auto slope_at = [&](int e, int dir) {
      const int f = e - dir, g = e - 2 * dir;
      if (p.seen[wrap(f)] && p.seen[wrap(g)]) return dir * (p.r[wrap(e)] - p.r[wrap(g)]) / 2.0;
      if (p.seen[wrap(f)]) return dir * (p.r[wrap(e)] - p.r[wrap(f)]);
      return 0.0;
    };
    const double ma = slope_at(a, 1), mb = slope_at(b, -1);
    const double lo = 0.8 * std::min(ra, rb), hi = 1.25 * std::max(ra, rb);
    for (int k = a + 1; k < b; ++k) {
      const double t = double(k - a) / n;
      double r = ra + (rb - ra) * t;
      if (n > 3) {
        const double t2 = t * t, t3 = t2 * t;
        r = (2 * t3 - 3 * t2 + 1) * ra + (t3 - 2 * t2 + t) * n * ma + (-2 * t3 + 3 * t2) * rb +
            (t3 - t2) * n * mb;
        r = std::clamp(r, lo, hi);
      }
      p.r[wrap(k)] = r;
      done[wrap(k)] = 1;
    }
  }
  return true;
}

Points2 polygon(const Polar& p) {
  Points2 q(p.bins(), 2);
  for (int j = 0; j < p.bins(); ++j) q.row(j) = p.point(j).transpose();
  return q;
}

// Radius of a filled contour at any angle (linear between sector centres).
double radius_at(const Polar& p, double a) {
  const int B = p.bins();
  a = std::fmod(a, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  const double f = a / (2 * kPi) * B - 0.5;
  const int j0 = int(std::floor(f));
  const double w = f - j0;
  return (1 - w) * p.r[((j0 % B) + B) % B] + w * p.r[((j0 + 1) % B + B) % B];
}

// A slice's contour, its centre re-estimated once from the data.
struct Contour {
  Polar polar;
  Vec2 centre = Vec2::Zero();  // in-plane, relative to the plane's centre
  int points = 0;
  bool ok = false;
  double girth() const { return hull_perimeter(polygon(polar)); }
  // The girth of a round contour (a neck, a head, an arm), its radii first
  // smoothed twice by (1/4, 1/2, 1/4) over neighbouring sectors. Each sector's
  // radius carries the range noise of its few points, and the hull of a
  // jagged polygon is longer than the surface's: +3 mm of neck girth per mm of
  // noise on a synthetic woman (1 mm: +2.5 -> +0.5 smoothed; 0 mm: +0.4 both).
  // A torso's contour keeps its sharp features (the bust points, whose radii
  // a smoothing lowers), a leg's its own (the thigh's read 2 mm short).
  double round_girth() const {
    Polar p = polar;
    const int B = p.bins();
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<double> r(std::size_t(B), 0.0);
      for (int j = 0; j < B; ++j)
        r[std::size_t(j)] = 0.25 * p.r[std::size_t((j + B - 1) % B)] + 0.5 * p.r[std::size_t(j)] +
                            0.25 * p.r[std::size_t((j + 1) % B)];
      p.r = std::move(r);
    }
    return hull_perimeter(polygon(p));
  }
  // Extents along u and v.
  double extent_u() const {
    const Points2 q = polygon(polar);
    return q.col(0).maxCoeff() - q.col(0).minCoeff();
  }
  double extent_v() const {
    const Points2 q = polygon(polar);
    return q.col(1).maxCoeff() - q.col(1).minCoeff();
  }
  // The extent along v of the sectors that hold points (extent_v when fewer
  // than two do).
  double seen_extent_v() const {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int j = 0; j < polar.bins(); ++j) {
      if (!polar.seen[std::size_t(j)]) continue;
      const double v = polar.point(j).y();
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
    return hi > lo ? hi - lo : extent_v();
  }
};

Contour contour_of(Slab q, int B = 96, bool recentre = true, int min_count = 2) {
  Contour c;
  c.points = int(q.rows());
  if (q.rows() < 12) return c;
  if (recentre) {
    // The centre of the bounding box: the centroid leans towards the denser side.
    const Vec2 lo = q.leftCols(2).colwise().minCoeff().transpose(), hi = q.leftCols(2).colwise().maxCoeff().transpose();
    c.centre = 0.5 * (lo + hi);
    q.leftCols(2).rowwise() -= c.centre.transpose();
  }
  // About five points a sector: a sparse scan (or a thin limb) gets fewer, wider ones.
  B = std::clamp(int(q.rows()) / 3, std::min(B, 16), B);
  c.polar = polar(q, B, 10, min_count);
  c.ok = fill_holes(c.polar);
  return c;
}

// The neck's own contour in the neck-base plane, about the plane's centre (the
// neck's axis lies midway between the two neck points). Where the plane runs
// out onto the shoulders beside the neck, the innermost points of a sector are
// the shoulder's top, far outside the neck: sectors beyond 1.25 times the
// median radius are holes, filled from the neck's sides (§5.4).
Contour neck_contour(const Cloud& cloud, const Plane& pl, double rmax) {
  Contour c = contour_of(slab(cloud, pl, 2.0, rmax), 96, false);
  if (!c.ok) return c;
  std::vector<double> r;
  for (int j = 0; j < c.polar.bins(); ++j)
    if (c.polar.seen[j]) r.push_back(c.polar.r[j]);
  std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(r.size() / 2), r.end());
  const double limit = 1.25 * r[r.size() / 2];
  for (int j = 0; j < c.polar.bins(); ++j)
    if (c.polar.seen[j] && c.polar.r[j] > limit) c.polar.seen[j] = 0;
  c.ok = fill_holes(c.polar);
  return c;
}

// ---- connected parts of a horizontal slice ----------------------------------

struct Comp {
  std::vector<int> members;  // rows of the slice
  Vec2 lo, hi, centroid;
};

// Connected parts of a slice's points on a grid of `cell` (8-neighbourhood),
// largest first (ties in the order of their first cell). The grid is dense
// over the slice's box, its points counting-sorted by cell: a slab is bounded
// by its radius, so the box holds at most some 200,000 cells (a hash map of
// cells was a ninth of process_scan's time).
std::vector<Comp> components(const Slab& q, double cell) {
  const int n = int(q.rows());
  std::vector<Comp> comps;
  if (n == 0) return comps;
  const auto un = static_cast<std::size_t>(n);
  const Eigen::Vector2d lo = q.leftCols(2).colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = q.leftCols(2).colwise().maxCoeff().transpose();
  const double gx0 = std::floor(lo.x() / cell), gy0 = std::floor(lo.y() / cell);
  // One spare cell on every side, so that no neighbour lies outside.
  const long long nx = (long long)(std::floor(hi.x() / cell) - gx0) + 3;
  const long long ny = (long long)(std::floor(hi.y() / cell) - gy0) + 3;
  if (!(nx * ny <= (1LL << 24)))
    throw InvalidInputError(fmt::format("a slice spans {:.0f} by {:.0f} mm, too wide for a body", hi.x() - lo.x(),
                                        hi.y() - lo.y()));
  std::vector<int> start(std::size_t(nx * ny) + 1, 0);
  std::vector<int> at(un);
  for (int i = 0; i < n; ++i) {
    const long long cx = (long long)(std::floor(q(i, 0) / cell) - gx0) + 1;
    const long long cy = (long long)(std::floor(q(i, 1) / cell) - gy0) + 1;
    at[std::size_t(i)] = int(cx * ny + cy);
    ++start[std::size_t(at[std::size_t(i)]) + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<int> members(un);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i = 0; i < n; ++i) members[std::size_t(fill[std::size_t(at[std::size_t(i)])]++)] = i;
  }
  const auto count = [&](long long c) { return start[std::size_t(c) + 1] - start[std::size_t(c)]; };
  std::vector<int> label(std::size_t(nx * ny), -1);
  std::vector<long long> stack;
  const long long offsets[8] = {-ny - 1, -ny, -ny + 1, -1, 1, ny - 1, ny, ny + 1};
  for (long long c0 = 0; c0 < nx * ny; ++c0) {
    if (count(c0) == 0 || label[std::size_t(c0)] >= 0) continue;
    const int id = int(comps.size());
    comps.emplace_back();
    Comp& comp = comps.back();
    label[std::size_t(c0)] = id;
    stack.assign(1, c0);
    while (!stack.empty()) {
      const long long c = stack.back();
      stack.pop_back();
      comp.members.insert(comp.members.end(), members.begin() + start[std::size_t(c)],
                          members.begin() + start[std::size_t(c) + 1]);
      for (const long long o : offsets) {
        const long long nb = c + o;
        if (count(nb) > 0 && label[std::size_t(nb)] < 0) label[std::size_t(nb)] = id, stack.push_back(nb);
      }
    }
  }
  for (auto& c : comps) {
    c.lo = Vec2::Constant(1e18), c.hi = Vec2::Constant(-1e18), c.centroid = Vec2::Zero();
    for (int i : c.members) {
      const Vec2 p(q(i, 0), q(i, 1));
      c.lo = c.lo.cwiseMin(p), c.hi = c.hi.cwiseMax(p), c.centroid += p;
    }
    c.centroid /= double(c.members.size());
  }
  std::stable_sort(comps.begin(), comps.end(),
                   [](const Comp& a, const Comp& b) { return a.members.size() > b.members.size(); });
  return comps;
}

Slab rows_of(const Slab& q, const std::vector<int>& rows) {
  Slab out(int(rows.size()), 3);
  for (int i = 0; i < int(rows.size()); ++i) out.row(i) = q.row(rows[i]);
  return out;
}

// The connected part (6 mm grid, 20 points or more, on a dense scan) of a slab
// nearest the plane's centre (its bounding box's distance from it); empty when
// none.
Slab nearest_part(const Cloud& cloud, const Slab& q) {
  const auto comps = components(q, 6 * cloud.cell_scale());
  if (comps.size() == 1) return q;
  int best = -1;
  double nearest = 1e18;
  for (int k = 0; k < int(comps.size()); ++k) {
    if (int(comps[std::size_t(k)].members.size()) < cloud.fewest(20)) continue;
    const Vec2 lo = comps[std::size_t(k)].lo, hi = comps[std::size_t(k)].hi;
    const double dist = std::hypot(std::max({lo.x(), -hi.x(), 0.0}), std::max({lo.y(), -hi.y(), 0.0}));
    if (dist < nearest) nearest = dist, best = k;
  }
  return best < 0 ? Slab(0, 3) : rows_of(q, comps[std::size_t(best)].members);
}

// ---- the crotch crease ------------------------------------------------------------

// The height of the crotch crease from the mid-sagittal points near it, in bins
// by front-back position, back to front (the heights of each bin's points; a bin
// whose top reaches `wall_top` holds a wall of the trunk running through the
// whole window).
//
// The crease is level: the seam where the legs meet runs straight from the
// crotch's front to its back. So the tops of the bins along it pile up at its
// height, while the tops of the sloping walls (the lower abdomen, the gluteal
// cleft) spread over the heights they rise through, and the bins in the middle
// where the scanner saw only the thighs' inner sides beside the plane (the
// crease hidden between them) lie scattered below it. The crease is the median
// of the lowest of the densest 3 mm bands of tops, when six bins or more make
// it. Otherwise the crease was seen near its ends only, where the walls come
// down to it: the lowest top of the bins reached from the front-most and the
// back-most bin over gaps of at most two empty bins (a bin alone in the middle
// holds a thigh's inner side, below the crease), the higher of the two, but
// where one wall was seen coming down at one bin only (see below).
double crease_level(std::vector<std::vector<double>>& bins, double wall_top) {
  const int n = int(bins.size());
  std::vector<double> top(n, kNaN), tops;
  for (int b = 0; b < n; ++b) {
    auto& z = bins[b];
    if (z.empty()) continue;
    std::sort(z.rbegin(), z.rend());
    // The second highest of three or more: range noise lifts the very highest.
    top[b] = z.size() >= 3 ? z[1] : z[0];
    if (z.front() < wall_top) tops.push_back(top[b]);
  }
  std::sort(tops.begin(), tops.end());
  constexpr double kBand = 3;
  std::size_t best_from = 0, best_count = 0;
  for (std::size_t a = 0, b = 0; a < tops.size(); ++a) {
    while (b < tops.size() && tops[b] <= tops[a] + kBand) ++b;
    if (b - a > best_count) best_count = b - a, best_from = a;
  }
  if (best_count >= 4) return tops[best_from + best_count / 2];
  double lowest[2] = {kNaN, kNaN};
  int below_wall[2] = {0, 0};  // bins of the run whose points stay under the wall top
  for (int e = 0; e < 2; ++e) {
    const int dir = e == 0 ? +1 : -1;
    int b = dir > 0 ? 0 : n - 1;
    while (b >= 0 && b < n && !std::isfinite(top[b])) b += dir;
    for (int gap = 0; b >= 0 && b < n && gap <= 2; b += dir) {
      if (!std::isfinite(top[b])) {
        ++gap;
        continue;
      }
      gap = 0;
      if (!(top[b] >= lowest[e])) lowest[e] = top[b];
      if (bins[b].front() < wall_top) ++below_wall[e];
    }
  }
  // A wall seen coming down at one bin only (6 mm of the seam) under the wall
  // top, at least 10 mm under it (not the window's top edge), stops where the
  // scanner lost it, above the crease: the other end's, seen further along the
  // seam, is the crease. Two men of the bench's first draw, whose front wall
  // (the lower belly over the crotch's front) is unseen from below, read their
  // crotch 15 and 23 mm high; 4 and 5 mm low with this.
  for (int e = 0; e < 2; ++e)
    if (below_wall[e] == 1 && lowest[e] < wall_top - 10 && below_wall[1 - e] >= 2 && std::isfinite(lowest[1 - e]))
      return lowest[1 - e];
  // Otherwise one wall's run may carry on into the thighs' inner sides below
  // the crease: the higher of the two ends.
  double crease = kNaN;
  for (double z : lowest)
    if (std::isfinite(z) && !(z <= crease)) crease = z;
  return crease;
}

// Axilla height from stature and crotch height, least squares over ANSUR II's
// two training files (4,855 subjects, both sexes): -7.09 mm + 0.6241 stature +
// 0.2869 crotch height, residual sd 14.2 mm.
constexpr double kAxillaFromStature[3] = {-7.0911, 0.6241, 0.2869};
constexpr double kAxillaPriorSd = 14.2;
// Armpits this far apart in height are not both right (§6 rule 3 traced on the
// bench's synthetic scans: a side is off by 15-45 mm on about 10 of 100).
constexpr double kArmpitDisagreement = 15;

// ---- the detector ---------------------------------------------------------------

// The gap between a hanging arm and the torso closes upwards as a wedge whose
// apex is the armpit crease; the points show it open only while it is wider than
// their spacing, so it seems to close below the crease, the more so the closer
// the arm hangs. The rest of the rise: the width's straight-line trend over the
// last 15 mm the gap was followed, carried on to zero. A sparse scan's gap
// closes wider (at 2.5 times the points' spacing), so its rest is longer in
// proportion. Over 10 mm times that spacing is a gap that was never a wedge
// (one whose width is the points' spacing, or a hole narrowing slowly), and 0,
// as when the gap does not narrow: taking 10 mm there put 7 armpits of the
// bench's 200 sides 10-20 mm high.
double wedge_rest(const std::vector<Vec2>& narrowing, double top, double sparsity) {
  double n = 0, sz = 0, sw = 0, szz = 0, szw = 0;
  for (const Vec2& p : narrowing) {
    if (p.x() < top - 15) continue;
    n += 1, sz += p.x(), sw += p.y(), szz += p.x() * p.x(), szw += p.x() * p.y();
  }
  if (n < 5) return 0;
  const double v = szz - sz * sz / n;
  if (v < 1e-9) return 0;
  const double slope = (szw - sz * sw / n) / v;  // width per mm of height
  if (slope > -0.05) return 0;
  const double w_top = (sw - slope * sz) / n + slope * top;
  const double rest = std::max(0.0, -w_top / slope);
  return rest <= 10 * sparsity ? rest : 0.0;
}

struct ArmAxis {
  Vec3 p = Vec3::Zero(), d = -Vec3::UnitZ();  // a point and the direction down the arm
  double r = 40;                              // its radius (upper arm)
  double z_sep = kNaN;                        // highest level the arm is apart from the torso
  bool ok = false;
  /// The axis's y at height z (NaN when the arm was not found or is horizontal).
  double y_at(double z) const {
    return ok && std::abs(d.z()) > 1e-6 ? p.y() + (z - p.z()) / d.z() * d.y() : kNaN;
  }
};

struct Detector {
  const Cloud& C;
  CloudMeasures& out;
  double H = 0;
  ArmAxis arm[2];

  // A point of an arm: near its axis, on its side.
  bool on_arm(const Vec3& p) const {
    for (int s = 0; s < 2; ++s) {
      const ArmAxis& a = arm[s];
      if (!a.ok || (s == 0 ? p.y() < 0 : p.y() > 0)) continue;
      const Vec3 d = p - a.p;
      if ((d - d.dot(a.d) * a.d).norm() < 1.25 * a.r) return true;
    }
    return false;
  }

  void landmark(const std::string& name, double value, bool fell_back, const std::string& rule) {
    out.landmarks.push_back({name, value, fell_back, rule});
  }

  // The torso's part of a horizontal slice: the largest connected part near the
  // body's axis (arms and legs, when apart, are other parts).
  Contour torso_slice(double z, double half = 2.0, double* front = nullptr, double* back = nullptr) {
    const Slab q = slab(C, horizontal(z), half, 0.45 * H);
    if (q.rows() < C.fewest(30)) return {};
    const auto comps = components(q, 6 * C.cell_scale());
    // The torso may be several parts (the sides under the arms are often
    // unseen): every part but the arms' (parts about an arm's axis).
    double ya[2] = {kNaN, kNaN};
    for (int s = 0; s < 2; ++s) ya[s] = arm[s].y_at(z);
    std::vector<int> keep;
    for (const auto& t : comps) {
      if (int(t.members.size()) < C.fewest(6)) continue;
      bool is_arm = false, merged[2] = {false, false};
      for (int s = 0; s < 2; ++s) {
        if (!std::isfinite(ya[s])) continue;
        const double r = arm[s].r;
        const double inner = s == 0 ? t.lo.y() : -t.hi.y(), outer = s == 0 ? t.hi.y() : -t.lo.y();
        const double yas = s == 0 ? ya[s] : -ya[s];
        if (inner > yas - 2.0 * r) is_arm = true;            // lies about the axis
        else if (outer > yas - 0.8 * r) merged[s] = true;     // reaches into the arm
      }
      if (is_arm) continue;
      for (int i : t.members) {
        const Vec2 p(q(i, 0), q(i, 1));
        const int s = p.y() > 0 ? 0 : 1;
        if (merged[s] && on_arm(Vec3(p.x(), p.y(), z))) continue;
        keep.push_back(i);
      }
    }
    if (int(keep.size()) < C.fewest(30)) return {};
    Contour c = contour_of(rows_of(q, keep));
    if (front) *front = c.centre.x() + radius_at(c.polar, 0);
    if (back) *back = c.centre.x() - radius_at(c.polar, kPi);
    return c;
  }

  // A leg's part of a horizontal slice below the crotch (side +1 left, y > 0).
  Contour leg_slice(double z, int side, Vec2* centre = nullptr) {
    const Slab q = slab(C, horizontal(z), 2.0, 0.4 * H, [&](const Vec3& p) { return side * p.y() > -5; });
    if (q.rows() < C.fewest(20)) return {};
    const auto comps = components(q, 8 * C.cell_scale());
    int best = -1;
    for (int k = 0; k < int(comps.size()); ++k) {
      if (std::abs(comps[k].centroid.y()) > 0.14 * H) continue;
      if (int(comps[k].members.size()) < C.fewest(20)) continue;
      best = k;
      break;
    }
    if (best < 0) return {};
    Contour c = contour_of(rows_of(q, comps[best].members));
    if (centre) *centre = c.centre;
    return c;
  }

  void run();
};

// The knot of a continuous two-line fit g = g0 + a (k - z) below k, g0 + b (z - k)
// above, least squares over the samples, k searched from lo to hi in steps of
// `step`. With `v_only`, fits whose sides do not both rise away from the knot are
// skipped. NaN when no fit qualifies.
double two_line_knot(const std::vector<double>& z, const std::vector<double>& g, double lo, double hi, double step,
                     bool v_only) {
  const int n = int(z.size());
  double best = 1e300, at = kNaN;
  for (double k = lo; k <= hi; k += step) {
    // Least squares in (g0, a, b) with basis 1, max(k - z, 0), max(z - k, 0).
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d f(1, std::max(k - z[std::size_t(i)], 0.0), std::max(z[std::size_t(i)] - k, 0.0));
      M += f * f.transpose(), r += f * g[std::size_t(i)];
    }
    if (std::abs(M.determinant()) < 1e-9) continue;
    const Eigen::Vector3d x = M.ldlt().solve(r);
    if (v_only && (x[1] < 0 || x[2] < 0)) continue;
    double sse = 0;
    for (int i = 0; i < n; ++i) {
      const double e = x[0] + x[1] * std::max(k - z[std::size_t(i)], 0.0) + x[2] * std::max(z[std::size_t(i)] - k, 0.0) -
                       g[std::size_t(i)];
      sse += e * e;
    }
    if (sse < best) best = sse, at = k;
  }
  return at;
}

// The knot of a V-shaped profile: two_line_knot on a 0.25 mm grid between the
// samples' ends, both sides rising. The lowest sample of a noisy V lies on its
// shallower side more often than not (more of that side is near the bottom), by
// a few millimetres at the knee, whose girth rises 3% over 40 mm above it and 5%
// over 110 mm below; the knot does not. NaN when fewer than 6 samples, or when
// the fit is no V (a side descends).
double v_knot(const std::vector<double>& z, const std::vector<double>& g) {
  if (z.size() < 6) return kNaN;
  const double lo = *std::min_element(z.begin(), z.end()), hi = *std::max_element(z.begin(), z.end());
  return two_line_knot(z, g, lo + 4, hi - 4, 0.25, true);
}

// The upper end of a narrowest stretch: the knot k2 of the continuous fit
// g = c + a (k1 - z) below k1, c between, c + b (z - k2) above k2 (a, b >= 0,
// k1 <= k2; a = 0 and k1 at the samples' foot when nothing rises below), least
// squares over the samples, the knots on a 0.5 mm grid. On a V, k1 = k2 = its
// knot. Above the foot, a leg whose heel fills out the slices under the ankle
// keeps the ankle's girth for 20-30 mm below it (the synthesised ankle ring
// lies at the top of that stretch): a noisy V put its knot anywhere along it,
// 16-20 mm low on 3 of the bench's first 30 bodies (now within 2.3 mm). NaN
// when fewer than 6 samples or no fit rises above.
double u_knot_top(const std::vector<double>& z, const std::vector<double>& g) {
  const int n = int(z.size());
  if (n < 6) return kNaN;
  const double lo = *std::min_element(z.begin(), z.end()), hi = *std::max_element(z.begin(), z.end());
  double best = 1e300, at = kNaN;
  for (double k1 = lo; k1 <= hi - 4; k1 += 0.5) {
    const bool below = k1 > lo + 4;  // a side below k1 to fit
    for (double k2 = std::max(k1, lo + 4); k2 <= hi - 4; k2 += 0.5) {
      auto basis = [&](double x) { return Eigen::Vector3d(1, below ? std::max(k1 - x, 0.0) : 0.0, std::max(x - k2, 0.0)); };
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d f = basis(z[std::size_t(i)]);
        M += f * f.transpose(), r += f * g[std::size_t(i)];
      }
      if (!below) M(1, 1) = 1;  // a = 0
      if (std::abs(M.determinant()) < 1e-9) continue;
      const Eigen::Vector3d x = M.ldlt().solve(r);
      if (x[1] < 0 || x[2] <= 0) continue;
      double sse = 0;
      for (int i = 0; i < n; ++i) {
        const double e = basis(z[std::size_t(i)]).dot(x) - g[std::size_t(i)];
        sse += e * e;
      }
      if (sse < best) best = sse, at = k2;
    }
  }
  return at;
}

// The crown of a scan that lost the top of its head (the top cameras miss it on
// a tall person, and a hole there is common). The highest points are then the
// rim of the hole, a level ring about the head's axis, where an intact crown has
// its highest points near the axis. The head's 55 mm below the rim are fitted
// with an ellipsoid of vertical axis (algebraically, by least squares), whose
// apex is the crown. The band's depth trades two kinds of head: MakeHuman's,
// whose top is flatter than an ellipsoid through their sides, read high (the
// four scans with their top 35 mm cut: +10 to +17 mm with this band, +9 to +20
// with 70 mm, +6 to +13 with 40), synthesis's, whose cap is a low cone, low
// (-7 to -11 mm on four bench bodies; -11 to -15 with 40 mm).
struct CrownHole {
  bool found = false;  // the highest points are a rim
  double apex = kNaN;  // the fitted crown, NaN when the fit is no cap over the rim
};

CrownHole crown_hole(const Cloud& C) {
  constexpr double kBand = 55;
  CrownHole out;
  std::vector<Vec3> head;
  C.for_z(C.top() - kBand, C.top(), [&](int i) { head.push_back(C.at(i)); });
  if (int(head.size()) < C.fewest_in_band(200)) return out;
  Vec2 m = Vec2::Zero();
  for (const auto& p : head) m += p.head<2>();
  m /= double(head.size());
  std::vector<double> radius, rim;
  for (const auto& p : head) {
    radius.push_back((p.head<2>() - m).norm());
    if (p.z() > C.top() - 8 * C.sparsity()) rim.push_back(radius.back());
  }
  if (int(rim.size()) < C.fewest(12)) return out;  // its band thickens with the sparsity
  std::nth_element(radius.begin(), radius.begin() + radius.size() / 2, radius.end());
  // An intact crown has its highest points within 0.4 of the band's median
  // radius of its axis.
  if (*std::min_element(rim.begin(), rim.end()) < 0.4 * radius[radius.size() / 2]) return out;
  out.found = true;
  // x^2 = a y^2 + b z^2 + c x + d y + e z + f about the band's centre and top.
  const double z_ref = C.top();
  Eigen::MatrixXd M(Eigen::Index(head.size()), 6);
  Eigen::VectorXd rhs(Eigen::Index(head.size()));
  for (std::size_t i = 0; i < head.size(); ++i) {
    const double x = head[i].x() - m.x(), y = head[i].y() - m.y(), z = head[i].z() - z_ref;
    M.row(Eigen::Index(i)) << y * y, z * z, x, y, z, 1;
    rhs[Eigen::Index(i)] = x * x;
  }
  const Eigen::VectorXd k = M.colPivHouseholderQr().solve(rhs);
  // That is (x - x0)^2 + B (y - y0)^2 + Cz (z - z0)^2 = R.
  const double B = -k[0], Cz = -k[1];
  if (!(B > 0.3 && B < 3 && Cz > 0.1 && Cz < 10)) return out;
  const double x0 = k[2] / 2, y0 = k[3] / (2 * B), z0 = k[4] / (2 * Cz);
  const double R = x0 * x0 + B * y0 * y0 + Cz * z0 * z0 + k[5];
  if (!(R > 0) || std::hypot(x0, y0) > 40) return out;
  const double apex = z_ref + z0 + std::sqrt(R / Cz);
  // A cap over the rim at most 80 mm high: a head is 230-270 mm from chin to
  // crown, and a scan that lost more of it than that is not bridged.
  if (apex > C.top() && apex < C.top() + 80) out.apex = apex;
  return out;
}

void Detector::run() {
  const Points& P = C.points();
  auto& V = out.values;
  auto& A = out.ansur;

  // Stature: the crown, as the apex of a quadric fitted to the top of the head
  // (the scanner sees it at grazing angles, often with a hole at the top).
  {
    std::vector<Vec3> top;
    C.for_z(C.top() - 35, C.top(), [&](int i) { top.push_back(C.at(i)); });
    H = C.top();
    if (int(top.size()) >= std::max(6, C.fewest_in_band(30))) {  // six coefficients
      Eigen::MatrixXd M(top.size(), 6);
      Eigen::VectorXd b(top.size());
      Vec3 m = Vec3::Zero();
      for (const auto& p : top) m += p;
      m /= double(top.size());
      for (std::size_t i = 0; i < top.size(); ++i) {
        const double x = top[i].x() - m.x(), y = top[i].y() - m.y();
        M.row(i) << 1, x, y, x * x, y * y, x * y;
        b[i] = top[i].z();
      }
      const Eigen::VectorXd c = M.colPivHouseholderQr().solve(b);
      // Apex of z = c0 + c1 x + c2 y + c3 x^2 + c4 y^2 + c5 x y (a cap: c3, c4 < 0).
      Eigen::Matrix2d Q;
      Q << 2 * c[3], c[5], c[5], 2 * c[4];
      if (Q.determinant() > 0 && Q(0, 0) < 0) {
        const Vec2 x0 = Q.ldlt().solve(-Vec2(c[1], c[2]));
        const double z = c[0] + c[1] * x0.x() + c[2] * x0.y() + c[3] * x0.x() * x0.x() +
                         c[4] * x0.y() * x0.y() + c[5] * x0.x() * x0.y();
        // Up to 30 mm over the highest point: a tall person's crown is above
        // the top cameras, which see the head's sides but not its top.
        if (x0.norm() < 60 && z >= C.top() - 5 && z <= C.top() + 30) H = z;
      }
      // A pointed crown (the synthetic head's cap is a low cone) is rounded off
      // by the quadric below the points the scanner saw on it: the crown is
      // never below the third highest of them (the very highest may be noise).
      std::nth_element(top.begin(), top.begin() + 2, top.end(),
                       [](const Vec3& a, const Vec3& b) { return a.z() > b.z(); });
      H = std::max(H, top[2].z());
    }
    const CrownHole hole = crown_hole(C);
    if (std::isfinite(hole.apex)) H = std::max(H, hole.apex);
    V["stature"] = H;
    landmark("vertex", H, hole.found,
             !hole.found                ? "apex of the crown's fitted quadric"
             : std::isfinite(hole.apex) ? "a hole over the crown: the higher of the crown's quadric and an "
                                          "ellipsoid fitted to the head below the hole"
                                        : "a hole over the crown that the head below it does not bridge: "
                                          "the rim's height, short");
  }

  // Crotch (§5.1): where the two leg loops join the torso: the lowest point of
  // the mid-sagittal section of the trunk, found as its polar contour from
  // inside the pelvis (an unseen crotch is a hole, filled from its sides).
  double zc = kNaN, x_pelvis = 0;
  {
    const Slab q = slab(C, horizontal(0.56 * H), 2.0, 0.3 * H);
    if (q.rows() < C.fewest(30)) throw InvalidInputError("no trunk at 56% of the height: not a standing person");
    const auto comps = components(q, 8 * C.cell_scale());
    int best = 0;
    for (int k = 0; k < int(comps.size()) && k < 3; ++k)
      if (comps[k].members.size() > comps[0].members.size() / 3 &&
          std::abs(comps[k].centroid.y()) < std::abs(comps[best].centroid.y()))
        best = k;
    // The scanner's blind sides can split the trunk into a front and a back arc:
    // parts that span the same width belong to it too.
    Vec2 lo = comps[best].lo, hi = comps[best].hi;
    for (int k = 0; k < int(comps.size()); ++k) {
      if (k == best || comps[k].members.size() < comps[best].members.size() / 3) continue;
      const double overlap = std::min(hi.y(), comps[k].hi.y()) - std::max(lo.y(), comps[k].lo.y());
      const double narrower = std::min(hi.y() - lo.y(), comps[k].hi.y() - comps[k].lo.y());
      if (overlap > 0.5 * narrower) lo = lo.cwiseMin(comps[k].lo), hi = hi.cwiseMax(comps[k].hi);
    }
    x_pelvis = 0.5 * (lo.x() + hi.x());
    const Plane pl = plane_with(Vec3(x_pelvis, 0, 0.56 * H), Vec3::UnitY(), Vec3::UnitX());
    // Thin, for the thighs' inner sides stand close to it; thicker only when
    // the scan is too sparse for a contour.
    Slab sq = slab(C, pl, 1.5, 0.22 * H);
    if (sq.rows() < C.fewest(250)) sq = slab(C, pl, 3.0, 0.22 * H);
    // Sparse sectors are holes: a few points leak in from the thighs' inner
    // sides. A sparse scan gets fewer, wider sectors.
    const int B = std::clamp(int(sq.rows() / 4), 36, 180);
    Contour c = contour_of(sq, B, false, std::max(3, int(sq.rows() / B / 4)));
    double lowest = 1e18, lowest_seen = 1e18;
    int j_low = -1;
    // A seen sector pointing down from the section's centre whose radius
    // exceeds by more than 40 mm the radius interpolated (in angle) between
    // the nearest seen sectors either side is not the trunk: a few points of
    // the thighs' inner sides, near the plane below the crotch, seen where the
    // crotch itself was not. It is a hole. On sparse scans the thicker slab
    // reaches them: at 200,000 points two bench men read their crotch 60 and
    // 87 mm low (three points 116 mm under one's crotch made the only seen
    // sector of the section's bottom, 90 mm beyond that line); 2 and 0 mm
    // now. No 400,000-point bench body changes.
    if (c.ok) {
      const int nb = c.polar.bins();
      auto wrap = [&](int k) { return (k % nb + nb) % nb; };
      auto seen_at = [&](int k) { return c.polar.seen[wrap(k)] != 0; };
      auto points_down = [&](int k) {  // within 60 degrees of down
        const Vec2 dir = c.polar.point(wrap(k)).normalized();
        return (dir.x() * pl.u + dir.y() * pl.v).z() <= -0.5;
      };
      // The run of `len` sectors from j: the nearest seen sectors before it
      // (lo sectors before j) and after it (hi sectors after its last), both
      // less than half the section from j; false when there are none.
      struct Bounds {
        int lo = 1, hi = 1;
        double r_lo = 0, r_hi = 0;
        // The radius interpolated (in angle) at the run's sector j + i.
        double line_at(int i, int len) const {
          const double a = lo + i, b = len - 1 - i + hi;
          return (b * r_lo + a * r_hi) / (a + b);
        }
      };
      auto bounds = [&](int j, int len, Bounds& b) {
        while (b.lo < nb / 2 && !seen_at(j - b.lo)) ++b.lo;
        while (len - 1 + b.hi < nb / 2 && !seen_at(j + len - 1 + b.hi)) ++b.hi;
        if (b.lo >= nb / 2 || len - 1 + b.hi >= nb / 2) return false;
        b.r_lo = c.polar.r[wrap(j - b.lo)], b.r_hi = c.polar.r[wrap(j + len - 1 + b.hi)];
        return true;
      };
      std::vector<char> spike(std::size_t(nb), 0);
      for (int j = 0; j < nb; ++j) {
        Bounds b;
        if (seen_at(j) && points_down(j) && bounds(j, 1, b)) spike[std::size_t(j)] = c.polar.r[j] > b.line_at(0, 1) + 40;
      }
      // An isolated run of up to three seen sectors pointing down, with four or
      // more holes on either side, is the same when each of its sectors stands
      // more than 15 mm beyond the radius interpolated across the run: the
      // scanner saw none of the section's bottom but a few points of the thighs
      // under the crotch. (A crotch seen alone lies inside that line: the trunk's
      // bottom is nearer the centre than its front and back.) A bench man whose
      // body synthesis had built a little differently read his crotch 129 mm low
      // on two such sectors, 19 and 39 mm beyond the line; 5 mm off with this.
      constexpr int kIsolatedGap = 4;
      for (int j = 0; j < nb; ++j) {
        if (!seen_at(j) || seen_at(j - 1)) continue;  // j starts a run
        int len = 1;
        while (len <= 3 && seen_at(j + len)) ++len;
        Bounds b;
        if (len > 3 || !bounds(j, len, b) || b.lo - 1 < kIsolatedGap || b.hi - 1 < kIsolatedGap) continue;
        bool all = true;
        for (int i = 0; i < len && all; ++i)
          all = points_down(j + i) && c.polar.r[wrap(j + i)] > b.line_at(i, len) + 15;
        if (all)
          for (int i = 0; i < len; ++i) spike[std::size_t(wrap(j + i))] = 1;
      }
      for (int j = 0; j < nb; ++j)
        if (spike[std::size_t(j)]) c.polar.seen[j] = 0;
      c.ok = fill_holes(c.polar);
    }
    if (c.ok)
      for (int j = 0; j < c.polar.bins(); ++j) {
        const Vec2 p = c.polar.point(j);
        const double z = (pl.c + p.x() * pl.u + p.y() * pl.v).z();
        if (z < lowest) lowest = z, j_low = j;
        if (c.polar.seen[j]) lowest_seen = std::min(lowest_seen, z);
      }
    // When the scanner saw none of the section's bottom (a hole over more than
    // a sixth of it), the filled contour is a guess that may sag far below the
    // body: the crease is then looked for up to the lowest seen point.
    bool bottom_unseen = false;
    if (j_low >= 0 && !c.polar.seen[j_low] && lowest_seen < 1e17) {
      const int B = c.polar.bins();
      int run = 1;
      for (int k = 1; k < B && !c.polar.seen[(j_low + k) % B]; ++k) ++run;
      for (int k = 1; k < B && !c.polar.seen[((j_low - k) % B + B) % B]; ++k) ++run;
      bottom_unseen = run > B / 6;
    }
    // Two legs must stand apart below it.
    bool two = false;
    if (lowest < 1e17) {
      Vec2 cl, cr;
      const Contour l = leg_slice(lowest - 0.08 * H, +1, &cl), r = leg_slice(lowest - 0.08 * H, -1, &cr);
      two = l.ok && r.ok && cl.y() > 10 && cr.y() < -10;
    }
    if (!two) throw InvalidInputError("no two legs below a crotch: not a whole standing person (a partial scan?)");
    // The legs' inner sides meet the torso in a crease that the section above
    // cannot tell from their walls: along the crease, the highest mid-sagittal
    // point at each front-back position is the crease itself (the trunk above it
    // is hollow), or a point of the thighs' inner sides below it where the
    // crease between them is hidden.
    {
      const double w0 = lowest - 10, bin = 6;
      const double w1 = bottom_unseen ? std::max(lowest + 0.06 * H, lowest_seen + 0.02 * H) : lowest + 0.06 * H;
      const int nb = int(0.24 * H / bin);
      std::vector<std::vector<double>> zb(nb);
      C.for_z(w0, w1, [&](int i) {
        if (std::abs(P(i, 1)) >= 2 * C.sparsity()) return;
        const int b = int(std::floor((P(i, 0) - x_pelvis + 0.12 * H) / bin));
        if (b >= 0 && b < nb) zb[b].push_back(P(i, 2));
      });
      const double crease = crease_level(zb, w1 - 5);
      if (std::isfinite(crease) && crease > lowest) lowest = crease;
    }
    // No adult's crotch lies under 38% of the stature (the ANSUR II subjects:
    // 42-54%); a lower one is a hole's filled contour sagging between the
    // thighs, and would be measured as a body with short legs. The crotch then
    // takes the default proportion (§8): 48.1% of stature, ANSUR II's mean
    // (women 48.0%, men 48.2%, sd 1.5%).
    const bool fb = lowest < kMinCrotchShare * H;
    // Under a crotch the thighs' inner sides stand close to both the
    // mid-sagittal and the frontal plane: an intact scan has hundreds of points
    // within 40 mm of both in the 35 mm under it (283-413 on six bench bodies).
    // None means the crotch found is unconfirmed, and may lie lower:
    // - a hole over the crotch itself (a patch of 90 mm or more about it), where
    //   the crotch is found at the walls' feet or the hole's rim: within 3 mm on
    //   four of six bench bodies holed by a sphere of 90 mm, 36 and 41 mm high
    //   on two, 9-82 mm high with 120 mm;
    // - a crease found above the crotch on an intact scan: three of the bench's
    //   second hundred bodies, 28-37 mm high (none of the first hundred).
    // It is flagged; the level stays (the thighs' highest inner points, where
    // there are any, lie 12-20 mm under the truth on those three and are a
    // hole's foot on the others).
    int under = 0;
    C.for_z(lowest - 40, lowest - 5, [&](int i) {
      const double y = std::abs(P(i, 1));
      if (std::abs(P(i, 0) - x_pelvis) <= 40 && y >= 3 && y <= 40) ++under;
    });
    const bool holed = !fb && under == 0;
    zc = fb ? kDefaultCrotchShare * H : lowest;
    V["crotch_height"] = zc;
    landmark("crotch", zc, fb || holed,
             fb      ? fmt::format("§8 default: 48.1% of stature (the section's lowest point, {:.0f} mm, is {:.0f}% of it, "
                                   "below any adult's 38%: a hole over the crotch?)",
                                   lowest, 100 * lowest / H)
             : holed ? "§5.1, unconfirmed: no point of the thighs' inner sides in the 35 mm under it (a hole, or a "
                       "crease found too high); it may lie lower"
                     : "§5.1: lowest point of the mid-sagittal trunk section, where the leg loops join");
  }

  // Arms: parts of horizontal slices beside the torso, between the crotch and
  // the shoulders; their centres give each arm's axis.
  {
    std::vector<Vec3> centres[2];
    std::vector<double> radii[2];
    for (double z = 0.86 * H; z > zc - 0.1 * H; z -= 6) {
      const Slab q = slab(C, horizontal(z), 2.0, 0.6 * H);
      if (q.rows() < C.fewest(30)) continue;
      const auto comps = components(q, 6 * C.cell_scale());
      // The torso (or the two legs): the large parts near the axis.
      double torso_half = 0;
      for (const auto& c : comps)
        if (c.members.size() >= comps[0].members.size() / 4 && std::abs(c.centroid.y()) < 0.09 * H)
          torso_half = std::max({torso_half, std::abs(c.lo.y()), std::abs(c.hi.y())});
      for (const auto& c : comps) {
        if (int(c.members.size()) < C.fewest(15)) continue;
        const double y = c.centroid.y();
        if (std::abs(y) < 0.09 * H) continue;
        const int s = y > 0 ? 0 : 1;
        // Beside the torso, not a part of it.
        if ((s == 0 ? c.lo.y() : -c.hi.y()) < torso_half - 2) continue;
        const Vec2 mid = 0.5 * (c.lo + c.hi);
        centres[s].push_back(Vec3(mid.x(), mid.y(), z));
        radii[s].push_back(0.5 * (c.hi.x() - c.lo.x()));
        if (!std::isfinite(arm[s].z_sep) || z > arm[s].z_sep) arm[s].z_sep = z;
      }
    }
    for (int s = 0; s < 2; ++s) {
      auto& c = centres[s];
      if (c.size() < 8) continue;
      // Principal axis of the upper arm's and forearm's centres (the upper 70%:
      // the hand may bend).
      std::vector<int> idx(c.size());
      std::iota(idx.begin(), idx.end(), 0);
      std::sort(idx.begin(), idx.end(), [&](int a, int b) { return c[a].z() > c[b].z(); });
      idx.resize(std::max<std::size_t>(8, idx.size() * 7 / 10));
      Vec3 m = Vec3::Zero();
      std::vector<double> r;
      for (int i : idx) m += c[i], r.push_back(radii[s][i]);
      m /= double(idx.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int i : idx) cov += (c[i] - m) * (c[i] - m).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      Vec3 d = es.eigenvectors().col(2);
      if (d.z() > 0) d = -d;
      std::sort(r.begin(), r.end());
      arm[s].p = m, arm[s].d = d, arm[s].ok = true;
      arm[s].r = r[r.size() * 3 / 4];
    }
    if (!arm[0].ok || !arm[1].ok)
      throw InvalidInputError("the arms are not apart from the torso: not a standing person in the scanning posture");
    double abd = 0;
    for (int s = 0; s < 2; ++s) {
      abd += std::atan2(std::abs(arm[s].d.y()), -arm[s].d.z()) * 180 / kPi;
      out.arm_point[s] = arm[s].p, out.arm_dir[s] = arm[s].d, out.arm_radius[s] = arm[s].r;
    }
    out.arm_abduction_deg = abd / 2;
  }

  // Armpits (§6, rule 3): above the level where an arm parts from the torso, the
  // lowest point of the bridge between them.
  double z_ax = kNaN;
  // The lower armpit: a gap is sometimes followed above its crease, over the
  // vault's sparse points (60 mm on one MakeHuman woman's left side, 48 mm on a
  // synthetic man's), and ends short of it by much less.
  double z_ax_low = kNaN;
  double crease_y[2] = {kNaN, kNaN};  // |y| of each armpit's crease, where its gap closed
  {
    double zs[2];
    for (int s = 0; s < 2; ++s) {
      const double sy = s == 0 ? 1 : -1;
      // The gap just below the separation level: torso side and arm side. A
      // slab there may join them (a few points bridge a narrow gap) or show
      // only a scrap beside the torso: the start steps down, 2 mm at a time,
      // to the first slab where an arm lies apart, outside the torso.
      double z0 = kNaN, torso_side = 0, arm_side = 1e18, ax0 = 0, ax1 = 0;
      for (int k = 0;; ++k) {
        z0 = arm[s].z_sep - 4 - 2 * k;
        const Slab q = slab(C, horizontal(z0), 2.0, 0.6 * H);
        const auto comps = components(q, 6 * C.cell_scale());
        torso_side = 0, arm_side = 1e18;
        for (const auto& c : comps) {
          if (int(c.members.size()) < C.fewest(10)) continue;
          const double y = sy * c.centroid.y();
          const double inner = sy > 0 ? c.lo.y() : -c.hi.y(), outer = sy > 0 ? c.hi.y() : -c.lo.y();
          if (std::abs(c.centroid.y()) < 0.09 * H) torso_side = std::max(torso_side, outer);
          else if (y > 0 && inner < arm_side) arm_side = inner, ax0 = c.lo.x(), ax1 = c.hi.x();
        }
        if (arm_side < 1e17 && arm_side > torso_side) break;
        if (k == 10) {  // none within 20 mm: the gap is not followed
          z0 = arm[s].z_sep - 4;
          break;
        }
      }
      // Follow the gap up, 1 mm at a time, in front of the arm's extent, until
      // it closes.
      double apex = z0;
      // A sparse scan's gap is followed through thicker bands, and closes
      // wider: its points' own spacing.
      const double sparsity = C.sparsity();
      std::vector<Vec2> narrowing;  // (height, gap width) of each step the gap followed
      if (arm_side < 1e17 && arm_side > torso_side) {
        double g0 = torso_side, g1 = arm_side, width = arm_side - torso_side;
        int wider = 0;
        std::vector<double> first;  // points in the band at the first five steps
        double usual = kNaN;        // their median
        for (double z = z0; z < z0 + 0.08 * H; z += 1) {
          std::vector<double> ys;
          C.for_z(z - sparsity, z + sparsity, [&](int i) {
            const double y = sy * P(i, 1);
            if (P(i, 0) >= ax0 && P(i, 0) <= ax1 && y > g0 - 25 && y < g1 + 25) ys.push_back(y);
          });
          // The band's points fall to under 40% of the first five steps'
          // (median): the gap has run up into the vault, which the scanner
          // does not see, and its width is the points' spacing from here on.
          if (first.size() < 5) {
            first.push_back(double(ys.size()));
            if (first.size() == 5) {
              std::nth_element(first.begin(), first.begin() + 2, first.end());
              usual = first[2];
            }
          } else if (double(ys.size()) < 0.4 * usual) {
            apex = z;
            break;
          }
          // A wall the band does not see (the torso's side under the arm is
          // often unseen) keeps where it was: no points there is no closing.
          const bool seen_lo = std::any_of(ys.begin(), ys.end(), [&](double y) { return y <= g0 + 3; });
          const bool seen_hi = std::any_of(ys.begin(), ys.end(), [&](double y) { return y >= g1 - 3; });
          if (!seen_lo) ys.push_back(g0);
          if (!seen_hi) ys.push_back(g1);
          std::sort(ys.begin(), ys.end());
          double best = 0, b0 = 0, b1 = 0;
          for (std::size_t k = 1; k < ys.size(); ++k) {
            const double lo = ys[k - 1], hi = ys[k];
            if (hi < g0 - 3 || lo > g1 + 3) continue;  // must overlap the gap below
            if (hi - lo > best) best = hi - lo, b0 = lo, b1 = hi;
          }
          // Closed; or wider than below for three steps running, which is a
          // hole in the scan (the side under the arm is often unseen), not
          // the gap (noise alone widens it by a step now and then).
          if (best < 2.5 * sparsity) {
            apex = z;
            break;
          }
          if (best > width + 3 * sparsity) {
            if (++wider == 3) break;
            continue;
          }
          wider = 0;
          apex = z;
          g0 = b0, g1 = b1, width = best;
          narrowing.emplace_back(z, best);
        }
        if (!narrowing.empty()) crease_y[s] = 0.5 * (g0 + g1);
      }
      zs[s] = apex + wedge_rest(narrowing, apex, sparsity);
    }
    // The two sides disagree by more than 15 mm: one gap was followed over
    // the vault's sparse points, or lost under a fold, and the scan cannot
    // tell which. Each side is weighted by its fuzzy closeness to the armpit
    // that stature and crotch height give (§8; ANSUR II, both sexes: a
    // Gaussian membership of the regression's residual sd, 14.2 mm), so a side
    // far from it counts little, and two sides equally far count alike.
    const double z_prior = kAxillaFromStature[0] + kAxillaFromStature[1] * H + kAxillaFromStature[2] * zc;
    double w[2] = {0.5, 0.5};
    const bool disagree = std::abs(zs[0] - zs[1]) > kArmpitDisagreement;
    if (disagree) {
      double m[2];
      for (int s = 0; s < 2; ++s) m[s] = std::exp(-0.5 * std::pow((zs[s] - z_prior) / kAxillaPriorSd, 2));
      // Both so far from the prior that their memberships underflow: alike.
      const double sum = m[0] + m[1];
      if (sum > 1e-300) w[0] = m[0] / sum, w[1] = m[1] / sum;
    }
    z_ax = w[0] * zs[0] + w[1] * zs[1];
    z_ax_low = std::min(zs[0], zs[1]);
    V["axilla_height"] = z_ax;
    for (int s = 0; s < 2; ++s) {
      const std::string rule =
          !disagree ? "§6 rule 3: top of the gap between arm and torso"
                    : fmt::format("§6 rule 3, weighted {:.2f}: the sides disagree by {:.0f} mm; weights by nearness "
                                  "to the §8 proportion from stature and crotch height ({:.0f} mm)",
                                  w[s], std::abs(zs[0] - zs[1]), z_prior);
      landmark(s == 0 ? "armpit_left" : "armpit_right", zs[s], false, rule);
    }
    if (!(z_ax > zc + 0.15 * H)) throw InvalidInputError("the armpits lie too close to the crotch: no human proportions");
  }

  // Torso profile between the crotch and the armpits, every 3 mm.
  struct Level {
    double z, girth, breadth, depth, front, back;
  };
  std::vector<Level> torso;
  for (double z = zc + 4; z < z_ax - 3; z += 3) {
    double f = 0, b = 0;
    const Contour c = torso_slice(z, 2.0, &f, &b);
    if (!c.ok) continue;
    torso.push_back({z, c.girth(), c.extent_v(), c.extent_u(), f, b});
  }
  if (torso.size() < 20) throw InvalidInputError("too little torso between the crotch and the armpits");
  // The torso's slice at z; where the scan holds no contour there (a sparse
  // scan's gap), the profile's nearest level stands in for it.
  auto level_at = [&](double z) -> Level {
    double f = 0, b = 0;
    const Contour c = torso_slice(z, 2.0, &f, &b);
    if (c.ok) return {z, c.girth(), c.extent_v(), c.extent_u(), f, b};
    const auto nearest = std::min_element(torso.begin(), torso.end(), [&](const Level& a, const Level& b) {
      return std::abs(a.z - z) < std::abs(b.z - z);
    });
    return {z, nearest->girth, nearest->breadth, nearest->depth, nearest->front, nearest->back};
  };

  // Bust (bust point level): the largest torso girth in the 12% of stature below
  // the armpits. Just under the armpits the scan often joins the arms to the
  // torso before the gap between them closes: the slice's breadth then jumps
  // by the arms' width, which no chest does in a few millimetres. The search
  // ends at the first such jump.
  //
  // On a heavy man the girth can rise all the way down that range: his chest
  // just under the armpits is hidden by the arms pressed against it (on one
  // synthetic man the slice 15 mm under them reads 1043 mm where the truth's
  // bust is 1245), and his belly at the range's foot is as large as the chest.
  // A largest girth in the range's lowest sixth is that rise, not a bust: the
  // bust then takes the §8 default, 3.35% of stature under the armpits (the mean
  // of 100 synthetic bodies of both sexes, sd 1.5%; the nipples of ANSUR II's
  // men lie 2.3% under the armpits, its women's 4.4%).
  double z_bust = kNaN;
  bool bust_fb = false;
  double bust_max = kNaN, z_bust_max = kNaN;  // the range's largest girth, whatever the bust
  {
    // The largest girth (and its level) from 12% of stature under the armpits
    // up to z_top, ending at the first jump of the breadth.
    auto largest_girth_under = [&](double z_top) {
      double best = -1, z_best = kNaN, prev_z = kNaN, prev_breadth = kNaN;
      for (const auto& l : torso) {
        if (l.z < z_ax - 0.12 * H || l.z >= z_top) continue;
        if (std::isfinite(prev_breadth) && l.breadth > prev_breadth + 10 + (l.z - prev_z)) break;
        prev_z = l.z, prev_breadth = l.breadth;
        if (l.girth > best) best = l.girth, z_best = l.z;
      }
      return std::pair{best, z_best};
    };
    z_bust = largest_girth_under(z_ax - 4).second;
    // The largest girth a tape finds under the arms is taken clear of them:
    // from 1.1% of stature under the lower armpit down. Higher, the slice
    // gathers the arms' inner sides where they join the torso (a MakeHuman man
    // read his +18 mm at 3 mm under the armpits), and one armpit is often found
    // high (one side's gap followed over the vault's sparse points: 4-62 mm on
    // the four MakeHuman scans, the lower side 1-13 mm off). The reference's
    // slicer puts its men's bust, the top of its range, 1.09-1.12% of stature
    // under its axilla (the four men of the eight MakeHuman files; the women's
    // busts lie lower, 21-59 mm under it).
    if (const auto [clear, z_clear] = largest_girth_under(z_ax_low - 0.011 * H); clear > 0)
      bust_max = clear, z_bust_max = z_clear;
    // A largest girth in the range's lowest quarter on a plateau down to the
    // belly: the chest, hidden at the sides, may still show in front, as the
    // front profile's protrusion over the hollow below it (a man of the bench's
    // second hundred: largest girth 1216 mm, 170 mm under the armpits, where
    // the front is at 142 mm; the front's peak 174 mm at 1 mm from the truth's
    // bust, whose slice reads 1099 mm). A peak within 8% of stature under the
    // armpits standing 10 mm out over the front below it is the bust.
    bool bust_front = false;
    if (z_bust < z_ax - 0.09 * H) {
      double peak = -1e18, z_peak = kNaN;
      for (const auto& l : torso)
        if (l.z >= z_ax - 0.08 * H && l.z < z_ax - 4 && l.front > peak) peak = l.front, z_peak = l.z;
      double hollow = peak;
      for (const auto& l : torso)
        if (l.z >= z_bust && l.z <= z_peak) hollow = std::min(hollow, l.front);
      if (std::isfinite(z_peak) && peak - hollow >= 10) z_bust = z_peak, bust_front = true;
    }
    if (!(z_bust >= z_ax - 0.10 * H)) z_bust = z_ax - 0.0335 * H, bust_fb = true;
    const Level l = level_at(z_bust);
    V["bust_height"] = z_bust;
    V["bust_girth"] = l.girth;
    V["bust_depth"] = l.depth;
    // ANSUR's chest breadth is taken between the arms, under the armpits;
    // synthesis builds the armpit ring 0.97 as broad and the across ring from
    // it: the torso's breadth just under the armpits, the least over the 12 mm
    // below the crease (where the slice still joins an arm it only widens).
    // Only the sectors the scan saw: the sides under the arms are often holes
    // there, whose thin-plate fill carries the rounding of the visible corners
    // out across a flat side (fill_from_prior). On the bench's 100 bodies:
    // across back +1.32 -> +0.74 mm, across front +1.68 -> +1.09 (the across
    // ring's breadth is the mean of the chest's and the shoulders'), bust
    // breadth +0.48 -> +0.34.
    double chest_b = 1e18;
    for (double z = z_ax - 16; z <= z_ax - 4; z += 3) {
      const Contour c = torso_slice(z);
      if (c.ok) chest_b = std::min(chest_b, c.seen_extent_v());
    }
    // Never broader than the bust's own slice: a slice under an armpit found
    // too high still holds the arms.
    A["chestbreadth"] = std::min(chest_b / 0.97, l.breadth);
    landmark("bust", z_bust, bust_fb,
             bust_fb      ? "§8 default: 3.35% of stature under the armpits (the girth rises to the range's foot)"
             : bust_front ? "§6: the chest's forward protrusion below the armpits (the largest girth is the belly's)"
                          : "§6: largest torso girth below the armpits");
  }
  // Hip: the greatest posterior protrusion of the buttocks above the crotch.
  double z_hip = kNaN;
  {
    // Going up from the crotch, the back recedes into the lumbar hollow, then
    // comes out again over the ribs and shoulder blades (further than flat
    // buttocks, on some men): the buttocks are the greatest protrusion below the
    // hollow, not above it. (The lowest levels, where the section narrows into
    // the crotch, are no hollow.)
    double hollow_z = zc + 0.16 * H, hollow = -1e18;
    for (const auto& l : torso)
      if (l.z >= zc + 0.04 * H && l.z <= zc + 0.16 * H && l.back > hollow) hollow = l.back, hollow_z = l.z;
    double back = 1e18;
    for (const auto& l : torso)
      if (l.z <= std::min(hollow_z, zc + 0.16 * H) && l.back < back) back = l.back, z_hip = l.z;
    // A flat seat protrudes about as far over a long stretch, where the scan's
    // noise picks the level: of the levels within 1 mm of the greatest
    // protrusion and 2% of stature of its level, the fullest (largest girth), as
    // a tape is placed there. Both bounds matter on an apple-shaped man, whose
    // back is within 3 mm of its greatest protrusion for 90 mm above it while
    // his belly grows: with 3 mm and no bound on the level the fullest was 80-90
    // mm above the truth's hip on three of 100 bench bodies (hip height +2.7 mm
    // on average, out of its allowance; +1.9 now).
    double fullest = -1;
    const double z_strict = z_hip;
    for (const auto& l : torso)
      if (l.z <= std::min(hollow_z, zc + 0.16 * H) && std::abs(l.z - z_strict) <= 0.02 * H && l.back < back + 1 &&
          l.girth > fullest)
        fullest = l.girth, z_hip = l.z;
    // No profile level below the lumbar hollow (a sparse scan whose lower trunk
    // gave no contours): the §8 default, ANSUR II's mean buttock height (men
    // 50.6% of stature, women 51.2%, sd 1.6%).
    const bool hip_fb = !std::isfinite(z_hip);
    if (hip_fb) z_hip = kDefaultHipShare * H;
    const Level l = level_at(z_hip);
    V["hip_height"] = z_hip;
    V["hip_girth"] = l.girth;
    V["hip_breadth"] = l.breadth;
    V["hip_depth"] = l.depth;
    landmark("hip", z_hip, hip_fb,
             hip_fb ? "§8 default: 50.8% of stature (no torso profile below the lumbar hollow)"
                    : "greatest posterior protrusion above the crotch");
  }
  // Natural waist: the smallest torso girth between the hip and the bust.
  double z_waist = kNaN;
  {
    double best = 1e18;
    for (const auto& l : torso)
      if (l.z > z_hip + 10 && l.z < z_bust - 10 && l.girth < best) best = l.girth, z_waist = l.z;
    bool fb = !std::isfinite(z_waist);
    if (fb) z_waist = 0.5 * (z_hip + z_bust);
    A["tenthribheight"] = z_waist;
    A["iliocristaleheight"] = z_waist;
    landmark("waist", z_waist, fb, fb ? "§8 default: half-way between hip and bust" : "smallest girth between hip and bust");
  }
  // The torso's girths at their extremes (ExtremalGirth), on the same slices.
  {
    double hip = -1, z_h = kNaN;
    for (const auto& l : torso)
      if (l.z >= zc + 0.01 * H && l.z <= z_waist && l.girth > hip) hip = l.girth, z_h = l.z;
    double waist = 1e18, z_w = kNaN;
    for (const auto& l : torso)
      if (l.z > z_h && l.z <= z_ax_low - 0.12 * H && l.girth < waist) waist = l.girth, z_w = l.z;
    out.extremal.push_back({"bust_girth_max", bust_max, z_bust_max, "torso, the 12% of stature below the armpits"});
    if (std::isfinite(z_w)) out.extremal.push_back({"waist_girth_min", waist, z_w, "torso, from the largest hip to the bust's range (12% of stature below the lower armpit)"});
    if (std::isfinite(z_h)) out.extremal.push_back({"hip_girth_max", hip, z_h, "torso, from 1% of stature above the crotch to the natural waist"});
  }

  // Legs: thigh, knee, calf and ankle on each leg's horizontal slices.
  {
    double thigh = 0, lower_thigh = 0, calf = 0, ankle_g = 0, knee_z = 0, ankle_z = 0;
    double thigh_max = 0, calf_max = 0, thigh_max_z = 0, calf_max_z = 0;
    Vec2 ankle_c[2] = {Vec2::Zero(), Vec2::Zero()};
    bool ankle_seen[2] = {false, false};
    bool knee_fb = false;
    // The narrowest level, refined: the knot of a V fitted to slices 2 mm
    // apart within `half` of the coarse minimum (and within [a, b]); the
    // coarse level when the fit is no V.
    auto refine_v = [&](double z0, double half, double a, double b, int side, bool top_of_flat = false) {
      auto knot_about = [&](double zc) {
        std::vector<double> zs, gs;
        for (double z = std::max(a, zc - half); z <= std::min(b, zc + half); z += 2) {
          const Contour c = leg_slice(z, side);
          if (c.ok) zs.push_back(z), gs.push_back(c.girth());
        }
        return top_of_flat ? u_knot_top(zs, gs) : v_knot(zs, gs);
      };
      double k = knot_about(z0);
      // The narrowest coarse slice may lie anywhere along a narrowest stretch,
      // and the window about it may end below the stretch's top (two bench
      // bodies at 200,000 points, 21 mm low): the window follows the knot.
      for (int round = 0; top_of_flat && std::isfinite(k) && round < 4; ++round) {
        const double next = knot_about(k);
        if (!std::isfinite(next) || std::abs(next - k) < 1) break;
        k = next;
      }
      return std::isfinite(k) ? k : z0;
    };
    for (int s = 0; s < 2; ++s) {
      const int side = s == 0 ? 1 : -1;
      std::vector<double> zz, gg;
      for (double z = 0.03 * H; z < zc - 8; z += 4) {
        const Contour c = leg_slice(z, side);
        if (c.ok) zz.push_back(z), gg.push_back(c.girth());
      }
      if (zz.size() < 20) throw InvalidInputError("a leg is missing or broken: not a whole standing person");
      auto argmin_in = [&](double a, double b) {
        double m = 1e18, at = kNaN;
        for (std::size_t i = 0; i < zz.size(); ++i)
          if (zz[i] >= a && zz[i] <= b && gg[i] < m) m = gg[i], at = zz[i];
        return std::pair{m, at};
      };
      auto argmax_in = [&](double a, double b) {
        double m = 0, at = kNaN;
        for (std::size_t i = 0; i < zz.size(); ++i)
          if (zz[i] >= a && zz[i] <= b && gg[i] > m) m = gg[i], at = zz[i];
        return std::pair{m, at};
      };
      thigh += argmax_in(zc - 0.06 * H, zc - 0.025 * H).first;
      {
        const auto [tm, tz] = argmax_in(zc - 0.06 * H, zc - 0.01 * H);
        const auto [cm, cz] = argmax_in(0.15 * H, 0.32 * H);
        thigh_max += tm / 2, thigh_max_z += tz / 2, calf_max += cm / 2, calf_max_z += cz / 2;
      }
      // Knee: the narrowest leg between the calf and the lower thigh.
      auto [kg, kz] = argmin_in(0.24 * H, 0.33 * H);
      if (!std::isfinite(kz) || kz <= 0.241 * H || kz >= 0.329 * H) kz = 0.28 * H, knee_fb = true;
      else kz = refine_v(kz, 32, 0.24 * H, 0.33 * H, side);
      knee_z += kz;
      calf += argmax_in(0.15 * H, std::min(0.32 * H, kz)).first;
      // The ankle: the narrowest slice over the foot, of the girths' running
      // median of three (one slice holding part of the leg only, 172 mm of a
      // 273 mm ankle on one bench body at 200,000 points, put the ankle 37 mm
      // low), then the top of the narrowest stretch about it.
      auto [ag, az] = [&] {
        double m = 1e18, at = kNaN;
        for (std::size_t i = 1; i + 1 < zz.size(); ++i) {
          if (zz[i] < 0.035 * H || zz[i] > 0.12 * H) continue;
          const double g3 = std::max(std::min(gg[i - 1], gg[i]), std::min(std::max(gg[i - 1], gg[i]), gg[i + 1]));
          if (g3 < m) m = g3, at = zz[i];
        }
        return std::pair{m, at};
      }();
      if (std::isfinite(az)) az = refine_v(az, 24, 0.035 * H, 0.12 * H, side, true);
      ankle_g += ag, ankle_z += az;
      // The ankle's centre from its slice, or one a few millimetres off (a
      // sparse scan's slice at the very level may hold too few points).
      for (const double dz : {0.0, 4.0, -4.0, 8.0, -8.0})
        if (!ankle_seen[s] && std::isfinite(az)) ankle_seen[s] = leg_slice(az + dz, side, &ankle_c[s]).ok;
    }
    knee_z /= 2, ankle_z /= 2;
    if (!(ankle_g < 0.6 * thigh))
      throw InvalidInputError("no ankles above the soles: the scan is cut off above the feet");
    V["thigh_girth"] = thigh / 2;
    V["calf_girth"] = calf / 2;
    out.extremal.push_back({"thigh_girth_max", thigh_max, thigh_max_z, "each leg, from 6% to 1% of stature below the crotch; mean of both"});
    out.extremal.push_back({"calf_girth_max", calf_max, calf_max_z, "each leg, from 15% to 32% of stature; mean of both"});
    V["ankle_girth"] = ankle_g / 2;
    V["knee_height"] = knee_z;
    landmark("knee", knee_z, knee_fb, knee_fb ? "§8 default: 28% of stature" : "knot of a V fitted to the leg's girths about the narrowest slice between calf and thigh");
    landmark("ankle", ankle_z, false, "knot of a V fitted to the leg's girths about the narrowest slice above the foot");
    // The lower thigh section's level, as synthesis places it.
    const double zl = knee_z + 0.12 * (zc - knee_z);
    for (int s = 0; s < 2; ++s) {
      const Contour c = leg_slice(zl, s == 0 ? 1 : -1);
      lower_thigh += c.ok ? c.girth() : 0;
    }
    V["lower_thigh_girth"] = lower_thigh / 2;
    A["lateralmalleolusheight"] = std::max(20.0, (ankle_z - 10) / 1.45);
    // An ankle without a slice of its own (holes, or no narrowest level found)
    // stands where the other one's mirror image does: its centre was once read
    // uninitialised, which gave a few of populate's bodies a non-finite stance.
    for (int s = 0; s < 2; ++s)
      if (!ankle_seen[s] && ankle_seen[1 - s]) ankle_c[s] = Vec2(ankle_c[1 - s].x(), -ankle_c[1 - s].y());
    if (!ankle_seen[0] && !ankle_seen[1])
      throw InvalidInputError("no ankle found on either leg: not a whole standing person");
    out.stance_mm = std::abs(ankle_c[0].y() - ankle_c[1].y());
    out.ankle_height = ankle_z;
    // Feet: the points below the ankle, per side.
    double fl = 0, fbr = 0;
    for (int s = 0; s < 2; ++s) {
      double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
      C.for_z(0, 0.6 * ankle_z, [&](int i) {
        if ((s == 0) != (P(i, 1) > 0)) return;
        x0 = std::min(x0, P(i, 0)), x1 = std::max(x1, P(i, 0));
        y0 = std::min(y0, P(i, 1)), y1 = std::max(y1, P(i, 1));
      });
      fl += x1 - x0, fbr += y1 - y0;
    }
    A["footlength"] = fl / 2;
    A["footbreadthhorizontal"] = fbr / 2;
  }

  // Neck (§6): the jugular notch on the front centre line and the cervicale on
  // the back, each where the profile turns from the trunk's slope to the neck's.
  double z_su = kNaN, z_ce = kNaN, x_su = 0, x_ce = 0;
  {
    std::vector<double> zz, fx, bx;
    for (double z = z_ax + 0.01 * H; z < 0.93 * H; z += 3) {
      std::vector<double> xs;
      const Slab q = slab(C, horizontal(z), 1.5, 0.3 * H, [](const Vec3& p) { return std::abs(p.y()) < 10; });
      if (q.rows() < C.fewest(6)) continue;
      std::vector<double> x(q.rows());
      for (int i = 0; i < q.rows(); ++i) x[i] = q(i, 0);
      std::sort(x.begin(), x.end());
      const int k = std::min<int>(3, int(x.size()) / 2);
      zz.push_back(z);
      fx.push_back(std::accumulate(x.end() - k, x.end(), 0.0) / k);
      bx.push_back(std::accumulate(x.begin(), x.begin() + k, 0.0) / k);
    }
    // A row under the chin or the occiput sees the neck's far side only (or a
    // few stray points): an isolated spike. A running median of five removes it
    // while keeping the steps, which span several rows.
    auto median5 = [](const std::vector<double>& f) {
      std::vector<double> g(f.size());
      for (std::size_t i = 0; i < f.size(); ++i) {
        const std::size_t a = i >= 2 ? i - 2 : 0, b = std::min(i + 3, f.size());
        std::vector<double> w(f.begin() + std::ptrdiff_t(a), f.begin() + std::ptrdiff_t(b));
        std::nth_element(w.begin(), w.begin() + std::ptrdiff_t(w.size() / 2), w.end());
        g[i] = w[w.size() / 2];
      }
      return g;
    };
    fx = median5(fx);
    bx = median5(bx);
    // The jugular notch: where the front's steep drop from the chest to the neck
    // ends; the cervicale: where the back's steep step forward onto the neck
    // begins.
    auto slope = [&](const std::vector<double>& f, std::size_t i) {
      const std::size_t a = i >= 2 ? i - 2 : 0, b = std::min(i + 2, f.size() - 1);
      return b > a ? (f[b] - f[a]) / (zz[b] - zz[a]) : 0.0;
    };
    int kf = -1, kb = -1;
    {
      double steep = -0.6;
      int at = -1;
      for (std::size_t i = 0; i < zz.size(); ++i)
        if (zz[i] > z_ax + 0.02 * H && zz[i] < 0.9 * H && slope(fx, i) < steep) steep = slope(fx, i), at = int(i);
      if (at >= 0) {
        kf = at;
        while (kf + 1 < int(zz.size()) && slope(fx, kf) < -0.25) ++kf;
      }
    }
    // The back may step forward twice: the trapezius rising onto the shoulders'
    // back, then (after a short upright stretch) the neck's own back line; or
    // once, over a shelf where the back meets the neck. The cervicale is the foot
    // of the last step (a run of rows steeper than 0.6 holding one steeper than
    // 0.8, rising 15 mm or more): the last row of the stretch below it that
    // stays within 1.5 mm of the foot's depth. Its depth is the step's first
    // rise carried down to it (over a shelf, the neck's back, not the shoulders').
    //
    // A step may start on a gentle ramp (slopes 0.6-0.9) below its steep part:
    // its foot is then the last row before the first steeper than 0.9 (17 mm
    // under the truth's cervicale on a bench man, 5 mm now). And on a neck
    // that leans forward the back keeps rising at 0.9 or more for 40 mm and
    // more above the foot, with no upright neck above a step: the cervicale
    // then lies on no feature of the profile, 17-37 mm above the foot on five
    // bench men (against 0-2 mm where an upright neck follows the step, 21-27
    // mm above its foot), and it takes its usual height above the jugular
    // notch, 4.6% of stature (the bench men's mean; sd 0.6%).
    int kb_rise = -1;
    bool leaning = false;
    {
      int run_start = -1, rise_end = -1;
      bool run_steep = false;
      for (std::size_t i = 0; i <= zz.size(); ++i) {
        const bool in = i < zz.size() && zz[i] > z_ax + 0.04 * H && zz[i] < 0.92 * H && slope(bx, i) > 0.6;
        if (in) {
          if (run_start < 0) run_start = int(i), run_steep = false;
          run_steep = run_steep || slope(bx, i) > 0.8;
        } else if (run_start >= 0) {
          // A step, not a ripple: it carries the back at least 15 mm forward.
          if (run_steep && run_start > 0 && bx[i - 1] - bx[run_start - 1] >= 15) kb_rise = run_start, rise_end = int(i);
          run_start = -1;
        }
      }
      if (kb_rise > 0) {
        for (int i = kb_rise; i < rise_end; ++i)
          if (slope(bx, std::size_t(i)) > 0.9) {
            kb_rise = i;
            break;
          }
        int upright = kb_rise;
        const int n = int(zz.size());
        while (upright + 1 < n && !(slope(bx, std::size_t(upright)) < 0.9 && slope(bx, std::size_t(upright + 1)) < 0.9))
          ++upright;
        leaning = zz[std::size_t(upright)] - zz[std::size_t(kb_rise)] >= 40;
        kb = kb_rise - 1;
        while (kb + 1 < kb_rise + 3 && kb + 1 < int(zz.size()) && std::abs(bx[kb + 1] - bx[kb_rise - 1]) < 1.5) ++kb;
      }
    }
    const bool ffb = kf < 0;
    bool bfb = kb < 0;
    z_su = ffb ? 0.815 * H : zz[kf];
    z_ce = bfb ? 0.855 * H : zz[kb];
    x_su = ffb ? 0 : fx[kf];
    x_ce = bfb ? 0 : bx[kb];
    if (!bfb && kb + 2 < int(zz.size()))
      x_ce = std::max(x_ce, bx[kb + 1] - (bx[kb + 2] - bx[kb + 1]) / (zz[kb + 2] - zz[kb + 1]) * (zz[kb + 1] - zz[kb]));
    const char* ce_rule = bfb ? "§8 default: 85.5% of stature" : "§6: foot of the back profile's step onto the neck";
    // The back profile's depth at the first row at or above z.
    auto back_at = [&](double z) {
      std::size_t k = 0;
      while (k + 1 < zz.size() && zz[k] < z) ++k;
      return bx[k];
    };
    // A leaning neck (above). Where the rule below also holds (two bench men),
    // its 4% put the cervicale 15-16 mm low and the neck base's plane into the
    // trapezius (neck base girth +108 and +110 mm); 4.6% is 4-6 mm low.
    if (!bfb && leaning && !ffb) {
      bfb = true;
      z_ce = std::max(z_ce, z_su + 0.046 * H);
      x_ce = back_at(z_ce);
      ce_rule = "§8 default: 4.6% of stature above the jugular notch (the back rises onto a leaning neck)";
    }
    // A rounded upper back rises onto the neck without a step: the steepest part
    // of its profile lies below the jugular notch, which the cervicale never
    // does. Then the cervicale stands at its usual height above the notch.
    if (!bfb && z_ce < z_su + 0.025 * H) {
      bfb = true;
      z_ce = z_su + 0.04 * H;
      x_ce = back_at(z_ce);
      ce_rule = "§8 default: 4% of stature above the jugular notch (the back profile has no step)";
    }
    V["front_neck_height"] = z_su;
    V["cervicale_height"] = z_ce;
    landmark("suprasternale", z_su, ffb, ffb ? "§8 default: 81.5% of stature" : "§6: end of the front profile's drop onto the neck");
    landmark("cervicale", z_ce, bfb, ce_rule);
  }
  // Neck base: the plane through the two neck points; the neck: parallel to it,
  // up the neck.
  Vec3 nb_c, nb_n;
  double neck_half = 60;
  bool neck_base_trusted = false;
  {
    const Vec3 su(x_su, 0, z_su), ce(x_ce, 0, z_ce);
    const Vec3 d = su - ce;
    nb_n = Vec3(-d.z(), 0, d.x()).normalized();
    if (nb_n.z() < 0) nb_n = -nb_n;
    nb_c = 0.5 * (su + ce);
    const Plane pl = plane_with(nb_c, nb_n, d);
    // Within 1.5 half-depths of the centre: not the shoulders beside the neck.
    Contour c = neck_contour(C, pl, std::min(0.065 * H, 0.75 * d.norm()));
    // A hole in the scan over the neck (a patch the scanner missed; the
    // robustness sweeps cut up to a tenth of the surface away) may leave too
    // little of a section for a contour: that girth is then synthesis's prior,
    // flagged (a head above the neck is still required below).
    if (c.ok) {
      V["neck_base_girth"] = c.round_girth();
      neck_half = 0.5 * c.extent_v();
    }
    const double hs = H / 1700.0;
    const Plane pm = plane_with(nb_c + 32 * hs * nb_n + 6 * hs * Vec3::UnitX(), nb_n, d);
    Contour m = contour_of(slab(C, pm, 2.0, std::min(0.05 * H, 0.7 * d.norm())));
    if (!c.ok || !m.ok)
      landmark("neck", z_su, true, "§8 default: a hole over the neck; synthesis's prior for its girth");
    if (m.ok) {
      // The girth square to the neck's axis, which the plane of the neck points
      // only approximates: the least over tilts of up to 12 degrees about the
      // lateral axis (an oblique cut is longer).
      double neck_g = m.round_girth();
      for (double tilt : {-12.0, -6.0, 6.0, 12.0}) {
        const Eigen::AngleAxisd turn(tilt * kPi / 180, Vec3::UnitY());
        const Plane pt = plane_with(pm.c, turn * nb_n, turn * d);
        const Contour mt = contour_of(slab(C, pt, 2.0, std::min(0.05 * H, 0.7 * d.norm())));
        if (mt.ok && mt.polar.holes <= m.polar.holes + mt.polar.bins() / 8) neck_g = std::min(neck_g, mt.round_girth());
      }
      V["neck_girth"] = neck_g;
      // A neck base no larger than the mid-neck, or half as large again, is a
      // plane through misplaced neck points: synthesis keeps its prior then.
      neck_base_trusted = c.ok && V["neck_base_girth"] > 0.95 * neck_g && V["neck_base_girth"] < 1.45 * neck_g;
    }
  }
  // Head: its largest horizontal girth (the brow ring).
  {
    // From above the neck's top (the shoulders of a short neck reach 0.86 H).
    double best = 0, len = 0, br = 0, z_brow = 0.5 * (nb_c.z() + H);
    for (double z = std::max(0.86 * H, nb_c.z() + 70 * H / 1700.0); z < 0.96 * H; z += 3) {
      const Slab q = slab(C, horizontal(z), 1.5, 0.13 * H);
      if (q.rows() < C.fewest(20)) continue;
      const auto comps = components(q, 8 * C.cell_scale());
      const Contour c = contour_of(rows_of(q, comps[0].members));
      if (!c.ok) continue;
      const double g = c.round_girth();
      if (g > best) best = g, len = c.extent_u(), br = c.extent_v(), z_brow = z;
    }
    // No slice of the head (a hole over it): synthesis takes its priors for
    // the head's girth, length and breadth, flagged as a default.
    if (best > 0) {
      V["head_girth"] = best;
      A["headlength"] = len;
      A["headbreadth"] = br;
    }
    landmark("brow", z_brow, best <= 0,
             best > 0 ? "largest horizontal girth of the head"
                      : "§8 default: no slice of the head above the neck (a hole over it?): synthesis's priors");
  }

  // Shoulders: the top profile from the side of the neck outwards breaks where
  // the shoulder line meets the arm: the acromion.
  Vec3 acro[2];
  {
    // The shoulder's top half-way from the side neck point to the acromion.
    std::optional<Vec3> shoulder_top[2];
    for (int s = 0; s < 2; ++s) {
      const double sy = s == 0 ? 1 : -1;
      // The profile in the coronal band through the arm's axis, 12 mm either
      // side: further back the trapezius rises above the shoulder line and hides
      // the break. A band of 25 mm either side took its top from the shoulder's
      // crown in front of or behind the axis (acromion +2.1 mm on the bench's
      // 100 bodies, one man +15 with his shoulder breadth -59; now -0.2, and
      // +5 at most). Each column's top is its third-highest point (range noise
      // lifts the very highest).
      const double x_arm = arm[s].p.x();
      // The columns every 3 mm, filled in one pass over the band's points (a
      // pass per column was about 6% of process_scan's time).
      std::vector<double> ys;
      for (double y = neck_half + 10; y < neck_half + 0.17 * H; y += 3) ys.push_back(y);
      std::vector<std::array<double, 3>> t3(ys.size(), {-1e18, -1e18, -1e18});
      const double column_half = 1.5 * C.sparsity();
      C.for_z_points(z_ax, 0.9 * H, [&](int, const Vec3& p) {
        if (ys.empty() || std::abs(p.x() - x_arm) > 12) return;
        const double y = sy * p.y();
        // The columns within column_half of y, by the division, then each
        // tested as the pass per column did.
        const int k0 = std::max(0, int(std::floor((y - column_half - ys[0]) / 3)) - 1);
        const int k1 = std::min(int(ys.size()) - 1, int(std::ceil((y + column_half - ys[0]) / 3)) + 1);
        for (int k = k0; k <= k1; ++k) {
          if (std::abs(y - ys[std::size_t(k)]) >= column_half) continue;
          auto& t = t3[std::size_t(k)];
          const double z = p.z();
          if (z > t[0]) t[2] = t[1], t[1] = t[0], t[0] = z;
          else if (z > t[1]) t[2] = t[1], t[1] = z;
          else if (z > t[2]) t[2] = z;
        }
      });
      std::vector<double> yy, tz;
      for (std::size_t k = 0; k < ys.size(); ++k)
        if (t3[k][2] > -1e17) yy.push_back(ys[k]), tz.push_back(t3[k][2]);
      // Skip the head and the neck: from where the top is below the neck base.
      std::size_t a = 0;
      while (a < yy.size() && tz[a] > z_ce + 0.02 * H) ++a;
      yy.erase(yy.begin(), yy.begin() + a), tz.erase(tz.begin(), tz.begin() + a);
      // The profile is the shoulder line (sloping 0.2-0.6), then past the
      // acromion the steeper top of the arm (one or two more breaks further
      // out, the deltoid's and the arm's, by the abduction). The acromion is the
      // first break of the outer shoulder: where the slope of the profile 15 mm
      // outside a point exceeds that of the 30 mm inside it by a local maximum
      // of at least 0.25, onto a descent of at least 0.55. (Breaks of the inner
      // shoulder, from the flat beside the neck onto the shoulder line, are
      // milder descents.)
      auto slope_over = [&](double y0, double y1) {
        double n = 0, sy_ = 0, sz = 0, syy = 0, syz = 0;
        for (std::size_t i = 0; i < yy.size(); ++i)
          if (yy[i] >= y0 - 1e-9 && yy[i] <= y1 + 1e-9)
            n += 1, sy_ += yy[i], sz += tz[i], syy += yy[i] * yy[i], syz += yy[i] * tz[i];
        const double v = syy - sy_ * sy_ / std::max(n, 1.0);
        return n >= 4 && v > 1e-9 ? -(syz - sy_ * sz / n) / v : kNaN;
      };
      std::vector<double> bend(yy.size(), kNaN), sr(yy.size(), kNaN), sl(yy.size(), kNaN);
      for (std::size_t i = 0; i < yy.size(); ++i) {
        if (yy[i] - yy.front() < 30 || yy.back() - yy[i] < 15) continue;
        sl[i] = slope_over(yy[i] - 30, yy[i]), sr[i] = slope_over(yy[i], yy[i] + 15);
        bend[i] = sr[i] - sl[i];
      }
      // A local maximum of the bend in the outer 65% of the profile.
      auto bend_peak = [&](std::size_t i) {
        return std::isfinite(bend[i]) && yy[i] - yy.front() >= 0.35 * (yy.back() - yy.front()) &&
               !(bend[i - 1] > bend[i]) && !(bend[i + 1] > bend[i]);
      };
      int k = -1;
      for (std::size_t i = 1; i + 1 < yy.size(); ++i) {
        if (bend_peak(i) && bend[i] >= 0.25 && sr[i] >= 0.55 && sl[i] < 0.65) {
          k = int(i);
          break;
        }
      }
      // How far out an acromion can be (100 bench bodies): up to 4.3% of
      // stature outside the armpit's crease, 4.1% outside the chest's half
      // breadth under the armpits, 4.8% outside the arm's axis at its height.
      // An abducted arm on a heavy man's round shoulder continues the shoulder
      // line's slope: the first sharp break is then where the coronal band
      // leaves the arm's top, 7.2-7.4% outside the first two on one bench man
      // (shoulder breadth +169 mm), 6-7% outside the axis on the heaviest man
      // of 200 (+180 and +141 mm). Beyond 5% of the first two, or 5.5% of the
      // axis, the break is that; the acromion is then the profile's sharpest
      // bend inside those bounds, however mild.
      if (k >= 0) {
        double limit = 0.5 * A["chestbreadth"] + 0.05 * H;
        if (std::isfinite(crease_y[s])) limit = std::min(limit, crease_y[s] + 0.05 * H);
        if (const double ya = arm[s].y_at(tz[k]); std::isfinite(ya)) limit = std::min(limit, sy * ya + 0.055 * H);
        if (yy[k] > limit) {
          int m = -1;
          for (std::size_t i = 1; i + 1 < yy.size() && yy[i] <= limit; ++i)
            if (bend_peak(i) && bend[i] > 0 && (m < 0 || bend[i] > bend[std::size_t(m)])) m = int(i);
          k = m;
        }
      }
      const bool fb = k < 0;
      acro[s] = fb ? Vec3(0, sy * 0.115 * H, 0.815 * H) : Vec3(x_arm, sy * yy[k], tz[k]);
      // The break, between the columns: the knot of a two-line fit to the
      // profile over the bend's own window (30 mm inside, 15 outside), within a
      // column either side. The bend's column stood outside it: shoulder
      // breadth +3.0 mm on the bench's 100 bodies (MAE 4.0), now +0.9 (2.8);
      // armscye girth, whose loop's top is the acromion ring's side point,
      // +5.3 -> +3.9. (Searched two columns either side, the knot took some
      // rounded shoulders' inner slope: breadth +0.5 but MAE 3.0, two women
      // -13 and -14.) The height stays the column's: the knot's own, on the
      // fitted lines, stands above the rounded corner (acromion height -0.2 ->
      // +1.6).
      if (!fb) {
        const double yk = yy[std::size_t(k)];
        std::vector<double> wy, wz;
        for (std::size_t i = 0; i < yy.size(); ++i)
          if (yy[i] >= yk - 30 && yy[i] <= yk + 15) wy.push_back(yy[i]), wz.push_back(tz[i]);
        const double t = two_line_knot(wy, wz, yk - 3, yk + 3, 0.5, false);
        if (std::isfinite(t)) acro[s].y() = sy * t;
      }
      // Of every third column inside the acromion (9 mm apart), the one
      // nearest half-way out, its range noise smoothed by a running median of
      // five columns: where the tape passes over the top of the shoulder.
      int half = -1;
      const double ym = 0.5 * (neck_half + (fb ? 0.0 : yy[std::size_t(k)]));
      for (int i = 2; i + 2 <= k; i += 3)
        if (half < 0 || std::abs(yy[std::size_t(i)] - ym) < std::abs(yy[std::size_t(half)] - ym)) half = i;
      if (half >= 0) {
        double w[5];
        for (int j = 0; j < 5; ++j) w[j] = tz[std::size_t(half - 2 + j)];
        std::nth_element(w, w + 2, w + 5);
        shoulder_top[s] = Vec3(x_arm, sy * yy[std::size_t(half)], w[2]);
      }
      landmark(s == 0 ? "acromion_left" : "acromion_right", acro[s].z(), fb,
               fb ? "§8 default: 81.5% of stature" : "knot of a two-line fit to the shoulder's top profile");
    }
    V["acromion_height"] = 0.5 * (acro[0].z() + acro[1].z());
    V["shoulder_breadth"] = std::abs(acro[0].y() - acro[1].y());
    A["biacromialbreadth"] = V["shoulder_breadth"];
    // Sex, for synthesis's priors: Fisher's linear discriminant of ANSUR II's
    // training rows on ln(chest / buttock circumference) and ln(biacromial /
    // hip breadth), which misreads 9% of its women and 6% of its men. The
    // bust's prominence over the girth 4% of stature under it, kept for a scan
    // without those four, calls most men women: 14 of the bench's first 20 (a
    // man's chest tapers as much), who were then built from the women's priors.
    {
      const double bg = V["bust_girth"], hg = V["hip_girth"], sb = V["shoulder_breadth"], hb = V["hip_breadth"];
      if (bg > 0 && hg > 0 && sb > 0 && hb > 0) {
        out.female = 34.24 * std::log(bg / hg) + 25.47 * std::log(sb / hb) <= 2.092;
      } else {
        const Level b = level_at(z_bust), u = level_at(z_bust - 0.04 * H);
        out.female = b.girth - u.girth > 0.06 * b.girth;
      }
    }
    // Shoulder length: from the side neck point (the lateral point of the neck
    // base section) to the acromion, through the shoulder's top profile half
    // way out, as the model's tape runs through one ring between them. On the
    // bench's first 40 bodies: -2.6 mm (sd 4.6); the chord read -4.3, the
    // whole profile +3.8 (the band's top rides over the trapezius).
    double sl = 0;
    for (int s = 0; s < 2; ++s) {
      const Vec3 side_neck(nb_c.x(), (s == 0 ? 1 : -1) * neck_half, nb_c.z());
      const auto& q = shoulder_top[s];
      sl += q ? (*q - side_neck).norm() + (acro[s] - *q).norm() : (acro[s] - side_neck).norm();
    }
    V["shoulder_length"] = sl / 2;
  }

  // Navel (§6 rules 4-6): a dimple on the front centre line between hip and
  // waist; without one, the belly's most anterior point; else the default
  // proportion.
  double z_om = kNaN;
  {
    std::vector<double> zz, fx;
    // Rule 4 looks at the front near the centre line, in columns 4 mm apart
    // out to 24 mm either side of the mid-sagittal plane, each the median x of
    // the front's points within 6 mm of it (on a sparse scan wider, and the
    // rule then weaker). Pits are looked for in the columns within 12 mm of
    // the plane (the orientation's yaw may miss the navel by a few degrees);
    // the outer ones are their lateral neighbours. The polar contour's front
    // will not do: it is a sector's inner-band median over 10 mm of a belly,
    // which halves a navel's depth.
    constexpr int kColumns = 13;
    const double line_half = 2.0 * C.sparsity(), line_band = 6.0 * C.sparsity();
    std::vector<std::array<double, kColumns>> cols;
    std::array<std::vector<double>, kColumns> xs;
    auto front_columns = [&](const Level& l) {
      for (auto& x : xs) x.clear();
      const double x_mid = 0.5 * (l.front + l.back);
      C.for_z_points(l.z - line_half, l.z + line_half, [&](int, const Vec3& p) {
        if (p.x() <= x_mid) return;
        for (int k = 0; k < kColumns; ++k)
          if (std::abs(p.y() - 4.0 * (k - kColumns / 2)) < line_band) xs[std::size_t(k)].push_back(p.x());
      });
      std::array<double, kColumns> f;
      for (std::size_t k = 0; k < f.size(); ++k) {
        auto& x = xs[k];
        f[k] = kNaN;
        if (int(x.size()) < C.fewest(6)) continue;
        std::nth_element(x.begin(), x.begin() + std::ptrdiff_t(x.size() / 2), x.end());
        f[k] = x[x.size() / 2];
      }
      return f;
    };
    // An apple-shaped body's natural waist is at its hip (see the waist and the
    // default below): its navel is looked for up to 15% of stature over the hip.
    const double z_top = z_waist > z_hip + 100 ? z_waist : z_hip + 0.15 * H;
    for (const auto& l : torso)
      if (l.z > z_hip + 20 && l.z < z_top - 5) zz.push_back(l.z), fx.push_back(l.front), cols.push_back(front_columns(l));
    std::string rule;
    bool fb = false;
    // Dimple: a pit, not a fold. Its depth is the lesser of how far a column
    // dips below the line of its neighbours 12 mm above and below, and below
    // the columns 12 mm either side; the deepest over 2.5 mm, away from the
    // hip and the waist, is the navel. On the bench's two hundred bodies (whose
    // navels are 8 mm deep, SynthesisResult::navel) the deepest pit is 3.0 mm
    // or more on 199 (1.5 on the other, which rule 5 then takes); scanned
    // without their navels, none is deeper than 1.8 mm.
    // Each level's pit depth: the deepest of its columns (-inf at the ends,
    // which lack the neighbours 12 mm away).
    std::vector<double> pit(zz.size(), -std::numeric_limits<double>::infinity());
    for (int i = 4; i + 4 < int(zz.size()); ++i)
      for (std::size_t k = 3; k + 3 < std::size_t(kColumns); ++k) {
        const double dip = 0.5 * (cols[i - 4][k] + cols[i + 4][k]) - cols[i][k];
        const double lat = 0.5 * (cols[i][k - 3] + cols[i][k + 3]) - cols[i][k];
        if (std::isfinite(dip) && std::isfinite(lat)) pit[i] = std::max(pit[i], std::min(dip, lat));
      }
    double deepest = 2.5;
    int i_pit = -1;
    for (int i = 4; i + 4 < int(zz.size()); ++i) {
      if (zz[i] < z_hip + 0.04 * H || zz[i] > z_top - 0.01 * H) continue;
      if (pit[i] > deepest) deepest = pit[i], i_pit = i;
    }
    // The pit is some 28 mm across, so its depth is level over several of the
    // 3 mm levels, and which of them is deepest is the scan's noise: the
    // navel is their centre, weighted by depth, over the levels next to the
    // deepest that are at least half as deep. (One bench woman's deepest level
    // moved 9 mm when the crotch, where the levels start, moved 11 mm.)
    if (i_pit >= 0) {
      double w = 0, wz = 0;
      for (int dir : {-1, +1})
        for (int i = dir < 0 ? i_pit : i_pit + 1; i >= 4 && i + 4 < int(zz.size()) && pit[i] >= 0.5 * deepest; i += dir)
          w += pit[i], wz += pit[i] * zz[i];
      z_om = wz / w;
    }
    if (std::isfinite(z_om)) {
      rule = "§6 rule 4: navel dimple on the front centre line";
    }
    // Rule 5 looks between the hip and the natural waist only.
    while (!zz.empty() && zz.back() >= z_waist - 5) zz.pop_back(), fx.pop_back();
    if (!std::isfinite(z_om) && zz.size() > 8) {
      // The belly's apex, when it stands out from both ends: 4 mm over the
      // hip's side, 2 over the waist's (a belly that only levels off under
      // the waist, 2-4 mm over it, was left to the default, 34 mm high on one
      // bench woman).
      const auto it = std::max_element(fx.begin(), fx.end());
      const int i = int(it - fx.begin());
      if (i > 1 && i + 2 < int(fx.size()) && *it > fx.front() + 4 && *it > fx.back() + 2)
        z_om = zz[i], rule = "§6 rule 5: most anterior point of the abdomen";
    }
    if (!std::isfinite(z_om)) {
      // ANSUR II means: the navel lies 0.76 (women) to 0.83 (men) of the way
      // from the buttock to the natural waist (its waist half-way between
      // the tenth rib and the iliac crest; the sd is 0.09, 15-19 mm, and
      // stature and crotch height explain little more). Between the scan's
      // hip and smallest girth, on the bench's first draw: 0.73 (women) and
      // 0.79 (men), which the default takes; the sex is the discriminant's.
      // An apple-shaped body has no waist above the hip: then 60% of stature.
      fb = true;
      if (z_waist > z_hip + 100) {
        const double f = out.female ? 0.73 : 0.79;
        z_om = std::clamp(z_hip + f * (z_waist - z_hip), z_hip + 40, z_waist - 15);
        rule = fmt::format("§8 default: {:.2f} of the way from the hip to the natural waist", f);
      } else {
        z_om = std::max(0.601 * H, z_hip + 40);
        rule = "§8 default: 60% of stature";
      }
    }
    const Level l = level_at(z_om);
    V["omphalion_height"] = z_om;
    V["omphalion_waist_girth"] = l.girth;
    V["waist_breadth"] = l.breadth;
    V["waist_depth"] = l.depth;
    landmark("omphalion", z_om, fb, rule);
  }

  // Upper-trunk depth: the front-back extent of the centre line at mid-armscye
  // (where across back and front are taken), over the depth synthesis gives
  // that ring for this bust depth (0.82 of it, times the square root of the
  // factor). It sets the shoulder rings' depth, which no survey measurement
  // fixes, and through it the armholes, the across lengths and the tapes over
  // the shoulder.
  {
    const double z_across = 0.5 * (z_ax + V["acromion_height"]);
    const Slab q = slab(C, horizontal(z_across), 1.5, 0.3 * H, [](const Vec3& p) { return std::abs(p.y()) < 10; });
    if (q.rows() >= 12 && V["bust_depth"] > 0) {
      std::vector<double> x(q.rows());
      for (int i = 0; i < q.rows(); ++i) x[i] = q(i, 0);
      std::sort(x.begin(), x.end());
      const int k = 3;
      const double depth = (std::accumulate(x.end() - k, x.end(), 0.0) - std::accumulate(x.begin(), x.begin() + k, 0.0)) / k;
      const double ratio = depth / (0.82 * V["bust_depth"]);
      out.trunk_depth_factor = ratio * ratio;
    }
  }

  // Arms: girths of sections square to each arm's axis; the elbow and the wrist
  // are the narrowest places of the upper and the lower half.
  {
    double upper = 0, arm_len = 0, wrist = 0, biceps = 0, forearm = 0, hand_len = 0, hand_br = 0;
    bool elbow_default[2] = {false, false};
    double elbow_z[2] = {0, 0};
    for (int s = 0; s < 2; ++s) {
      const ArmAxis& a = arm[s];
      // The axis point at the acromion's height and the far end of the arm.
      const double t0 = (acro[s].z() - a.p.z()) / a.d.z();
      const Vec3 top = a.p + t0 * a.d;
      double t_end = 0;
      C.for_z_points(0, acro[s].z(), [&](int, const Vec3& x) {
        const Vec3 d = x - top;
        const double t = d.dot(a.d);
        if ((d - t * a.d).norm() < 1.3 * a.r) t_end = std::max(t_end, t);
      });
      std::vector<double> tt, gg, ww;
      std::vector<Contour> cs;
      const Vec3 up_out = Vec3(0, s == 0 ? 1 : -1, 0).cross(a.d).cross(a.d).normalized();
      for (double t = 0.12 * t_end; t < 0.98 * t_end; t += 8) {
        const Plane pl = plane_with(top + t * a.d, a.d, Vec3::UnitX());
        // Only the arm: not the hip or the thigh beside the hand.
        Slab q = slab(C, pl, 2.0, std::min(0.045 * H, 1.5 * a.r));
        // An arm hanging close: the slab also holds the torso beside it. The
        // connected part nearest the axis is the arm, as in the sections' fit.
        if (q.rows() >= C.fewest(20)) q = nearest_part(C, q);
        Contour c = contour_of(q, 48);
        if (!c.ok) continue;
        tt.push_back(t), gg.push_back(c.round_girth()), ww.push_back(std::max(c.extent_u(), c.extent_v()));
        cs.push_back(c);
      }
      (void)up_out;
      if (tt.size() < 10) throw InvalidInputError("an arm is missing or broken: not a whole standing person");
      auto argmin_in = [&](double f0, double f1) {
        double m = 1e18;
        int at = -1;
        for (std::size_t i = 0; i < tt.size(); ++i)
          if (tt[i] >= f0 * t_end && tt[i] <= f1 * t_end && gg[i] < m) m = gg[i], at = int(i);
        return at;
      };
      const int ie = argmin_in(0.35, 0.55), iw = argmin_in(0.62, 0.85);
      if (ie < 0 || iw < 0) throw InvalidInputError("an arm is missing or broken: not a whole standing person");
      // The wrist as a place: the girth keeps falling into a flat hand, but the
      // breadth is least at the wrist and widens over the hand; the first
      // section within 1 mm of the least breadth of the lower arm.
      int iwp = iw;
      {
        double wmin = 1e18;
        for (std::size_t i = 0; i < tt.size(); ++i)
          if (tt[i] >= 0.62 * t_end && tt[i] <= 0.85 * t_end) wmin = std::min(wmin, ww[i]);
        for (std::size_t i = 0; i < tt.size(); ++i)
          if (tt[i] >= 0.62 * t_end && tt[i] <= 0.85 * t_end && ww[i] <= wmin + 1) {
            iwp = int(i);
            break;
          }
      }
      // The elbow as a place: the narrowest upper arm only where it is a dip the
      // forearm's girth rises out of (by 1.5% within a tenth of the arm); an arm
      // that tapers all the way (the forearm no fuller than the elbow) has the
      // elbow at the ANSUR II proportion (shoulder-elbow length 0.614 of the
      // sleeve outseam, both sexes' means), flagged.
      bool elbow_dip = false;
      for (std::size_t i = 0; i < tt.size(); ++i)
        if (tt[i] > tt[ie] && tt[i] <= tt[ie] + 0.1 * t_end && gg[i] >= 1.015 * gg[ie]) elbow_dip = true;
      elbow_dip = elbow_dip && tt[ie] > 0.36 * t_end;
      elbow_default[s] = !elbow_dip;
      // Lengths from the acromion along the arm's top line.
      const double tw = tt[iwp];
      double te = tt[ie];
      if (!elbow_dip) {
        // The axis point whose distance from the acromion is that share of the
        // wrist's (bisection along the axis).
        const double want = 0.614 * (acro[s] - (top + tw * a.d)).norm();
        double lo = 0, hi = tw;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          ((acro[s] - (top + mid * a.d)).norm() < want ? lo : hi) = mid;
        }
        te = 0.5 * (lo + hi);
      }
      elbow_z[s] = (top + te * a.d).z();
      upper += (acro[s] - (top + te * a.d)).norm();
      arm_len += (acro[s] - (top + tw * a.d)).norm();
      wrist += gg[iw];
      double fmax = 0, hw = 0;
      for (std::size_t i = 0; i < tt.size(); ++i) {
        if (tt[i] >= te && tt[i] < tw) fmax = std::max(fmax, gg[i]);
        else if (tt[i] >= tw) hw = std::max(hw, ww[i]);
      }
      // Synthesis's upper arm ring lies half-way down the upper arm with 0.9 of
      // the flexed biceps' girth: the girth there, over 0.9. (The largest girth
      // above the elbow is the deltoid's, or the shoulder's where the slab
      // reaches the torso: 40-70 mm over, which made the elbows synthesis
      // derives from it as much too large where their own slices are refused.)
      std::size_t im = 0;
      for (std::size_t i = 0; i < tt.size(); ++i)
        if (std::abs(tt[i] - 0.5 * te) < std::abs(tt[im] - 0.5 * te)) im = i;
      biceps += gg[im] / 0.9;
      forearm += fmax, hand_br += hw;
      hand_len += t_end - tw;
    }
    for (int s = 0; s < 2; ++s)
      landmark(s == 0 ? "elbow_left" : "elbow_right", elbow_z[s], elbow_default[s],
               elbow_default[s] ? "§8 default: 0.614 of the acromion-wrist distance (ANSUR II means)"
                                : "narrowest upper arm, a dip the forearm rises out of");
    V["upper_arm_length"] = upper / 2;
    V["arm_length"] = arm_len / 2;
    V["wrist_girth"] = wrist / 2;
    A["bicepscircumferenceflexed"] = biceps / 2;
    A["forearmcircumferenceflexed"] = forearm / 2;
    A["handlength"] = hand_len / 2;
    A["handbreadth"] = 0.8 * hand_br / 2;
  }

  // Surface lengths over the trunk: crotch length (front and back centre lines
  // and the crotch between them) and vertical trunk girth, as sections of the
  // trunk by planes.
  {
    const double zo = V["omphalion_height"];
    auto section_length = [&](const Plane& pl, double rmax, double z_cut, const Vec3* close_at) {
      Contour c = contour_of(slab(C, pl, 2.0, rmax), 180, false);
      if (!c.ok) return kNaN;
      std::vector<Vec3> pts;
      for (int j = 0; j < c.polar.bins(); ++j) {
        const Vec2 q = c.polar.point(j);
        pts.push_back(pl.c + q.x() * pl.u + q.y() * pl.v);
      }
      // The closed curve below z_cut, from the first crossing to the last.
      double L = 0;
      int n = int(pts.size());
      for (int j = 0; j < n; ++j) {
        const Vec3 a = pts[j], b = pts[(j + 1) % n];
        if (a.z() <= z_cut && b.z() <= z_cut) L += (b - a).norm();
      }
      (void)close_at;
      return L;
    };
    // Crotch length: the mid-sagittal section below the navel, as a taut tape
    // lies on it: bridging the hollows (the buttocks' cleft, the small of the
    // back) and not below the crotch, where the section's contour sags into
    // the gap between the thighs. Its length is the convex hull's, less the
    // chord across the top at the navel's level.
    const Plane pc = plane_with(Vec3(0.5 * (torso.front().front + torso.front().back), 0, 0.5 * (zc + zo)), Vec3::UnitY(), Vec3::UnitX());
    V["crotch_length"] = kNaN;
    if (Contour c = contour_of(slab(C, pc, 2.0, 0.3 * H), 180, false); c.ok) {
      const int n = c.polar.bins();
      std::vector<Vec3> pts(static_cast<std::size_t>(n));
      for (int j = 0; j < n; ++j) {
        const Vec2 q = c.polar.point(j);
        pts[std::size_t(j)] = pc.c + q.x() * pc.u + q.y() * pc.v;
      }
      std::vector<Vec2> below, cross;
      for (int j = 0; j < n; ++j) {
        const Vec3 a = pts[std::size_t(j)], b = pts[std::size_t((j + 1) % n)];
        if (a.z() <= zo) below.push_back(Vec2(a.x(), std::max(a.z(), zc)));
        if ((a.z() - zo) * (b.z() - zo) < 0) {
          const Vec3 m = a + (zo - a.z()) / (b.z() - a.z()) * (b - a);
          below.push_back(Vec2(m.x(), m.z()));
          cross.push_back(Vec2(m.x(), m.z()));
        }
      }
      if (cross.size() == 2) {
        Points2 q(Eigen::Index(below.size()), 2);
        for (std::size_t i = 0; i < below.size(); ++i) q.row(Eigen::Index(i)) = below[i].transpose();
        V["crotch_length"] = hull_perimeter(q) - (cross[0] - cross[1]).norm();
      }
    }
    // Vertical trunk girth: the section by the plane through the crotch and the
    // middle of the right shoulder that contains the front-back direction.
    const Vec3 mid(0, 0.5 * (-neck_half + acro[1].y()), 0.5 * (acro[1].z() + z_su));
    const double k = mid.y() / (mid.z() - zc);
    const Vec3 n = Vec3(0, 1, -k).normalized();
    const Plane pv = plane_with(Vec3(0.5 * (torso.front().front + torso.front().back), k * (0.5 * (zc + mid.z()) - zc), 0.5 * (zc + mid.z())), n, Vec3::UnitX());
    V["vertical_trunk_girth"] = section_length(pv, 0.5 * H, mid.z() + 30, nullptr);
  }

  // The ANSUR names of the catalogue values, for synthesis (but the vertical
  // trunk girth, whose cloud estimate errs by more than the population's
  // spread against synthesis truth: synthesis takes its prior instead. The
  // shoulder length was its prior too while the cloud took the chord; the
  // prior read 6.6 mm short on the bench, the profile's path 2.1).
  for (const auto& m : builtin_catalogue().measurements) {
    static const std::set<std::string> kUntrusted = {"vertical_trunk_girth"};
    if (kUntrusted.count(m.name) || (m.name == "neck_base_girth" && !neck_base_trusted)) continue;
    if (!m.ansur.empty() && V.count(m.name) && std::isfinite(V[m.name])) A[m.ansur] = V[m.name];
  }
}

}  // namespace

CloudMeasures measure_cloud(const Points& points) {
  if (points.rows() < 1000) throw InvalidInputError("too few points to find a body");
  Cloud cloud(points);
  CloudMeasures out;
  Detector d{cloud, out, 0, {}};
  d.run();
  return out;
}

namespace {

// Cardinal-spline key points and tension of one section fitted to target radii
// at the ring's angles (Wang-Qin-Guan eq. 5), by least squares.
struct SectionResidual {
  const std::vector<double>* angles;
  const std::vector<double>* target;
  int K;
  bool operator()(double const* const* x, double* res) const {
    Eigen::VectorXd r(K);
    for (int k = 0; k < K; ++k) r[k] = x[0][k];
    const Points2 contour = section_contour(r, x[0][K]);
    const std::vector<double> rr = polar_resample(contour, *angles);
    for (std::size_t j = 0; j < rr.size(); ++j) res[j] = rr[j] - (*target)[j];
    return true;
  }
};

void fit_section(Section& s, const std::vector<double>& angles, const std::vector<double>& target,
                 SectionFit& fit) {
  const int K = int(s.radii.size());
  std::vector<double> x(K + 1);
  for (int k = 0; k < K; ++k) x[k] = s.radii[k];
  x[K] = s.tension;
  ceres::Problem problem;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<SectionResidual>(
      new SectionResidual{&angles, &target, K});
  cost->AddParameterBlock(K + 1);
  cost->SetNumResiduals(int(angles.size()));
  problem.AddResidualBlock(cost, nullptr, x.data());
  for (int k = 0; k < K; ++k) problem.SetParameterLowerBound(x.data(), k, 2.0);
  problem.SetParameterLowerBound(x.data(), K, -0.5);
  problem.SetParameterUpperBound(x.data(), K, 0.9);
  ceres::Solver::Options o;
  o.max_num_iterations = 25;
  o.linear_solver_type = ceres::DENSE_QR;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  for (int k = 0; k < K; ++k) s.radii[k] = x[k];
  s.tension = x[K];
  SectionResidual f{&angles, &target, K};
  std::vector<double> res(angles.size());
  const double* px = x.data();
  f(&px, res.data());
  double ss = 0, mx = 0;
  for (double e : res) ss += e * e, mx = std::max(mx, std::abs(e));
  fit.rms_mm = std::sqrt(ss / std::max<std::size_t>(1, res.size()));
  fit.max_mm = mx;
}

// The torso under the armpits, where the chest girth is taken. At the crease
// the arm joins the slice, and just below it the slice may still hold part of
// the arm's top, which the arm's axis (fitted further down the arm) leaves
// out: of the slices 5-14 mm below the crease, the one of least girth; none
// broader than the torso at the bust by more than 10 mm (an arm's width).
Contour armpit_slice(Detector& d, double z_armpit, double z_bust) {
  const Contour bust = d.torso_slice(z_bust);
  Contour best;
  if (!bust.ok) return best;
  for (double dz = 5; dz <= 14; dz += 3) {
    Contour c = d.torso_slice(z_armpit - dz);
    if (!c.ok || c.extent_v() > bust.extent_v() + 10) continue;
    if (!best.ok || c.girth() < best.girth()) best = std::move(c);
  }
  return best;
}

// The sectors of a torso slice that the scan did not see, taken again from the
// synthesised section (the shape prior, Wang-Qin-Guan §3) instead of from the
// slice's own hole fill. The torso's sides under hanging arms are the usual
// such holes, and their middles are the slice's breadth: the thin-plate fill
// (§5.4) carries the rounding of the visible corners on across a side that is
// flat, and read the sides 5-8 mm out on bench_scan's men (bust breadth +14 mm
// on one, with his visible ends within 1 mm of the truth). The prior, scaled to
// the seen sectors' radii, is shifted over each run of holes so that it meets
// the data at both of the run's ends. `centre` is the slice's, relative to the
// section's.
void fill_from_prior(Polar& p, const Section& sec, const Vec2& centre) {
  const int B = p.bins();
  if (p.holes == 0 || p.holes > B / 2) return;
  Points2 prior = section_contour(sec.radii, sec.tension);
  prior.rowwise() -= centre.transpose();
  std::vector<double> angles(std::size_t(B), 0.0);
  for (int j = 0; j < B; ++j) angles[std::size_t(j)] = p.angle(j);
  std::vector<double> rp = polar_resample(prior, angles);
  double seen_data = 0, seen_prior = 0;
  for (int j = 0; j < B; ++j)
    if (p.seen[j]) seen_data += p.r[j], seen_prior += rp[std::size_t(j)];
  if (!(seen_prior > 0)) return;
  for (double& r : rp) r *= seen_data / seen_prior;
  auto wrap = [B](int j) { return ((j % B) + B) % B; };
  for (int j = 0; j < B; ++j) {
    if (p.seen[j] || p.seen[wrap(j - 1)] == 0) continue;  // the first hole of a run
    int b = j;
    while (!p.seen[wrap(b)]) ++b;
    const int a = j - 1, n = b - a;
    const double da = p.r[wrap(a)] - rp[std::size_t(wrap(a))], db = p.r[wrap(b)] - rp[std::size_t(wrap(b))];
    const double lo = 0.8 * std::min(p.r[wrap(a)], p.r[wrap(b)]), hi = 1.25 * std::max(p.r[wrap(a)], p.r[wrap(b)]);
    for (int k = a + 1; k < b; ++k) {
      const double t = double(k - a) / n;
      p.r[std::size_t(wrap(k))] = std::clamp(rp[std::size_t(wrap(k))] + da + (db - da) * t, lo, hi);
    }
  }
}

// Convex-hull perimeter of a section's ring sampled at `angles`, as measure()
// takes a girth.
double ring_girth(const Section& s, const std::vector<double>& angles) {
  const std::vector<double> r = polar_resample(section_contour(s.radii, s.tension), angles);
  Points2 q(int(angles.size()), 2);
  for (int j = 0; j < q.rows(); ++j) q.row(j) << r[j] * std::cos(angles[j]), r[j] * std::sin(angles[j]);
  return hull_perimeter(q);
}

// Synthesis places the natural waist section where the ANSUR proxies it is given
// put it (the tenth rib and iliac crest heights, here both the cloud's waist
// level) before it sets the soles on the floor, and no control of a measured
// height carries it back: it came out 2-10 mm above the cloud's waist, which the
// model's smallest girth then followed. It is moved to the cloud's level, kept
// between its neighbours.
void place_waist_section(FeatureModel& model, const Topology& topo, const CloudMeasures& m) {
  const auto it = m.ansur.find("tenthribheight");
  if (it == m.ansur.end() || !std::isfinite(it->second)) return;
  const double below = model.sections[topo.section("omphalion")].centre.z();
  const double above = model.sections[topo.section("underbust")].centre.z();
  if (!(above - below > 30)) return;
  model.sections[topo.section("waist")].centre.z() = std::clamp(it->second, below + 15, above - 15);
}

// The crotch length, the one surface length synthesis meets by a lever the
// scan does not see (the crotch ring's pinch). Synthesis meets the cloud's
// crotch length with its own hip ring; the hip ring is then fitted to the
// scan's slice. Where that slice holds a gluteal cleft deeper than
// synthesis's (it deepens the cleft only once its pinch is at its floor), the
// model's centre line runs into it: on the 22 of the bench's 100 bodies whose
// crotch is pinched, the model's crotch length fell 25-35 mm under the cloud's,
// which was within 2 mm of the truth. The crotch ring, which lies between the
// thighs and is not fitted, is rebuilt by synthesis's rule with the pinch that
// meets the cloud's crotch length again: regula falsi on measure(), which
// rises with the pinch, about 1 ms a step (3 on average, 8 at most on the
// bench).
void meet_crotch_length(FeatureModel& model, const Topology& topo, CrotchShape shape, double target) {
  Section& crotch = model.sections[topo.section("crotch")];
  const Section& hip = model.sections[topo.section("hip")];
  const int ci = builtin_catalogue().index("crotch_length");
  auto miss = [&](double pinch) {
    shape.pinch = pinch;
    crotch.radii = crotch_section(hip, crotch.centre.z(), shape).radii;
    return measure(model).values.values[ci] - target;
  };
  constexpr double kToleranceMm = 0.5;
  double lo = shape.pinch_min, hi = shape.max_pinch();
  const double start = std::clamp(shape.pinch, lo, hi);
  double f = miss(start);
  if (std::abs(f) <= kToleranceMm) return;
  // A bracket: from the start, steps that double, towards the target.
  double a = start, fa = f, b = start, fb = f;
  for (double step = 10; (fa > 0) == (fb > 0); step *= 2) {
    if (fa > 0 ? a <= lo : b >= hi) {
      miss(fa > 0 ? lo : hi);  // the target lies beyond the lever's range: its end
      return;
    }
    if (fa > 0) {
      b = a, fb = fa, a = std::max(lo, a - step), fa = miss(a);
    } else {
      a = b, fa = fb, b = std::min(hi, b + step), fb = miss(b);
    }
  }
  // Illinois regula falsi inside [a, b], fa < 0 < fb.
  int side = 0;
  for (int it = 0; it < 12; ++it) {
    const double x = b - fb * (b - a) / (fb - fa);
    const double fx = miss(x);
    if (std::abs(fx) <= kToleranceMm) return;
    if ((fx > 0) == (fb > 0)) {
      b = x, fb = fx;
      if (side == 1) fa *= 0.5;
      side = 1;
    } else {
      a = x, fa = fx;
      if (side == -1) fb *= 0.5;
      side = -1;
    }
  }
}

}  // namespace

FeatureModel fit_feature_model(const Points& points, const CloudMeasures& m,
                               std::vector<SectionFit>* fits) {
  Person p;
  p.sex = m.female ? Sex::female : Sex::male;
  p.id = "scan";
  p.values = m.ansur;
  SynthesisOptions opts;
  opts.arm_abduction_deg = std::clamp(m.arm_abduction_deg, 10.0, 55.0);
  opts.stance_width_mm = m.stance_mm;
  opts.trunk_depth_factor = m.trunk_depth_factor;
  if (m.ankle_height > 0) opts.extra_targets["ankle_height"] = m.ankle_height;
  SynthesisResult r = synthesize_body(p, opts);
  FeatureModel model = r.model;
  if (fits) fits->clear();
  const Topology& topo = builtin_topology();
  place_waist_section(model, topo, m);

  // Each well-observed section fitted to the scan's contour in its own plane.
  Cloud cloud(points);
  CloudMeasures scratch;
  Detector d{cloud, scratch, m.values.at("stature"), {}};
  for (int s = 0; s < 2; ++s) {
    d.arm[s].p = m.arm_point[s], d.arm[s].d = m.arm_dir[s], d.arm[s].r = m.arm_radius[s];
    d.arm[s].ok = true;
  }
  const double H = d.H;
  std::vector<std::string> names = {"hip", "omphalion", "waist", "underbust", "bust", "armpit"};
  for (const char* side : {"left", "right"}) {
    for (const char* b : {"mid_thigh", "lower_thigh", "knee", "calf", "ankle", "upper_arm", "elbow", "forearm", "wrist"})
      names.push_back(std::string(b) + "_" + side);
  }
  for (const auto& name : names) {
    const int si = topo.section(name);
    Section& sec = model.sections[si];
    const int part = topo.sections[si].part;
    const int S = topo.parts[part].ring_samples;
    SectionFit fit;
    fit.name = name;
    Slab q;
    Points2 slice;  // torso: the slice's contour about the section's centre
    double slice_girth = 0;
    const bool upper = name == "bust" || name == "underbust" || name == "armpit";
    // Limbs: only their own surface (not the thigh beside a hand).
    const double rmax = (part == 0 ? 2.0 : 1.45) * sec.radii.maxCoeff();
    const Plane pl = plane_with(sec.centre, sec.normal, sec.reference);
    if (part == 0) {
      // Torso: the horizontal slice without the arms, about the section's centre.
      Contour c = name == "armpit"
                      ? armpit_slice(d, sec.centre.z(), model.sections[topo.section("bust")].centre.z())
                      : d.torso_slice(sec.centre.z());
      if (!c.ok) continue;
      fill_from_prior(c.polar, sec, c.centre - sec.centre.head<2>());
      slice = polygon(c.polar);
      slice.col(0).array() += c.centre.x() - sec.centre.x();
      slice.col(1).array() += c.centre.y() - sec.centre.y();
      slice_girth = c.girth();
      q.resize(slice.rows(), 3);
      for (int i = 0; i < slice.rows(); ++i) q.row(i) << slice(i, 0), slice(i, 1), 0;
      fit.holes = c.polar.holes;
    } else {
      const bool left = name.ends_with("_left");
      const bool is_arm = topo.parts[part].name.starts_with("arm");
      const ArmAxis& a = d.arm[left ? 0 : 1];
      q = slab(cloud, pl, 2.0, rmax, [&](const Vec3& x) {
        if (left ? x.y() < 0 : x.y() > 0) return false;
        if (is_arm) {
          const Vec3 e = x - a.p;
          return (e - e.dot(a.d) * a.d).norm() < 2.0 * a.r;
        }
        return !d.on_arm(x);
      });
      if (q.rows() < cloud.fewest(20)) continue;
      // An arm hanging close to the torso: the slab about its axis also holds
      // the chest's or back's surface beside it. Only the connected part
      // nearest the section's centre is the arm.
      if (is_arm) {
        q = nearest_part(cloud, q);
        if (q.rows() == 0) continue;
      }
    }
    // Limbs: the section moves onto the scan's limb (its centre in the plane).
    Contour c = contour_of(q, S, part != 0);
    if (!c.ok || c.polar.holes > S / 2) continue;
    if (part != 0 && c.centre.norm() > 0.6 * sec.radii.mean()) continue;
    if (part != 0) fit.holes = c.polar.holes;
    fit.samples = S - fit.holes;
    // The target radii at the ring's own angles.
    std::vector<double> angles(S), target(S);
    for (int j = 0; j < S; ++j) angles[j] = 2 * kPi * j / S;
    // The torso rings: the slice's own contour at the ring's angles. Binned
    // again into the ring's fewer sectors (a sector per three of its 96
    // samples, so 32), it leaves sectors of one sample, which count as holes
    // under the bust, and everywhere a contour of chords between sector
    // middles, which cut the buttocks' curve: the hip ring fitted to them
    // came out a mean 8.1 mm short in girth on bench_scan's 100 bodies.
    if (part == 0) target = polar_resample(slice, angles);
    // A limb's likewise: its contour in finer sectors (96 at most, about five
    // points each), at the ring's angles. The ring's own sectors' middles lie
    // half a sector off its angles, and the chords between them cut a convex
    // limb: 2 mm of girth on a forearm's 24 (bench_scan: forearm -3.8 mm).
    // (Both contours are centred on the same points' bounding box.)
    if (part != 0) {
      const Contour fine = contour_of(q, 96, true);
      if (fine.ok) {
        target = polar_resample(polygon(fine.polar), angles);
      } else {
        for (int j = 0; j < S; ++j) target[j] = radius_at(c.polar, angles[j]);
      }
    }
    // A contour far from the synthesised one is a wrong slice: keep synthesis.
    // On the torso, synthesis only guesses some girths (the natural waist from
    // the navel's, the underbust from the bust's), so the synthesised section is
    // first scaled to the contour's mean radius and compared in shape, with more
    // latitude than a limb (the arms are kept out of its slices); a scale far
    // from 1 is a wrong slice too.
    std::vector<double> now = polar_resample(section_contour(sec.radii, sec.tension), angles);
    double scale = 1;
    if (part == 0) {
      scale = std::accumulate(target.begin(), target.end(), 0.0) /
              std::max(1.0, std::accumulate(now.begin(), now.end(), 0.0));
      if (scale < 0.7 || scale > 1.4) continue;
      for (double& r : now) r *= scale;
    }
    double dev = 0;
    for (int j = 0; j < S; ++j) dev = std::max(dev, std::abs(now[j] - target[j]) / std::max(now[j], 1.0));
    if (dev > (part == 0 ? 0.5 : 0.35)) continue;
    // Only a slice that passed moves the section onto it (a refused one, an
    // elbow's slab that holds the waist beside it, says nothing of where the
    // limb is).
    if (part != 0) sec.centre += c.centre.x() * pl.u + c.centre.y() * pl.v;
    sec.radii *= scale;  // the fit starts from the scaled section
    fit_section(sec, angles, target, fit);
    // A least-squares spline cuts the contour's peaks (the bust points, the
    // shoulder blades) and fills its hollows; a tape spans the peaks. On the
    // upper torso, whose girths are taken at these rings, the fitted shape is
    // scaled to the slice's own hull girth.
    if (upper) {
      const double g = ring_girth(sec, angles);
      if (g > 0) sec.radii *= slice_girth / g;
    }
    (void)H;
    if (fits) fits->push_back(fit);
  }
  if (const auto it = m.values.find("crotch_length"); it != m.values.end() && std::isfinite(it->second))
    meet_crotch_length(model, topo, r.crotch, it->second);
  return model;
}

}  // namespace sartor::modeling
