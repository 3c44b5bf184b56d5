#include "modeling/body/measure.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"

namespace sartor::modeling {

double Measurements::operator[](const std::string& name) const {
  return values.at(builtin_catalogue().index(name));
}

std::map<std::string, double> Measurements::to_map() const {
  std::map<std::string, double> m;
  const auto& cat = builtin_catalogue();
  for (std::size_t i = 0; i < values.size(); ++i) m[cat.measurements[i].name] = values[i];
  return m;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kSubsteps = 6;  // slices per ring interval in extremal searches

double mean_z(const Points& p) { return p.col(2).mean(); }

Points2 project(const Points& ring, const Section& frame) {
  Points2 out(ring.rows(), 2);
  const Vec3 side = frame.side();
  for (int k = 0; k < ring.rows(); ++k) {
    const Vec3 d = ring.row(k).transpose() - frame.centre;
    out(k, 0) = d.dot(frame.reference);
    out(k, 1) = d.dot(side);
  }
  return out;
}

double polyline_length(const std::vector<Vec3>& pts) {
  double L = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) L += (pts[i] - pts[i - 1]).norm();
  return L;
}

// The tape along a profile: the convex chain on one side of points given in order
// along a curve (u along the curve's direction, v outward). Bridges hollows.
double tape_length(const std::vector<Vec2>& pts) {
  if (pts.size() < 2) return 0;
  std::vector<Vec2> chain;
  for (const auto& p : pts) {
    while (chain.size() >= 2) {
      const Vec2 a = chain[chain.size() - 2], b = chain.back();
      const double cross = (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
      if (cross >= 0) chain.pop_back();  // b lies inside the outward hull
      else break;
    }
    chain.push_back(p);
  }
  double L = 0;
  for (std::size_t i = 1; i < chain.size(); ++i) L += (chain[i] - chain[i - 1]).norm();
  return L;
}

struct Ctx {
  const BodyRings& R;
  const BodyTemplate& T;
  const Topology& topo;
  int S;  // torso samples
  std::vector<double> torso_z;
  int torso_top;

  Ctx(const BodyRings& r, const BodyTemplate& t) : R(r), T(t), topo(t.topology()) {
    S = topo.parts[0].ring_samples;
    for (const auto& ring : R.points[0]) torso_z.push_back(mean_z(ring));
    torso_top = int(torso_z.size()) - 1;
  }
  int torso_ring(const std::string& section) const { return T.torso_ring(topo.section(section)); }
  double ring_z(const std::string& section) const { return torso_z[torso_ring(section)]; }
  Vec3 torso_pt(int ring, int col) const { return R.points[0][ring].row(((col % S) + S) % S).transpose(); }

  // Torso points at height z along column c (interpolated between rings).
  Vec3 torso_at(double z, int col) const {
    int r = 0;
    while (r + 1 < torso_top && torso_z[r + 1] < z) ++r;
    const double z0 = torso_z[r], z1 = torso_z[r + 1];
    const double s = std::clamp((z - z0) / std::max(z1 - z0, 1e-9), 0.0, 1.0);
    return (1 - s) * torso_pt(r, col) + s * torso_pt(r + 1, col);
  }
};

}  // namespace

Points2 torso_slice(const BodyRings& rings, double z) {
  const auto& torso = rings.points[0];
  const int n = int(torso.size()) - 1;  // the tilted top ring is not sliced
  int r = 0;
  while (r + 1 < n && mean_z(torso[r + 1]) < z) ++r;
  const double z0 = mean_z(torso[r]), z1 = mean_z(torso[r + 1]);
  const double s = std::clamp((z - z0) / std::max(z1 - z0, 1e-9), 0.0, 1.0);
  const Points p = (1 - s) * torso[r] + s * torso[r + 1];
  return p.leftCols(2);
}

namespace {

// Girth and extents of a torso slice.
struct SliceStats {
  double girth, breadth, depth;
};
SliceStats slice_stats(const BodyRings& R, double z) {
  const Points2 s = torso_slice(R, z);
  return {hull_perimeter(s), s.col(1).maxCoeff() - s.col(1).minCoeff(),
          s.col(0).maxCoeff() - s.col(0).minCoeff()};
}

// Extremum of the torso slice girth over [z0, z1]: candidate levels are the ring
// levels and kSubsteps slices between them; returns (girth, level).
std::pair<double, double> torso_extremum(const Ctx& c, double z0, double z1, bool want_max) {
  std::vector<double> zs;
  for (int r = 0; r < c.torso_top; ++r) {
    const double a = c.torso_z[r], b = c.torso_z[r + 1];
    for (int k = 0; k < kSubsteps; ++k) zs.push_back(a + (b - a) * k / kSubsteps);
  }
  zs.push_back(z0), zs.push_back(z1);
  double best = want_max ? -1 : 1e18, level = kNaN;
  for (double z : zs) {
    if (z < z0 - 1e-9 || z > z1 + 1e-9) continue;
    const double g = slice_stats(c.R, z).girth;
    if (want_max ? g > best : g < best) best = g, level = z;
  }
  return {best, level};
}

// Largest girth of a limb part's (interpolated) rings whose centre lies in
// [z0, z1], from its first section on.
double limb_max_girth(const Ctx& c, int part, double z0, double z1) {
  const auto& pts = c.R.points[part];
  const auto& fr = c.R.frames[part];
  double best = kNaN;
  // From the part's first own section: the junction ring lies on the parent.
  for (int r = 1; r + 1 < int(pts.size()); ++r) {
    for (int k = 0; k <= kSubsteps; ++k) {
      const double f = double(k) / kSubsteps;
      const Points ring = (1 - f) * pts[r] + f * pts[r + 1];
      const double z = mean_z(ring);
      if (z < z0 || z > z1) continue;
      const Section frame = interpolate_sections(fr[r], fr[r + 1], f);
      const double g = hull_perimeter(project(ring, frame));
      if (!(g <= best)) best = g;
    }
  }
  return best;
}

double ring_girth(const Ctx& c, int part, int ring) {
  const Points& p = c.R.points[part][ring];
  Section frame = c.R.frames[part][ring];
  frame.centre = p.colwise().mean().transpose();
  return hull_perimeter(project(p, frame));
}

// Where the torso's rings, and its columns between them, cross the plane through
// p with the given normal (mm).
std::vector<Vec3> torso_plane_slice(const BodyRings& R, const Vec3& p, const Vec3& normal) {
  std::vector<Vec3> out;
  auto cross = [&](const Vec3& a, const Vec3& b) {
    const double da = (a - p).dot(normal), db = (b - p).dot(normal);
    if ((da > 0) == (db > 0) || da == db) return;
    out.push_back(a + (b - a) * (da / (da - db)));
  };
  const auto& rings = R.points[0];
  const int n = int(rings.size());
  for (int r = 0; r < n; ++r) {
    const Points& ring = rings[r];
    const int S = int(ring.rows());
    for (int k = 0; k < S; ++k) {
      const Vec3 a = ring.row(k).transpose();
      cross(a, ring.row((k + 1) % S).transpose());
      if (r + 1 < n) cross(a, rings[r + 1].row(k).transpose());
    }
  }
  return out;
}

// Length of a tape from p to q over the torso, lying in the plane through both
// that contains the forward axis (x), on the side `outward` (+1 front, -1 back) of
// the chord p-q: the convex chain over that plane's slice of the torso (and the
// crotch seam) between p and q.
double plane_tape(const BodyRings& R, const Vec3& p, const Vec3& q, double outward) {
  const Vec3 along(0, q.y() - p.y(), q.z() - p.z());
  const double span = along.norm();
  if (span < 1e-9) return (q - p).norm();
  const Vec3 w_dir = along / span;             // in the plane, across the forward axis
  const Vec3 normal(0, -w_dir.z(), w_dir.y());  // of the plane
  auto to2 = [&](const Vec3& v) { return Vec2(v.x(), (v - p).dot(w_dir)); };
  const Vec2 p2 = to2(p), q2 = to2(q);
  const Vec2 chord = q2 - p2;
  const double L = chord.norm();
  if (L < 1e-9) return 0;
  const Vec2 cdir = chord / L;
  Vec2 e(cdir.y(), -cdir.x());  // unit normal of the chord on the outward side
  if (e.x() * outward < 0) e = -e;
  // Slice points as (position along the chord, height off it on the outward side),
  // between the pins' levels. All lie on one side of the chord, so their convex
  // hull with the two pins is the tape plus the chord.
  std::vector<Vec2> pts{{0, 0}, {L, 0}};
  auto add = [&](const Vec3& v) {
    const Vec2 a = to2(v) - p2;
    if (a.y() < -1e-9 || a.y() > span + 1e-9) return;
    const double s = a.dot(cdir), h = a.dot(e);
    if (s > 0 && s < L && h > 0) pts.emplace_back(s, h);
  };
  for (const Vec3& v : torso_plane_slice(R, p, normal)) add(v);
  // The seam runs between the legs near the plane of a pin at the crotch: its
  // points count as they are.
  for (int i = 0; i < R.seam.rows(); ++i) add(R.seam.row(i).transpose());
  Points2 hull_in(Eigen::Index(pts.size()), 2);
  for (std::size_t i = 0; i < pts.size(); ++i) hull_in.row(Eigen::Index(i)) = pts[i].transpose();
  return hull_perimeter(hull_in) - L;
}

// The vertical trunk tape through its four pins: shoulder, bust point, crotch,
// buttock (all on the right side but the crotch).
double vertical_tape(const BodyRings& R, const Vec3& shoulder, const Vec3& bust, const Vec3& crotch,
                     const Vec3& buttock) {
  return plane_tape(R, shoulder, bust, 1) + plane_tape(R, bust, crotch, 1) +
         plane_tape(R, crotch, buttock, -1) + plane_tape(R, buttock, shoulder, -1);
}

// The bust point of one side (dir +1 left, -1 right): the most prominent point of
// the bust ring's front between the centre line and the side. The ring's vertices
// lie some 15 mm apart, so the point is sought on the Catmull-Rom curve through
// them, kBustSubsteps times finer, and taken as a soft maximum: the mean of the
// curve's points weighted by exp((x - x_max) / kBustSoftMm). On a rounded breast
// that is its apex; on a flat front (a man's chest, an obese torso) it is the
// middle of the flat, and it moves continuously with the shape instead of jumping
// a vertex when two of them trade places. Returns (column, point); the column is
// fractional, counted like the ring's vertices.
constexpr int kBustSubsteps = 8;
constexpr double kBustSoftMm = 1.5;
std::pair<double, Vec3> bust_point(const Ctx& c, int ring, int dir) {
  const int S = c.S;
  auto vertex = [&](int k) { return c.torso_pt(ring, dir > 0 ? k : S - k); };
  // The curve at column u of this side, 1 <= u <= S/4 - 1.
  auto curve = [&](double u) {
    const int k = std::min(int(std::floor(u)), S / 4 - 2);
    const double t = u - k, t2 = t * t, t3 = t2 * t;
    const Vec3 p0 = vertex(k - 1), p1 = vertex(k), p2 = vertex(k + 1), p3 = vertex(k + 2);
    return Vec3(0.5 * ((2 * p1) + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                       (3 * p1 - p0 - 3 * p2 + p3) * t3));
  };
  const int n = (S / 4 - 2) * kBustSubsteps;
  std::vector<double> x(n + 1);
  for (int i = 0; i <= n; ++i) x[i] = curve(1 + double(i) / kBustSubsteps).x();
  const double x_max = *std::max_element(x.begin(), x.end());
  double w_sum = 0, u_sum = 0;
  for (int i = 0; i <= n; ++i) {
    const double w = std::exp((x[i] - x_max) / kBustSoftMm);
    w_sum += w, u_sum += w * (1 + double(i) / kBustSubsteps);
  }
  const double u = u_sum / w_sum;
  return {dir > 0 ? u : S - u, curve(u)};
}

}  // namespace

BodyMeasurement measure_rings(const BodyRings& R, const BodyTemplate& T) {
  const auto& cat = builtin_catalogue();
  BodyMeasurement out;
  out.values.values.assign(cat.size(), kNaN);
  auto set = [&](const char* name, double v) { out.values.values[cat.index(name)] = v; };
  Ctx c(R, T);
  const auto& topo = c.topo;
  const int S = c.S;
  auto& L = out.landmarks;

  const int head = topo.part("head");
  const int leg[2] = {topo.part("leg_left"), topo.part("leg_right")};
  const int arm[2] = {topo.part("arm_left"), topo.part("arm_right")};
  const int top = c.torso_top;

  // Landmarks on the fixed template lines.
  L["vertex"] = R.poles[head];
  L["cervicale"] = c.torso_pt(top, S / 2);
  L["suprasternale"] = c.torso_pt(top, 0);
  L["side_neck_left"] = c.torso_pt(top, S / 4);
  L["side_neck_right"] = c.torso_pt(top, 3 * S / 4);
  const int acro = c.torso_ring("acromion"), armpit = c.torso_ring("armpit");
  L["acromion_left"] = c.torso_pt(acro, S / 4);
  L["acromion_right"] = c.torso_pt(acro, 3 * S / 4);
  L["armpit_left"] = c.torso_pt(armpit, S / 4);
  L["armpit_right"] = c.torso_pt(armpit, 3 * S / 4);
  const int bust_ring = c.torso_ring("bust");
  double bust_col[2];
  // The vertical trunk tape is still pinned at the right side's foremost vertex
  // of the bust ring, the bust point before the soft maximum below. Synthesis
  // fits its trunk lever to this girth, so pinning the tape at the soft point
  // changes every synthesised body, and with them the bench's truth; that waits
  // for the synthesis change that also takes the crotch length as a tape
  // (modeling/scan/README.md, known gaps). On a rounded breast the two points
  // are one; on a flat chest the tape's length barely depends on which.
  Vec3 trunk_tape_bust = c.torso_pt(bust_ring, S - 1);
  for (int k = 1; k < S / 4; ++k)
    if (c.torso_pt(bust_ring, S - k).x() > trunk_tape_bust.x()) trunk_tape_bust = c.torso_pt(bust_ring, S - k);
  for (int side = 0; side < 2; ++side) {
    const auto [col, p] = bust_point(c, bust_ring, side == 0 ? 1 : -1);
    bust_col[side] = col;
    L[side == 0 ? "bust_left" : "bust_right"] = p;
  }
  L["crotch"] = R.seam.row(R.seam.rows() / 2).transpose();
  L["omphalion"] = c.torso_pt(c.torso_ring("omphalion"), 0);
  const char* side_name[2] = {"left", "right"};
  for (int s = 0; s < 2; ++s) {
    const std::string sn = side_name[s];
    L["knee_" + sn] = R.frames[leg[s]][T.ring_of(topo.section("knee_" + sn))].centre;
    L["ankle_" + sn] = R.frames[leg[s]][T.ring_of(topo.section("ankle_" + sn))].centre;
    L["elbow_" + sn] = R.frames[arm[s]][T.ring_of(topo.section("elbow_" + sn))].centre;
    L["wrist_" + sn] = R.frames[arm[s]][T.ring_of(topo.section("wrist_" + sn))].centre;
  }

  // Heights.
  const double stature = L["vertex"].z();
  set("stature", stature);
  set("cervicale_height", L["cervicale"].z());
  set("front_neck_height", L["suprasternale"].z());
  set("acromion_height", 0.5 * (L["acromion_left"].z() + L["acromion_right"].z()));
  set("axilla_height", c.torso_z[armpit]);
  set("bust_height", c.torso_z[bust_ring]);
  set("omphalion_height", c.ring_z("omphalion"));
  set("crotch_height", L["crotch"].z());
  set("knee_height", 0.5 * (L["knee_left"].z() + L["knee_right"].z()));
  set("ankle_height", 0.5 * (L["ankle_left"].z() + L["ankle_right"].z()));

  // Torso girths with the extremal definitions (bust, then hip and waist).
  const double z_crotch = c.torso_z[0], z_armpit = c.torso_z[armpit];
  auto [bust_g, bust_z] = torso_extremum(c, z_armpit - 0.12 * stature, z_armpit, true);
  // Hip: the level of the greatest posterior protrusion of the buttocks (ISO
  // 8559-1, ANSUR buttock circumference) between the crotch and the navel. On
  // most bodies it is also the largest girth there; on an apple-shaped body,
  // whose girth rises from the crotch up, only the protrusion defines it.
  double hip_z = z_crotch, hip_back = 1e18;
  {
    const double z1 = c.ring_z("omphalion");
    for (int r = 0; r < c.torso_top && c.torso_z[r] <= z1; ++r) {
      const double a = c.torso_z[r], b = c.torso_z[r + 1];
      for (int k = 0; k < kSubsteps; ++k) {
        const double z = a + (b - a) * k / kSubsteps;
        if (z > z1) break;
        const double back = torso_slice(R, z).col(0).minCoeff();
        if (back < hip_back - 1e-9) hip_back = back, hip_z = z;
      }
    }
  }
  const double hip_g = slice_stats(R, hip_z).girth;
  // Plain variables, not a structured binding: lambdas below capture waist_z, which
  // clang before 16 does not allow for bindings.
  const std::pair<double, double> waist = torso_extremum(c, hip_z, bust_z, false);
  const double waist_g = waist.first, waist_z = waist.second;
  out.levels["bust_level"] = bust_z;
  out.levels["waist_level"] = waist_z;
  out.levels["hip_level"] = hip_z;
  set("bust_girth", bust_g);
  set("waist_girth", waist_g);
  set("hip_girth", hip_g);
  set("waist_height", waist_z);
  set("hip_height", hip_z);
  set("chest_girth", slice_stats(R, z_armpit).girth);
  set("underbust_girth", slice_stats(R, c.ring_z("underbust")).girth);
  const SliceStats omph = slice_stats(R, c.ring_z("omphalion"));
  set("omphalion_waist_girth", omph.girth);
  const SliceStats bust = slice_stats(R, bust_z), hip = slice_stats(R, hip_z);
  set("bust_breadth", bust.breadth);
  set("bust_depth", bust.depth);
  set("waist_breadth", omph.breadth);
  set("waist_depth", omph.depth);
  set("hip_breadth", hip.breadth);
  set("hip_depth", hip.depth);

  // Neck and head.
  const int neck = topo.part("neck");
  set("neck_girth", ring_girth(c, neck, T.ring_of(topo.section("neck_mid"))));
  set("neck_base_girth", ring_girth(c, 0, top));
  set("head_girth", ring_girth(c, head, T.ring_of(topo.section("brow"))));

  // Limbs: mean of both sides.
  auto both = [&](const std::function<double(int)>& f) { return 0.5 * (f(0) + f(1)); };
  set("thigh_girth", both([&](int s) { return limb_max_girth(c, leg[s], z_crotch - 0.06 * stature, z_crotch + 1); }));
  // Calf: 15% to 32% of stature as the reference definition, but never above the
  // knee, where the lower thigh is larger on short-legged people.
  const double z_knee = 0.5 * (L["knee_left"].z() + L["knee_right"].z());
  set("calf_girth", both([&](int s) {
        return limb_max_girth(c, leg[s], 0.15 * stature, std::min(0.32 * stature, z_knee));
      }));
  auto sec_girth = [&](const std::string& base) {
    return both([&](int s) {
      const int g = topo.section(base + "_" + side_name[s]);
      return ring_girth(c, topo.sections[g].part, T.ring_of(g));
    });
  };
  set("mid_thigh_girth", sec_girth("mid_thigh"));
  set("lower_thigh_girth", sec_girth("lower_thigh"));
  set("knee_girth", sec_girth("knee"));
  set("ankle_girth", sec_girth("ankle"));
  set("upper_arm_girth", sec_girth("upper_arm"));
  set("elbow_girth", sec_girth("elbow"));
  set("forearm_girth", sec_girth("forearm"));
  set("wrist_girth", sec_girth("wrist"));
  set("armscye_girth", both([&](int s) {
        const Points& loop = R.points[arm[s]][0];
        double p = 0;
        for (int k = 0; k < loop.rows(); ++k) p += (loop.row((k + 1) % loop.rows()) - loop.row(k)).norm();
        return p;
      }));

  // Breadths between landmarks.
  set("shoulder_breadth", (L["acromion_left"] - L["acromion_right"]).norm());
  set("bust_span", (L["bust_left"] - L["bust_right"]).norm());

  // Lengths over the surface along template lines.
  set("shoulder_length", both([&](int s) {
        const int col = s == 0 ? S / 4 : 3 * S / 4;
        std::vector<Vec3> path;
        for (int r = top; r >= acro; --r) path.push_back(c.torso_pt(r, col));
        return polyline_length(path);
      }));
  // Centre back and centre front profiles from the neck down to a level, as a tape.
  auto profile = [&](int col, double z_end, double sign) {
    std::vector<Vec2> pts;
    for (int r = top; r >= 0 && c.torso_z[r] > z_end; --r) {
      const Vec3 p = c.torso_pt(r, col);
      pts.emplace_back(-p.z(), sign * p.x());
    }
    const Vec3 e = c.torso_at(z_end, col);
    pts.emplace_back(-e.z(), sign * e.x());
    // The chain keeps points on the outward (+v) side; flip orientation so that
    // "outward" is the body's surface normal side.
    for (auto& p : pts) p.y() = -p.y();
    return tape_length(pts);
  };
  set("back_neck_to_waist", profile(S / 2, waist_z, -1));
  set("cervicale_to_omphalion_back", profile(S / 2, c.ring_z("omphalion"), -1));
  set("front_neck_to_waist", profile(0, waist_z, 1));
  const int across = c.torso_ring("across");
  const int h = topo.armhole_half_width;
  auto ring_arc = [&](int ring, int c0, int c1) {
    std::vector<Vec3> path;
    for (int k = c0; k <= c1; ++k) path.push_back(c.torso_pt(ring, k));
    return polyline_length(path);
  };
  set("across_back", ring_arc(across, S / 4 + h, 3 * S / 4 - h));
  set("across_front", ring_arc(across, 3 * S / 4 + h, S + S / 4 - h));

  // Arms: from the acromion (the armhole loop's top middle) along the arm's outer
  // line of samples.
  auto arm_path = [&](int s, const std::string& end_base) {
    const int part = arm[s];
    const int n = topo.parts[part].ring_samples;
    const int outer = s == 0 ? 3 * n / 4 : n / 4;
    const int end_ring = T.ring_of(topo.section(end_base + "_" + side_name[s]));
    std::vector<Vec3> path;
    for (int r = 0; r <= end_ring; ++r) path.push_back(R.points[part][r].row(outer).transpose());
    return polyline_length(path);
  };
  const double arm_len = both([&](int s) { return arm_path(s, "wrist"); });
  const double upper_len = both([&](int s) { return arm_path(s, "elbow"); });
  set("arm_length", arm_len);
  set("upper_arm_length", upper_len);
  set("lower_arm_length", arm_len - upper_len);

  // Legs: the inner line starts at the crotch point (the seam's middle), the outer
  // line at the natural waist on the side; both run down the leg's rings to the
  // ankle and drop to the floor.
  const int m = topo.crotch_seam_samples;
  auto leg_line = [&](int s, int sample) {
    const int part = leg[s];
    const int end_ring = T.ring_of(topo.section(std::string("ankle_") + side_name[s]));
    std::vector<Vec3> path;
    for (int r = 0; r <= end_ring; ++r) path.push_back(R.points[part][r].row(sample).transpose());
    return polyline_length(path) + path.back().z();
  };
  const int n_leg = topo.parts[leg[0]].ring_samples;
  const int inner[2] = {1 + m / 2, n_leg - 1 - m / 2};
  // Torso column S/4 (left side) is junction sample 1 + m + S/4 on the left leg
  // (see template_mesh.cpp); column 3S/4 is sample S/4 on the right leg.
  const int outer_leg[2] = {1 + m + S / 4, S / 4};
  set("inside_leg", both([&](int s) { return leg_line(s, inner[s]); }));
  set("outside_leg", both([&](int s) {
        const int col = s == 0 ? S / 4 : 3 * S / 4;
        std::vector<Vec3> path{c.torso_at(waist_z, col)};
        for (int r = 0; r < c.torso_top && c.torso_z[r] < waist_z; ++r) path.insert(path.begin() + 1, c.torso_pt(r, col));
        return polyline_length(path) + leg_line(s, outer_leg[s]);
      }));
  {
    // Crotch length: over the surface from the centre front at omphalion height
    // down the front centre line, along the crotch seam, and up the back.
    const double zo = c.ring_z("omphalion");
    std::vector<Vec3> line{c.torso_at(zo, 0)};
    for (int r = 0; c.torso_z[r] < zo; ++r) line.insert(line.begin() + 1, c.torso_pt(r, 0));
    for (int i = 0; i < m; ++i) line.push_back(R.seam.row(i).transpose());
    for (int r = 0; c.torso_z[r] < zo; ++r) line.push_back(c.torso_pt(r, S / 2));
    line.push_back(c.torso_at(zo, S / 2));
    set("crotch_length", polyline_length(line));
  }
  {
    // Vertical trunk girth, as ANSUR II's tape takes it: pinned at the middle of
    // the right shoulder (on the trapezius, half-way along the shoulder line), the
    // right bust point, the crotch and the right buttock's greatest protrusion.
    // Between two pins the tape lies in the plane through both that contains the
    // forward axis, and bridges hollows (under the bust, the small of the back,
    // the gluteal fold): it is the convex chain of that plane's slice of the torso
    // on the chain's outward side.
    Vec3 mid = L["acromion_right"];
    {
      std::vector<Vec3> line;
      for (int r = top; r >= acro; --r) line.push_back(c.torso_pt(r, 3 * S / 4));
      double half = 0.5 * polyline_length(line), run = 0;
      for (std::size_t i = 1; i < line.size(); ++i) {
        const double seg = (line[i] - line[i - 1]).norm();
        if (run + seg >= half) {
          mid = line[i - 1] + (line[i] - line[i - 1]) * ((half - run) / std::max(seg, 1e-9));
          break;
        }
        run += seg;
      }
    }
    // On the trapezius: the top of the torso's parasagittal slice there.
    {
      const Vec3 at = mid;
      for (const Vec3& v : torso_plane_slice(R, at, Vec3::UnitY()))
        if (v.z() > mid.z() && v.z() > c.torso_z[armpit]) mid = v;
    }
    // The right buttock's protrusion: the most posterior point of the hip-level
    // slice on the right side (the centre back may be a cleft between the lobes).
    Vec3 buttock = c.torso_at(hip_z, S / 2 + 1);
    for (int k = S / 2 + 1; k < 3 * S / 4; ++k) {
      const Vec3 p = c.torso_at(hip_z, k);
      if (p.x() < buttock.x()) buttock = p;
    }
    set("vertical_trunk_girth", vertical_tape(R, mid, trunk_tape_bust, L["crotch"], buttock));
  }
  set("neck_to_bust", both([&](int s) {
        const Vec3 a = s == 0 ? L["side_neck_left"] : L["side_neck_right"];
        const Vec3 b = s == 0 ? L["bust_left"] : L["bust_right"];
        const int ca = s == 0 ? S / 4 : 3 * S / 4;
        const double cb = bust_col[s];
        std::vector<Vec3> path{a};
        for (int r = top - 1; r > bust_ring; --r) {
          const double f = (c.torso_z[top] - c.torso_z[r]) / (c.torso_z[top] - c.torso_z[bust_ring]);
          const double colf = ca + f * (cb - ca);
          const int c0 = int(std::floor(colf));
          const double w = colf - c0;
          path.push_back((1 - w) * c.torso_pt(r, c0) + w * c.torso_pt(r, c0 + 1));
        }
        path.push_back(b);
        return polyline_length(path);
      }));
  {
    const Vec3 n = R.frames[neck][T.ring_of(topo.section("neck_mid"))].centre;
    const Vec3 d = n - L["crotch"];
    set("body_attitude_deg", std::atan2(d.x(), d.z()) * 180.0 / M_PI);
  }
  return out;
}

BodyMeasurement measure(const FeatureModel& model, const BodyTemplate& tmpl) {
  return measure_rings(evaluate_rings(model, tmpl), tmpl);
}

}  // namespace sartor::modeling
