#include "modeling/synth/simulate_scan.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace detail {

// Ericson, Real-Time Collision Detection, §5.1.5: closest point on a triangle
// by Voronoi regions.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1 / (va + vb + vc);
  if (!std::isfinite(denom)) return a;  // degenerate triangle
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace detail

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kBoothHeightMm = 2100;     // cameras cover the floor up to here
constexpr double kStrayHeightMm = 2200;     // stray points fill the booth this high
constexpr double kBoothRadiusShare = 0.92;  // booth cylinder radius / tower distance
constexpr double kFloorShare = 0.05;        // floor patch points / body points
constexpr double kFloorRadiusMm = 450;      // floor patch radius about the feet

// ---- randomness -------------------------------------------------------------
// Our own generator (xoshiro256**, seeded by splitmix64) and normal sampler, so a
// seed gives the same scan with every standard library.

std::uint64_t splitmix64(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& w : s_) w = splitmix64(seed);
  }
  Rng(std::uint64_t seed, std::uint64_t stream)
      : Rng(seed ^ (0xD1B54A32D192ED03ull * (stream + 1))) {}

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n); the modulo bias (below n / 2^64) does not matter here.
  std::uint64_t below(std::uint64_t n) { return next() % n; }
  /// Standard normal, Marsaglia's polar method.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2 * uniform() - 1;
      v = 2 * uniform() - 1;
      s = u * u + v * v;
    } while (s >= 1 || s == 0);
    const double f = std::sqrt(-2 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
  double spare_ = 0;
  bool has_spare_ = false;
};

// ---- BVH over the triangles ---------------------------------------------------
// Binned SAH (Wald, "On fast construction of SAH-based bounding volume
// hierarchies", 2007) over triangle centroids; single precision boxes and
// triangles, which at booth scale (2 m) round to 0.2 µm.

struct Node {
  float lo[3];
  std::uint32_t first;  // interior: left child (right child is first + 1); leaf: first triangle
  float hi[3];
  std::uint32_t count;  // 0 for an interior node
};

struct Tri {
  float v0[3], e1[3], e2[3];
};

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  std::uint32_t tri = 0;  // index into Bvh::tris_ (leaf order)
};

class Bvh {
 public:
  Bvh(const Points& v, const Faces& f) {
    const auto n = static_cast<std::size_t>(f.rows());
    std::vector<std::array<float, 3>> lo(n), hi(n), c(n);
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        const double a = v(f(i, 0), k), b = v(f(i, 1), k), d = v(f(i, 2), k);
        lo[i][k] = static_cast<float>(std::min({a, b, d}));
        hi[i][k] = static_cast<float>(std::max({a, b, d}));
        c[i][k] = static_cast<float>((a + b + d) / 3);
      }
    }
    order_.resize(n);
    for (std::size_t i = 0; i < n; ++i) order_[i] = static_cast<std::uint32_t>(i);
    nodes_.reserve(2 * n + 1);
    nodes_.push_back({});
    build(0, 0, static_cast<std::uint32_t>(n), lo, hi, c);

    tris_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto fi = order_[i];
      for (int k = 0; k < 3; ++k) {
        const double a = v(f(fi, 0), k);
        tris_[i].v0[k] = static_cast<float>(a);
        tris_[i].e1[k] = static_cast<float>(v(f(fi, 1), k) - a);
        tris_[i].e2[k] = static_cast<float>(v(f(fi, 2), k) - a);
      }
    }
  }

  /// Original face index of a leaf-order triangle.
  std::uint32_t face(std::uint32_t tri) const { return order_[tri]; }
  const Tri& tri(std::uint32_t i) const { return tris_[i]; }

  /// The nearest hit with t > 0 along o + t d, or t = inf.
  Hit intersect(const float o[3], const float d[3]) const {
    Hit best;
    Ray ray;
    for (int k = 0; k < 3; ++k) {
      ray.o[k] = o[k];
      ray.inv[k] = 1.0f / d[k];
      ray.neg[k] = std::signbit(d[k]);
    }
    // Stack of (node, entry distance); a node whose box starts beyond the
    // nearest hit found since it was pushed is skipped.
    std::uint32_t stack[64];
    float stack_t[64];
    int sp = 0;
    std::uint32_t node = 0;
    if (box_entry(nodes_[0], ray, best.t) == kMiss) return best;
    for (;;) {
      const Node& nd = nodes_[node];
      if (nd.count > 0) {
        for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) intersect_tri(i, o, d, best);
      } else {
        const std::uint32_t a = nd.first, b = nd.first + 1;
        const float ta = box_entry(nodes_[a], ray, best.t);
        const float tb = box_entry(nodes_[b], ray, best.t);
        if (ta != kMiss && tb != kMiss) {
          const bool a_first = ta <= tb;
          stack[sp] = a_first ? b : a;
          stack_t[sp++] = a_first ? tb : ta;
          node = a_first ? a : b;
          continue;
        }
        if (ta != kMiss) {
          node = a;
          continue;
        }
        if (tb != kMiss) {
          node = b;
          continue;
        }
      }
      do {
        if (sp == 0) return best;
        --sp;
      } while (stack_t[sp] > best.t);
      node = stack[sp];
    }
  }

  /// The point of the surface nearest to p (double precision).
  Vec3 closest_point(const Vec3& p, const Points& v, const Faces& f) const {
    double best = std::numeric_limits<double>::infinity();
    Vec3 best_q = p;
    std::uint32_t stack[64];
    int sp = 0;
    stack[sp++] = 0;
    while (sp > 0) {
      const Node& nd = nodes_[stack[--sp]];
      if (box_sqdist(nd, p) >= best) continue;
      if (nd.count > 0) {
        for (std::uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
          const auto fi = order_[i];
          const Vec3 q =
              detail::closest_on_triangle(p, v.row(f(fi, 0)).transpose(),
                                          v.row(f(fi, 1)).transpose(), v.row(f(fi, 2)).transpose());
          const double d2 = (q - p).squaredNorm();
          if (d2 < best) {
            best = d2;
            best_q = q;
          }
        }
        continue;
      }
      const double da = box_sqdist(nodes_[nd.first], p), db = box_sqdist(nodes_[nd.first + 1], p);
      // Push the farther child first so the nearer one is searched first.
      if (da <= db) {
        if (db < best) stack[sp++] = nd.first + 1;
        if (da < best) stack[sp++] = nd.first;
      } else {
        if (da < best) stack[sp++] = nd.first;
        if (db < best) stack[sp++] = nd.first + 1;
      }
    }
    return best_q;
  }

 private:
  static constexpr float kMiss = std::numeric_limits<float>::infinity();
  static constexpr int kBins = 16;
  static constexpr std::uint32_t kMaxLeaf = 8;

  static float area(const float lo[3], const float hi[3]) {
    const float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    return dx * dy + dy * dz + dz * dx;
  }

  void build(std::uint32_t node, std::uint32_t first, std::uint32_t count,
             const std::vector<std::array<float, 3>>& lo,
             const std::vector<std::array<float, 3>>& hi,
             const std::vector<std::array<float, 3>>& c) {
    float blo[3] = {kMiss, kMiss, kMiss}, bhi[3] = {-kMiss, -kMiss, -kMiss};
    float clo[3] = {kMiss, kMiss, kMiss}, chi[3] = {-kMiss, -kMiss, -kMiss};
    for (std::uint32_t i = first; i < first + count; ++i) {
      const auto t = order_[i];
      for (int k = 0; k < 3; ++k) {
        blo[k] = std::min(blo[k], lo[t][k]);
        bhi[k] = std::max(bhi[k], hi[t][k]);
        clo[k] = std::min(clo[k], c[t][k]);
        chi[k] = std::max(chi[k], c[t][k]);
      }
    }
    Node& nd = nodes_[node];
    for (int k = 0; k < 3; ++k) {
      nd.lo[k] = blo[k];
      nd.hi[k] = bhi[k];
    }
    auto make_leaf = [&] {
      nodes_[node].first = first;
      nodes_[node].count = count;
    };
    if (count <= 2) return make_leaf();

    // Best binned SAH split over the three axes.
    int best_axis = -1, best_bin = 0;
    float best_cost = std::numeric_limits<float>::max();
    for (int axis = 0; axis < 3; ++axis) {
      const float extent = chi[axis] - clo[axis];
      if (!(extent > 0)) continue;
      std::array<std::uint32_t, kBins> n{};
      std::array<std::array<float, 6>, kBins> box;
      for (auto& b : box) b = {kMiss, kMiss, kMiss, -kMiss, -kMiss, -kMiss};
      const float scale = kBins / extent;
      for (std::uint32_t i = first; i < first + count; ++i) {
        const auto t = order_[i];
        const int b = std::min(kBins - 1, static_cast<int>((c[t][axis] - clo[axis]) * scale));
        ++n[b];
        for (int k = 0; k < 3; ++k) {
          box[b][k] = std::min(box[b][k], lo[t][k]);
          box[b][3 + k] = std::max(box[b][3 + k], hi[t][k]);
        }
      }
      // Sweep from the right to get suffix areas, then from the left.
      std::array<float, kBins> right_area{};
      std::array<std::uint32_t, kBins> right_n{};
      float rlo[3] = {kMiss, kMiss, kMiss}, rhi[3] = {-kMiss, -kMiss, -kMiss};
      std::uint32_t rn = 0;
      for (int b = kBins - 1; b > 0; --b) {
        for (int k = 0; k < 3; ++k) {
          rlo[k] = std::min(rlo[k], box[b][k]);
          rhi[k] = std::max(rhi[k], box[b][3 + k]);
        }
        rn += n[b];
        right_n[b] = rn;
        right_area[b] = rn > 0 ? area(rlo, rhi) : 0;
      }
      float llo[3] = {kMiss, kMiss, kMiss}, lhi[3] = {-kMiss, -kMiss, -kMiss};
      std::uint32_t ln = 0;
      for (int b = 0; b < kBins - 1; ++b) {
        for (int k = 0; k < 3; ++k) {
          llo[k] = std::min(llo[k], box[b][k]);
          lhi[k] = std::max(lhi[k], box[b][3 + k]);
        }
        ln += n[b];
        if (ln == 0 || right_n[b + 1] == 0) continue;
        const float cost = ln * area(llo, lhi) + right_n[b + 1] * right_area[b + 1];
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = axis;
          best_bin = b;
        }
      }
    }
    // Leaf when no split separates the centroids, or splitting costs more than
    // testing every triangle (traversal step costed as one triangle test).
    const float leaf_cost = static_cast<float>(count);
    const float parent_area = area(blo, bhi);
    if (best_axis < 0 ||
        (count <= kMaxLeaf && 1.0f + best_cost / std::max(parent_area, 1e-30f) >= leaf_cost))
      return make_leaf();

    const float extent = chi[best_axis] - clo[best_axis];
    const float scale = kBins / extent;
    auto* mid =
        std::partition(order_.data() + first, order_.data() + first + count, [&](std::uint32_t t) {
          const int b =
              std::min(kBins - 1, static_cast<int>((c[t][best_axis] - clo[best_axis]) * scale));
          return b <= best_bin;
        });
    const auto left_count = static_cast<std::uint32_t>(mid - (order_.data() + first));
    SARTOR_ASSERT(left_count > 0 && left_count < count, "BVH split left a side empty");
    const auto left = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({});
    nodes_.push_back({});
    nodes_[node].first = left;
    nodes_[node].count = 0;
    build(left, first, left_count, lo, hi, c);
    build(left + 1, first + left_count, count - left_count, lo, hi, c);
  }

  // Entry distance of the ray into the node's box, or kMiss when it misses or
  // enters beyond t_max. Slab test with the reciprocal direction.
  // The near and far planes per axis follow the sign of the direction, so the
  // test needs no swaps (Williams et al., "An efficient and robust ray-box
  // intersection algorithm", 2005).
  struct Ray {
    float o[3], inv[3];
    bool neg[3];
  };
  static float box_entry(const Node& nd, const Ray& r, float t_max) {
    float t0 = 0, t1 = t_max;
    for (int k = 0; k < 3; ++k) {
      const float near_plane = r.neg[k] ? nd.hi[k] : nd.lo[k];
      const float far_plane = r.neg[k] ? nd.lo[k] : nd.hi[k];
      const float a = (near_plane - r.o[k]) * r.inv[k];
      const float b = (far_plane - r.o[k]) * r.inv[k];
      t0 = a > t0 ? a : t0;  // NaN (0 * inf: the ray runs in a slab plane) keeps t0, t1
      t1 = b < t1 ? b : t1;
    }
    return t0 <= t1 ? t0 : kMiss;
  }

  // Möller & Trumbore, "Fast, minimum storage ray/triangle intersection", 1997.
  // The barycentric bounds are widened by a hair so a ray through a shared edge
  // cannot slip between its two triangles.
  void intersect_tri(std::uint32_t i, const float o[3], const float d[3], Hit& best) const {
    constexpr float kEdgeSlack = 1e-6f;
    const Tri& t = tris_[i];
    const float p[3] = {d[1] * t.e2[2] - d[2] * t.e2[1], d[2] * t.e2[0] - d[0] * t.e2[2],
                        d[0] * t.e2[1] - d[1] * t.e2[0]};
    const float det = t.e1[0] * p[0] + t.e1[1] * p[1] + t.e1[2] * p[2];
    if (std::fabs(det) < 1e-12f) return;
    const float inv_det = 1.0f / det;
    const float s[3] = {o[0] - t.v0[0], o[1] - t.v0[1], o[2] - t.v0[2]};
    const float u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv_det;
    if (u < -kEdgeSlack || u > 1 + kEdgeSlack) return;
    const float q[3] = {s[1] * t.e1[2] - s[2] * t.e1[1], s[2] * t.e1[0] - s[0] * t.e1[2],
                        s[0] * t.e1[1] - s[1] * t.e1[0]};
    const float w = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv_det;
    if (w < -kEdgeSlack || u + w > 1 + kEdgeSlack) return;
    const float tt = (t.e2[0] * q[0] + t.e2[1] * q[1] + t.e2[2] * q[2]) * inv_det;
    if (tt > 1e-3f && tt < best.t) {
      best.t = tt;
      best.tri = i;
    }
  }

  static double box_sqdist(const Node& nd, const Vec3& p) {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double e = std::max({0.0, nd.lo[k] - p[k], p[k] - nd.hi[k]});
      s += e * e;
    }
    return s;
  }

  std::vector<Node> nodes_;
  std::vector<Tri> tris_;
  std::vector<std::uint32_t> order_;  // leaf-order position -> original face
};

// ---- cameras -------------------------------------------------------------------

struct Camera {
  Vec3 pos, fwd, right, up;
  double tan_h = 0, tan_v = 0;  // half field of view, as tangents
  // Image-plane rectangle (tangent units) that holds the projected body; rays
  // outside it cannot hit, so they are not cast.
  double u_lo = 0, u_hi = 0, v_lo = 0, v_hi = 0;
  bool has_rect = false;  // the whole body lies in front of the camera
};

// Towers stand evenly around the booth axis; each carries `per_tower` cameras
// that split the booth height 0..kBoothHeightMm into equal bands. A camera looks
// horizontally at the middle of its band on the axis, except the end cameras:
// the bottom one is mounted higher and tilts down to its band (the feet), the
// top one is mounted lower and tilts up (the head), as on a tower of fixed reach.
std::vector<Camera> make_cameras(const ScanSimOptions& opts, const Points& v) {
  std::vector<Camera> cams;
  const double d = opts.tower_distance_mm;
  const int n = opts.cameras_per_tower;
  const double band = kBoothHeightMm / n;
  const double near = 0.6 * d;  // FOV covers the band, with margin, this close
  for (int t = 0; t < opts.towers; ++t) {
    const double phi = 2 * kPi * t / opts.towers;
    const Vec3 dir_out(std::cos(phi), std::sin(phi), 0);
    for (int j = 0; j < n; ++j) {
      const double aim_z = (j + 0.5) * band;
      double mount_z = aim_z;
      if (n > 1 && j == 0) mount_z += 0.25 * band;
      if (n > 1 && j == n - 1) mount_z -= 0.25 * band;
      Camera cam;
      cam.pos = d * dir_out + Vec3(0, 0, mount_z);
      cam.fwd = (Vec3(0, 0, aim_z) - cam.pos).normalized();
      cam.right = cam.fwd.cross(Vec3::UnitZ()).normalized();
      cam.up = cam.right.cross(cam.fwd);
      const double pitch = std::atan2(aim_z - mount_z, d);
      const double lo = std::atan2(j * band - 0.2 * band - mount_z, near);
      const double hi = std::atan2((j + 1) * band + 0.2 * band - mount_z, near);
      const double half_v = std::max(hi - pitch, pitch - lo);
      cam.tan_v = std::tan(std::min(half_v, 80 * kPi / 180));
      cam.tan_h = 0.75 * d / near;

      cam.u_lo = cam.v_lo = std::numeric_limits<double>::infinity();
      cam.u_hi = cam.v_hi = -std::numeric_limits<double>::infinity();
      bool all_in_front = true;
      for (Eigen::Index i = 0; i < v.rows(); ++i) {
        const Vec3 rel = v.row(i).transpose() - cam.pos;
        const double depth = rel.dot(cam.fwd);
        if (depth <= 1) {
          all_in_front = false;
          break;
        }
        const double u = rel.dot(cam.right) / depth, w = rel.dot(cam.up) / depth;
        cam.u_lo = std::min(cam.u_lo, u);
        cam.u_hi = std::max(cam.u_hi, u);
        cam.v_lo = std::min(cam.v_lo, w);
        cam.v_hi = std::max(cam.v_hi, w);
      }
      cam.has_rect = all_in_front;
      if (!all_in_front) {
        cam.u_lo = -cam.tan_h;
        cam.u_hi = cam.tan_h;
        cam.v_lo = -cam.tan_v;
        cam.v_hi = cam.tan_v;
      }
      cam.u_lo = std::max(cam.u_lo, -cam.tan_h);
      cam.u_hi = std::min(cam.u_hi, cam.tan_h);
      cam.v_lo = std::max(cam.v_lo, -cam.tan_v);
      cam.v_hi = std::min(cam.v_hi, cam.tan_v);
      cams.push_back(cam);
    }
  }
  return cams;
}

// Pixel centres of a camera lie at -tan + (i + 0.5) * pitch; this is the index
// range whose centres fall inside [lo, hi].
std::pair<long, long> pixel_range(double lo, double hi, double half, double pitch) {
  const long cols = static_cast<long>(std::floor(2 * half / pitch));
  if (cols <= 0 || lo > hi) return {0, 0};
  const long a = std::max(0L, static_cast<long>(std::ceil((lo + half) / pitch - 0.5)));
  const long b = std::min(cols, static_cast<long>(std::floor((hi + half) / pitch - 0.5)) + 1);
  return {a, std::max(a, b)};
}

double rect_area(const Camera& c) {
  return std::max(0.0, c.u_hi - c.u_lo) * std::max(0.0, c.v_hi - c.v_lo);
}

struct CameraShot {
  std::vector<float> xyz;            // kept hits, 3 per point (0.1 µm rounding at booth scale)
  std::vector<std::uint32_t> faces;  // face of each kept hit
  std::size_t hits = 0;
};

struct ShotSetup {
  const Bvh* bvh;
  const Points* vertices;  // posed body
  const Faces* faces;
  double pitch;
  float cos_grazing;
  double noise_sd;
  std::uint64_t seed;
  bool keep_points;
  std::vector<SurfaceDimple> dimples;  // posed
};

// How much farther along a ray of direction `dir` the surface lies past the mesh
// hit p, for the dimples the mesh does not hold. The dimpled surface lies
// depth(r) under the mesh along the dimple's normal (a height field over the
// mesh); the ray is marched from p in 0.2 mm steps to where it first reaches it,
// so an oblique ray meets the dimple's far wall (rays more oblique to the
// normal than 78 degrees keep the mesh's surface).
double dimple_extra(const std::vector<SurfaceDimple>& dimples, const Vec3& p, const Vec3& dir) {
  for (const auto& d : dimples) {
    const double cosang = -dir.dot(d.normal);
    if (cosang < 0.2) continue;
    auto depth_at = [&](const Vec3& q) {
      const Vec3 w = q - d.centre;
      const double h = w.dot(d.normal);
      if (std::abs(h) > d.radius_mm) return 0.0;
      const double r2 = (w - h * d.normal).squaredNorm() / (d.radius_mm * d.radius_mm);
      return r2 < 1 ? d.depth_mm * (1 - r2) * (1 - r2) : 0.0;
    };
    if (depth_at(p) <= 0) continue;
    constexpr double kStep = 0.2;
    double s = 0;
    while (s * cosang < depth_at(p + s * dir)) s += kStep;
    return s;
  }
  return 0;
}

CameraShot shoot(const Camera& cam, int cam_index, const ShotSetup& s) {
  CameraShot shot;
  Rng rng(s.seed, 1000 + static_cast<std::uint64_t>(cam_index));
  const auto [j0, j1] = pixel_range(cam.u_lo, cam.u_hi, cam.tan_h, s.pitch);
  const auto [i0, i1] = pixel_range(cam.v_lo, cam.v_hi, cam.tan_v, s.pitch);
  const float o[3] = {static_cast<float>(cam.pos.x()), static_cast<float>(cam.pos.y()),
                      static_cast<float>(cam.pos.z())};
  const long nj = j1 - j0, ni = i1 - i0;
  if (nj <= 0 || ni <= 0) return shot;

  // Which blocks of kBlock x kBlock pixels can see the body: the union of the
  // faces' projected bounding boxes (a face projects to the triangle of its
  // projected corners), widened by a pixel. Rays elsewhere would miss, so they
  // are not cast; the scan is the same, only faster.
  constexpr long kBlock = 4;
  const long bj = (nj + kBlock - 1) / kBlock, bi = (ni + kBlock - 1) / kBlock;
  std::vector<std::uint8_t> open(static_cast<std::size_t>(bj * bi), cam.has_rect ? 0 : 1);
  if (cam.has_rect) {
    const Points& pv = *s.vertices;
    const Faces& pf = *s.faces;
    std::vector<float> px(static_cast<std::size_t>(pv.rows())), py(px.size());
    for (Eigen::Index k = 0; k < pv.rows(); ++k) {
      const Vec3 rel = pv.row(k).transpose() - cam.pos;
      const double depth = rel.dot(cam.fwd);
      px[k] = static_cast<float>((rel.dot(cam.right) / depth + cam.tan_h) / s.pitch - 0.5 - j0);
      py[k] = static_cast<float>((rel.dot(cam.up) / depth + cam.tan_v) / s.pitch - 0.5 - i0);
    }
    for (Eigen::Index k = 0; k < pf.rows(); ++k) {
      const int a = pf(k, 0), b = pf(k, 1), c = pf(k, 2);
      const long x0 =
          std::max(0L, static_cast<long>(std::floor(std::min({px[a], px[b], px[c]}))) - 1);
      const long x1 =
          std::min(nj - 1, static_cast<long>(std::ceil(std::max({px[a], px[b], px[c]}))) + 1);
      const long y0 =
          std::max(0L, static_cast<long>(std::floor(std::min({py[a], py[b], py[c]}))) - 1);
      const long y1 =
          std::min(ni - 1, static_cast<long>(std::ceil(std::max({py[a], py[b], py[c]}))) + 1);
      for (long y = y0 / kBlock; y <= y1 / kBlock && x0 <= x1; ++y)
        for (long x = x0 / kBlock; x <= x1 / kBlock; ++x)
          open[static_cast<std::size_t>(y * bj + x)] = 1;
    }
  }

  if (s.keep_points) {
    std::size_t expect = 0;
    for (auto b : open) expect += b;
    expect *= static_cast<std::size_t>(kBlock * kBlock);
    shot.xyz.reserve(3 * expect);
    shot.faces.reserve(expect);
  }
  for (long i = i0; i < i1; ++i) {
    const double v = -cam.tan_v + (i + 0.5) * s.pitch;
    const Vec3 row = cam.fwd + v * cam.up;
    const std::uint8_t* open_row = open.data() + ((i - i0) / kBlock) * bj;
    for (long j = j0; j < j1; ++j) {
      if (!open_row[(j - j0) / kBlock]) continue;
      const double u = -cam.tan_h + (j + 0.5) * s.pitch;
      const Vec3 dir = (row + u * cam.right).normalized();
      const float d[3] = {static_cast<float>(dir.x()), static_cast<float>(dir.y()),
                          static_cast<float>(dir.z())};
      const Hit hit = s.bvh->intersect(o, d);
      if (!std::isfinite(hit.t)) continue;
      // Only the first surface along the ray counts: a grazing first hit is
      // lost, it does not let the ray through to what lies behind.
      const Tri& t = s.bvh->tri(hit.tri);
      const float n[3] = {t.e1[1] * t.e2[2] - t.e1[2] * t.e2[1],
                          t.e1[2] * t.e2[0] - t.e1[0] * t.e2[2],
                          t.e1[0] * t.e2[1] - t.e1[1] * t.e2[0]};
      const float nn = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      const float c = std::fabs(n[0] * d[0] + n[1] * d[1] + n[2] * d[2]);
      if (!(c > s.cos_grazing * nn)) continue;
      ++shot.hits;
      if (!s.keep_points) continue;
      double range = hit.t + s.noise_sd * rng.normal();
      if (!s.dimples.empty()) range += dimple_extra(s.dimples, cam.pos + double(hit.t) * dir, dir);
      const Vec3 p = cam.pos + range * dir;
      shot.xyz.insert(shot.xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                       static_cast<float>(p.z())});
      shot.faces.push_back(s.bvh->face(hit.tri));
    }
  }
  return shot;
}

// All cameras, spread over up to two threads. Each camera has its own random
// stream and output slot, so the result does not depend on the scheduling.
std::vector<CameraShot> shoot_all(const std::vector<Camera>& cams, const ShotSetup& s) {
  std::vector<CameraShot> shots(cams.size());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t c; (c = next.fetch_add(1)) < cams.size();)
      shots[c] = shoot(cams[c], static_cast<int>(c), s);
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned extra = std::min<unsigned>(hw, 2) - 1;
  std::vector<std::thread> pool;
  for (unsigned i = 0; i < extra && cams.size() > 1; ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return shots;
}

std::size_t total_hits(const std::vector<CameraShot>& shots) {
  std::size_t n = 0;
  for (const auto& s : shots) n += s.hits;
  return n;
}

void check(bool ok, const char* constraint) {
  if (!ok)
    throw InvalidInputError(fmt::format("Violated constraint: ScanSimOptions::{}", constraint));
}

void validate(const TriMesh& body, const ScanSimOptions& o) {
  check(o.towers >= 1, "towers >= 1");
  check(o.cameras_per_tower >= 1, "cameras_per_tower >= 1");
  check(std::isfinite(o.tower_distance_mm) && o.tower_distance_mm > 0, "tower_distance_mm > 0");
  check(o.target_points >= 1, "target_points >= 1");
  check(o.target_points <= 100'000'000, "target_points <= 100000000");
  check(std::isfinite(o.range_noise_mm) && o.range_noise_mm >= 0, "range_noise_mm >= 0");
  check(o.grazing_limit_deg > 0, "grazing_limit_deg > 0");
  check(o.grazing_limit_deg <= 90, "grazing_limit_deg <= 90");
  check(std::isfinite(o.stray_fraction) && o.stray_fraction >= 0, "stray_fraction >= 0");
  check(o.stray_fraction <= 1, "stray_fraction <= 1");
  check(o.noise_clusters >= 0, "noise_clusters >= 0");
  check(o.cluster_points >= 0, "cluster_points >= 0");
  check(std::isfinite(o.cluster_min_distance_mm) && o.cluster_min_distance_mm >= 0,
        "cluster_min_distance_mm >= 0");
  check(std::isfinite(o.cluster_max_distance_mm) &&
            o.cluster_max_distance_mm >= o.cluster_min_distance_mm,
        "cluster_max_distance_mm >= cluster_min_distance_mm");
  check(std::isfinite(o.max_offset_mm) && o.max_offset_mm >= 0, "max_offset_mm >= 0");
  check(std::isfinite(o.yaw_deg), "yaw_deg is finite");
  for (const auto& d : o.dimples) {
    check(d.centre.allFinite(), "dimples[].centre is finite");
    check(d.normal.allFinite() && std::abs(d.normal.norm() - 1) < 1e-6, "dimples[].normal is a unit vector");
    check(std::isfinite(d.radius_mm) && d.radius_mm > 0, "dimples[].radius_mm > 0");
    check(std::isfinite(d.depth_mm) && d.depth_mm >= 0, "dimples[].depth_mm >= 0");
    check(d.depth_mm <= d.radius_mm, "dimples[].depth_mm <= radius_mm");
  }

  if (body.faces.rows() == 0 || body.vertices.rows() == 0)
    throw InvalidInputError("simulate_scan: the body mesh has no faces");
  if (!body.vertices.allFinite())
    throw InvalidInputError("simulate_scan: the body mesh has non-finite vertex positions");
  if (body.faces.minCoeff() < 0 || body.faces.maxCoeff() >= body.vertices.rows())
    throw InvalidInputError(fmt::format("simulate_scan: a face refers to a vertex outside 0..{}",
                                        body.vertices.rows() - 1));
}

}  // namespace

ScanSimResult simulate_scan(const TriMesh& body, const ScanSimOptions& opts, std::uint64_t seed) {
  validate(body, opts);
  ScanSimResult res;
  Rng rng(seed);

  // Pose: yaw about z through the origin, then the xy offset.
  if (opts.random_pose) {
    res.yaw_deg = 360 * rng.uniform();
    const double r = opts.max_offset_mm * std::sqrt(rng.uniform());
    const double a = 2 * kPi * rng.uniform();
    res.offset = Vec3(r * std::cos(a), r * std::sin(a), 0);
  } else {
    res.yaw_deg = opts.yaw_deg;
  }
  const double yaw = res.yaw_deg * kPi / 180;
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  rot.topLeftCorner<2, 2>() << std::cos(yaw), -std::sin(yaw), std::sin(yaw), std::cos(yaw);
  Points v(body.vertices.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i)
    v.row(i) = (rot * body.vertices.row(i).transpose() + res.offset).transpose();
  const Faces& f = body.faces;

  double reach = 0;
  for (Eigen::Index i = 0; i < v.rows(); ++i) reach = std::max(reach, v.row(i).head<2>().norm());
  if (reach >= 0.95 * opts.tower_distance_mm)
    throw InvalidInputError(fmt::format(
        "simulate_scan: the posed body reaches {:.0f} mm from the booth axis; the towers "
        "stand at {:.0f} mm (ScanSimOptions::tower_distance_mm)",
        reach, opts.tower_distance_mm));
  const Bvh bvh(v, f);
  const std::vector<Camera> cams = make_cameras(opts, v);

  // Calibrate the angular pitch: count hits on a coarse grid, then scale the
  // pitch so the hit count (proportional to 1 / pitch^2) meets target_points.
  ShotSetup setup{&bvh,
                  &v,
                  &f,
                  0,
                  static_cast<float>(std::cos(opts.grazing_limit_deg * kPi / 180)),
                  opts.range_noise_mm,
                  seed,
                  false,
                  {}};
  for (SurfaceDimple d : opts.dimples) {
    d.centre = rot * d.centre + res.offset;
    d.normal = rot * d.normal;
    setup.dimples.push_back(d);
  }
  double area = 0;
  for (const auto& c : cams) area += rect_area(c);
  if (!(area > 0))
    throw InvalidInputError("simulate_scan: the body lies outside every camera's view");
  const double coarse_rays =
      std::clamp(static_cast<double>(opts.target_points) / 8, 20'000.0, 60'000.0);
  setup.pitch = std::sqrt(area / coarse_rays);
  std::size_t hits = 0;
  for (int attempt = 0; attempt < 4; ++attempt) {
    hits = total_hits(shoot_all(cams, setup));
    if (hits >= 200) break;
    setup.pitch /= 4;  // a tiny body: look closer before scaling
  }
  if (hits == 0)
    throw InvalidInputError(
        "simulate_scan: no camera ray hit the body; is it inside the booth, facing the "
        "cameras, with non-degenerate faces?");
  const auto target = static_cast<double>(opts.target_points);
  setup.pitch *= std::sqrt(static_cast<double>(hits) / target);
  setup.keep_points = true;
  std::vector<CameraShot> shots = shoot_all(cams, setup);
  for (int again = 0; again < 2; ++again) {
    const auto got = static_cast<double>(total_hits(shots));
    if (got > 0 && std::abs(got - target) <= 0.03 * target) break;
    if (got == 0) break;
    setup.pitch *= std::sqrt(got / target);
    shots = shoot_all(cams, setup);
  }
  // Missed area: per triangle, a face counts as seen when any kept ray hit it,
  // so a partly seen face counts whole (see the header).
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(f.rows()), 0);
  for (const auto& s : shots)
    for (auto fi : s.faces) seen[fi] = 1;
  double total_area = 0, missed_area = 0;
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    const Vec3 a = v.row(f(i, 0)), b = v.row(f(i, 1)), c = v.row(f(i, 2));
    const double ar = 0.5 * (b - a).cross(c - a).norm();
    total_area += ar;
    if (!seen[static_cast<std::size_t>(i)]) missed_area += ar;
  }
  res.missed_area_fraction = total_area > 0 ? missed_area / total_area : 0;

  res.body_points = total_hits(shots);
  res.stray_points = static_cast<std::size_t>(
      std::llround(opts.stray_fraction * static_cast<double>(res.body_points)));
  res.cluster_points =
      static_cast<std::size_t>(opts.noise_clusters) * static_cast<std::size_t>(opts.cluster_points);
  res.floor_points = opts.floor_patch ? static_cast<std::size_t>(std::llround(
                                            kFloorShare * static_cast<double>(res.body_points)))
                                      : 0;
  const std::size_t total =
      res.body_points + res.floor_points + res.stray_points + res.cluster_points;
  Points pts(static_cast<Eigen::Index>(total), 3);
  Eigen::Index row = 0;
  for (const auto& s : shots)
    for (std::size_t k = 0; k < s.hits; ++k, ++row)
      pts.row(row) << s.xyz[3 * k], s.xyz[3 * k + 1], s.xyz[3 * k + 2];

  // Floor patch: a noisy disc about the feet (the mean xy of the lowest 30 mm).
  if (res.floor_points > 0) {
    const double zmin = v.col(2).minCoeff();
    Vec3 feet = Vec3::Zero();
    int nf = 0;
    for (Eigen::Index i = 0; i < v.rows(); ++i)
      if (v(i, 2) < zmin + 30) {
        feet += v.row(i).transpose();
        ++nf;
      }
    feet /= std::max(nf, 1);
    for (std::size_t k = 0; k < res.floor_points; ++k, ++row) {
      const double r = kFloorRadiusMm * std::sqrt(rng.uniform()), a = 2 * kPi * rng.uniform();
      pts.row(row) << feet.x() + r * std::cos(a), feet.y() + r * std::sin(a),
          opts.range_noise_mm * rng.normal();
    }
  }

  // Stray points: uniform in the booth cylinder.
  const double booth_r = kBoothRadiusShare * opts.tower_distance_mm;
  for (std::size_t k = 0; k < res.stray_points; ++k, ++row) {
    const double r = booth_r * std::sqrt(rng.uniform()), a = 2 * kPi * rng.uniform();
    pts.row(row) << r * std::cos(a), r * std::sin(a), kStrayHeightMm * rng.uniform();
  }
  // Dense clusters: Gaussian blobs cut at 3 sd, centred so that every point lies
  // between cluster_min_distance_mm and cluster_max_distance_mm of the body
  // surface (the centre keeps 3 sd inside that shell).
  if (res.cluster_points > 0) {
    const double lo = opts.cluster_min_distance_mm, hi = opts.cluster_max_distance_mm;
    const double axis_x = res.offset.x(), axis_y = res.offset.y();
    double body_r = 0;
    for (Eigen::Index i = 0; i < v.rows(); ++i)
      body_r = std::max(body_r, std::hypot(v(i, 0) - axis_x, v(i, 1) - axis_y));
    const double ztop = v.col(2).maxCoeff();
    for (int cl = 0; cl < opts.noise_clusters; ++cl) {
      const double sd = std::min(rng.uniform(15, 30), (hi - lo) / 7);
      const double want_lo = lo + 3 * sd, want_hi = hi - 3 * sd;
      Vec3 centre;
      bool found = false;
      // Draw a point, then slide it along the line from its nearest surface point
      // to a drawn distance in the shell; keep it when the slide did not bring
      // another part of the body nearer. Prefer centres inside the booth.
      for (int attempt = 0; attempt < 4000 && !found; ++attempt) {
        const bool in_booth = attempt < 2000;
        const double a = 2 * kPi * rng.uniform();
        const double r = rng.uniform(0, hi + body_r);
        const double z = rng.uniform(3 * sd, std::max(kBoothHeightMm, ztop + hi));
        const Vec3 p(axis_x + r * std::cos(a), axis_y + r * std::sin(a), z);
        const Vec3 q = bvh.closest_point(p, v, f);
        const double dq = (p - q).norm();
        if (!(dq > 1e-6)) continue;
        const double want = want_lo + (want_hi - want_lo) * rng.uniform();
        centre = q + (p - q) * (want / dq);
        if (centre.z() < 3 * sd) continue;
        if (in_booth && centre.head<2>().norm() > booth_r) continue;
        const double dist = (centre - bvh.closest_point(centre, v, f)).norm();
        found = dist >= want_lo - 1e-9 && dist <= want_hi + 1e-9;
      }
      if (!found)
        throw SolverError(
            "simulate_scan: found no place for a noise cluster between "
            "cluster_min_distance_mm and cluster_max_distance_mm of the body");
      for (int k = 0; k < opts.cluster_points; ++k, ++row) {
        Vec3 d;
        do {
          d = Vec3(rng.normal(), rng.normal(), rng.normal());
        } while (d.squaredNorm() > 9);
        pts.row(row) = (centre + sd * d).transpose();
      }
    }
  }
  SARTOR_ASSERT(row == pts.rows(), "scan point count mismatch");
  // Shuffle (Fisher-Yates) so no consumer can lean on the order.
  for (Eigen::Index i = pts.rows() - 1; i > 0; --i) {
    const auto j = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(i) + 1));
    if (j != i) pts.row(i).swap(pts.row(j));
  }
  res.points = std::move(pts);
  return res;
}

}  // namespace sartor::modeling
