#include "modeling/synth/synthesize_body.h"

#include <ceres/ceres.h>
#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <tuple>

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"

namespace sartor::modeling {

std::string SynthesisResult::brief_report() const {
  return fmt::format("synthesis: {} targets, {} iterations, max |error| {:.2f} mm ({})",
                     targets.size(), iterations, max_abs_error_mm, worst);
}

std::map<std::string, double> ansur_targets(const Person& person) {
  std::map<std::string, double> t;
  for (const auto& m : builtin_catalogue().measurements) {
    if (!m.ansur_counterpart) continue;
    auto it = person.values.find(m.ansur);
    if (it != person.values.end() && std::isfinite(it->second)) t[m.name] = it->second;
  }
  return t;
}

namespace {

constexpr double kPi = M_PI;
constexpr double kDeg = M_PI / 180.0;
// Crotch-curve limits (mm): the deepest gluteal cleft at the hip's centre back,
// and how far the crotch ring's front may reach past the hip's front.
constexpr double kMaxCleft = 55;
constexpr double kMaxCrotchFront = 60;
// Arms whose mesh still crosses the torso: rounds of moving the shoulder joints
// out, the step (mm), and the outer iterations that meet the targets again.
constexpr int kArmRounds = 6;
constexpr double kArmStepMm = 3;
constexpr int kArmRoundIterations = 4;
// The range of the trunk-depth lever of the vertical trunk girth. Below 0.8 the
// shallower shoulder rings let the arms cut into them; about a seventh of bodies need
// more than 1.8 (the acromion ring, tilted through the neck base, takes it fully).
constexpr double kMinTrunkDepth = 0.8, kMaxTrunkDepth = 2.4;
// Below the depth floor, down to kMinTrunkLever, the same lever rounds the
// shoulders (see shoulder_forward): the tape's pin on the trapezius is the top of
// the torso's slice half-way along the shoulder, on the back of the tilted
// acromion and shoulder-slope rings, and this lowers it.
constexpr double kAcromionFrontShare = 0.45, kShoulderSlopeFrontShare = 0.42;
constexpr double kShoulderForward = 0.5, kMinTrunkLever = 0.3;
// How much shorter than its first guess the upper arm segment may become (arms
// moved out up to 60 mm, see kArmRounds).
constexpr double kMaxUpperArmShortening = 0.3;
// The navel's dimple (SynthesisResult::navel).
constexpr double kNavelRadiusMm = 14, kNavelDepthMm = 8;

// Weight of a torso section's front share (af / (af + ab)) in its fit. A girth
// beyond what the breadth and depth give is reached more cheaply by splitting the
// depth unevenly (a half-superellipse's perimeter grows faster than its depth), so
// a weak share let chest rings slide back and the rings above and below slide
// forward: a zigzag profile whose vertical trunk tape was over 60 mm too long.
// At this weight the split stays within a few mm of the share and the girth is
// met with breadth and exponent instead.
constexpr double kShareWeight = 2.0;

// A smooth bump on a section's radius profile: r *= 1 + amp exp(-(d / width)^2),
// d the angular distance to `at`.
struct Bump {
  double at_deg, amp, width_deg;
};

double bump_factor(double theta, const std::vector<Bump>& bumps) {
  double f = 1;
  for (const auto& b : bumps) {
    double d = std::remainder(theta - b.at_deg * kDeg, 2 * kPi) / (b.width_deg * kDeg);
    f += b.amp * std::exp(-d * d);
  }
  return f;
}

// Key-point radii of an anatomical torso section: a superellipse of half-depths
// af (front, +x) and ab (back), half-breadth b and exponent n, shaped by bumps.
Eigen::VectorXd torso_radii(int K, double af, double ab, double b, double n,
                            const std::vector<Bump>& bumps) {
  Eigen::VectorXd r(K);
  for (int k = 0; k < K; ++k) {
    const double th = 2 * kPi * k / K;
    const double c = std::abs(std::cos(th)), s = std::abs(std::sin(th));
    const double a = std::cos(th) >= 0 ? af : ab;
    const double q = std::pow(c / a, n) + std::pow(s / b, n);
    r[k] = std::pow(q, -1.0 / n) * bump_factor(th, bumps);
  }
  return r;
}

// Equal angles of a ring of S samples (per thread: this is on the hot path of
// every section fit, and synth runs bodies in parallel).
const std::vector<double>& ring_angles(int S) {
  thread_local std::map<int, std::vector<double>> cache;
  auto& a = cache[S];
  if (a.empty())
    for (int k = 0; k < S; ++k) a.push_back(2 * kPi * k / S);
  return a;
}

// The ring polygon of radii in the section plane, as the measure sees it.
Points2 ring_polygon(const Eigen::VectorXd& radii, double tension, int S) {
  const auto& ang = ring_angles(S);
  const std::vector<double> r = polar_resample(section_contour(radii, tension), ang);
  Points2 p(S, 2);
  for (int k = 0; k < S; ++k) p(k, 0) = r[k] * std::cos(ang[k]), p(k, 1) = r[k] * std::sin(ang[k]);
  return p;
}

struct SectionStats {
  double girth, breadth, depth;
};
SectionStats stats_of(const Eigen::VectorXd& radii, int S, double tension = 0) {
  const Points2 p = ring_polygon(radii, tension, S);
  return {hull_perimeter(p), p.col(1).maxCoeff() - p.col(1).minCoeff(),
          p.col(0).maxCoeff() - p.col(0).minCoeff()};
}

// Targets of one anatomical torso section and the least-squares fit of its
// superellipse parameters (Ceres, numeric derivatives of the ring polygon).
struct TorsoSectionPlan {
  double breadth = 300, depth = 220, girth = 850;  // targets, mm
  double depth_scale = 1;                          // applied to `depth` (trunk depth control)
  double w_breadth = 1;                            // weight of the breadth target (a prior when small)
  double eff_depth() const { return depth * depth_scale; }
  double front_share = 0.5;                        // af / (af + ab)
  std::vector<Bump> bumps;
  double x[5] = {110, 110, 150, 2.5, 0};           // af, ab, b, n, tension: warm start
  // The last fit, reused while the targets stay the same.
  double fitted_for[3] = {NAN, NAN, NAN};
  Eigen::VectorXd fitted_radii;
};

struct SectionCost {
  const TorsoSectionPlan* plan;
  int K, S;
  bool operator()(const double* const x, double* residual) const {
    const Eigen::VectorXd r = torso_radii(K, x[0], x[1], x[2], x[3], plan->bumps);
    const SectionStats st = stats_of(r, S, x[4]);
    residual[0] = plan->w_breadth * (st.breadth - plan->breadth);
    residual[1] = st.depth - plan->eff_depth();
    residual[2] = 4.0 * (st.girth - plan->girth);
    residual[3] = kShareWeight * (x[0] - plan->front_share * (x[0] + x[1]));
    residual[4] = 5.0 * x[4];  // prefer Catmull-Rom; loosen only when a girth needs it
    for (int i = 0; i < 5; ++i)
      if (!std::isfinite(residual[i])) return false;
    return true;
  }
};

// Returns the key-point radii; the fitted tension is plan.x[4].
Eigen::VectorXd fit_torso_section(TorsoSectionPlan& plan, int K, int S) {
  if (plan.fitted_radii.size() == K && plan.fitted_for[0] == plan.breadth &&
      plan.fitted_for[1] == plan.eff_depth() && plan.fitted_for[2] == plan.girth)
    return plan.fitted_radii;
  ceres::Problem problem;
  auto* cost = new ceres::NumericDiffCostFunction<SectionCost, ceres::FORWARD, 5, 5>(
      new SectionCost{&plan, K, S});
  problem.AddResidualBlock(cost, nullptr, plan.x);
  for (int i = 0; i < 3; ++i) problem.SetParameterLowerBound(plan.x, i, 5.0);
  problem.SetParameterLowerBound(plan.x, 3, 1.4);
  problem.SetParameterUpperBound(plan.x, 3, 12.0);
  problem.SetParameterLowerBound(plan.x, 4, -1.0);
  problem.SetParameterUpperBound(plan.x, 4, 0.5);
  ceres::Solver::Options options;
  options.max_num_iterations = 25;
  options.function_tolerance = 1e-9;
  options.parameter_tolerance = 1e-9;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  plan.fitted_for[0] = plan.breadth, plan.fitted_for[1] = plan.eff_depth(), plan.fitted_for[2] = plan.girth;
  plan.fitted_radii = torso_radii(K, plan.x[0], plan.x[1], plan.x[2], plan.x[3], plan.bumps);
  return plan.fitted_radii;
}

// Radii of an ellipse-like limb section (half-axes a along the reference, b along
// the side) scaled so that its ring polygon has the given girth.
Eigen::VectorXd limb_radii(int K, int S, double a, double b, double girth,
                           const std::vector<Bump>& bumps = {}) {
  Eigen::VectorXd r(K);
  for (int k = 0; k < K; ++k) {
    const double th = 2 * kPi * k / K;
    r[k] = a * b / std::hypot(b * std::cos(th), a * std::sin(th)) * bump_factor(th, bumps);
  }
  const double g = hull_perimeter(ring_polygon(r, 0, S));
  return r * (girth / g);
}

Vec3 unit(const Vec3& v) { return v.normalized(); }

Section make_section(const Vec3& centre, const Vec3& normal, const Vec3& ref_hint,
                     const Eigen::VectorXd& radii) {
  Section s;
  s.centre = centre;
  s.normal = unit(normal);
  Vec3 r = ref_hint - ref_hint.dot(s.normal) * s.normal;
  s.reference = unit(r);
  s.radii = radii;
  s.tension = 0;
  return s;
}

// Mirror the radii of a left limb section for the right side: the right side's
// frame turns the other way about its normal, so angle k becomes K - k.
Eigen::VectorXd mirror(const Eigen::VectorXd& r) {
  const int K = int(r.size());
  Eigen::VectorXd m(K);
  for (int k = 0; k < K; ++k) m[k] = r[(K - k) % K];
  return m;
}

// Flatten a leg section's medial side so its ring keeps 3 mm from the body's
// midline (y = 0), widening the other key points to keep its girth. The check is
// on the ring polygon itself, since the spline between key points can bulge.
void flatten_medial(Section& s, int side, int S) {
  const int K = int(s.radii.size());
  const double g0 = hull_perimeter(ring_polygon(s.radii, s.tension, S));
  const double sign = side == 0 ? 1 : -1;  // the leg's side of the midline
  const Vec3 side_dir = s.side();
  std::vector<double> limit(K, 1e18);
  for (int pass = 0; pass < 16; ++pass) {
    const Points2 poly = ring_polygon(s.radii, s.tension, S);
    double worst = 0;
    for (int k = 0; k < S; ++k) {
      const double y = sign * (s.centre.y() + poly(k, 0) * s.reference.y() + poly(k, 1) * side_dir.y());
      worst = std::max(worst, 3.0 - y);
    }
    const double g = hull_perimeter(poly);
    if (worst <= 0 && std::abs(g - g0) < 0.05) return;
    for (int k = 0; k < K; ++k) {
      const double th = 2 * kPi * k / K;
      const double c = -sign * (std::cos(th) * s.reference.y() + std::sin(th) * side_dir.y());
      if (c > 0.25 && worst > 0) limit[k] = std::min(limit[k], s.radii[k] - (worst + 0.5) / c);
    }
    for (int k = 0; k < K; ++k) {
      if (limit[k] < 1e17) s.radii[k] = std::max(5.0, limit[k]);
      else s.radii[k] *= 1 + 1.8 * (g0 - g) / g;
    }
  }
}

// Rings of a chain that tilt about the lateral axis (the upper torso, the neck
// and head) must rise at every angle, or the surface between them folds: for
// consecutive rings, the point at each key angle of the upper one must lie
// `margin` above the lower one's. Each ring of the chain is kFixed, kTilt (its
// tilt may change: a tilt about the lateral axis keeps the lateral points, where
// a ring's height target is taken) or kFree (tilt and height, no target): the
// tilt with the most room is chosen on a grid, and a free ring's height is
// centred in its room.
enum RingFreedom { kFixed, kTilt, kFree };

void order_sagittal(const std::vector<Section*>& chain, const std::vector<RingFreedom>& freedom,
                    double margin) {
  auto rise = [](const Section& s, int k) {
    const int K = int(s.radii.size());
    const double th = 2 * kPi * k / K;
    return s.radii[k] * (std::cos(th) * s.reference.z() + std::sin(th) * s.side().z());
  };
  auto set_tilt = [](Section& s, double phi) {
    s.normal = Vec3(std::sin(phi), 0, std::cos(phi));
    s.reference = Vec3(std::cos(phi), 0, -std::sin(phi));
  };
  // Room for s's centre height between lo and hi, compared at matching angles.
  auto room = [&](const Section& s, const Section& lo, const Section& hi) {
    const int K = int(s.radii.size());
    double zmin = -1e18, zmax = 1e18;
    for (int k = 0; k < K; ++k) {
      const int kl = k * int(lo.radii.size()) / K, kh = k * int(hi.radii.size()) / K;
      zmin = std::max(zmin, lo.centre.z() + rise(lo, kl) + margin - rise(s, k));
      zmax = std::min(zmax, hi.centre.z() + rise(hi, kh) - margin - rise(s, k));
    }
    return std::pair{zmin, zmax};
  };
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t i = 1; i + 1 < chain.size(); ++i) {
      if (freedom[i] == kFixed) continue;
      Section& s = *chain[i];
      const Section &lo = *chain[i - 1], &hi = *chain[i + 1];
      const double phi0 = std::atan2(s.normal.x(), s.normal.z());
      // The tilt whose slack is largest; ties keep the tilt closest to the
      // current one.
      double best_phi = phi0, best_slack = -1e18;
      for (double phi = -0.5; phi <= 0.9; phi += 0.02) {
        set_tilt(s, phi);
        const auto [zmin, zmax] = room(s, lo, hi);
        const double c = s.centre.z();
        const double slack = freedom[i] == kFree ? 0.5 * (zmax - zmin) : std::min(c - zmin, zmax - c);
        const double score = std::min(slack, 10.0) - 0.01 * std::abs(phi - phi0);
        if (score > best_slack) best_slack = score, best_phi = phi;
      }
      set_tilt(s, best_phi);
      if (freedom[i] == kFree) {
        const auto [zmin, zmax] = room(s, lo, hi);
        s.centre.z() = zmin <= zmax ? std::clamp(s.centre.z(), zmin, zmax) : 0.5 * (zmin + zmax);
      }
    }
  }
}

// Everything the outer loop adjusts: levels, section targets and lengths.
struct Plan {
  bool female = true;
  double H = 1650;
  double z_crotch, z_hip, z_omph, z_waist, z_underbust, z_bust, z_axilla, z_acro, z_su, z_ce;
  double z_knee, z_ankle;
  TorsoSectionPlan hip, omph, waist, underbust, bust, armpit, across, acro, shoulder;
  double trunk_depth_factor = 1.0;  // depth of the untargeted trunk sections: vertical trunk girth
  // Crotch curve, the lever of the crotch length: one control over three ranges.
  // Between crotch_pinch_min and the hip's back it is the front and back radius of
  // the crotch ring (each kept behind the hip's); above that the crotch front
  // reaches past the hip's front by the excess (a fuller lower abdomen and pubic
  // region); below crotch_pinch_min the shortfall deepens the gluteal cleft at the
  // hip's centre back (a tape on the centre line follows it; the girth, a convex
  // hull, and the buttocks' protrusion do not change).
  double crotch_pinch = 30;
  double crotch_pinch_min = 15;
  CrotchShape crotch_built;  // the lever as the last build_model used it
  double lobe_x = 90, lobe_y = 85;  // crotch ring: the two thigh lobes' half-axes
  double thigh_g, lower_thigh_g, mid_thigh_g, knee_g, calf_g, ankle_g;
  double neck_base_g, neck_base_b, neck_g, head_g, head_len, head_br;
  double deltoid_g, upper_arm_g, elbow_g, forearm_g, wrist_g;
  double L_upper, L_lower, hand_len, hand_br;
  double foot_len, foot_br;
  double joint_y_extra = 0;  // arm clearance from the torso
  double abduction_deg = 30;
  double stance = 180;
};

double get(const Person& p, const std::string& name, double fallback) {
  auto it = p.values.find(name);
  return it != p.values.end() && std::isfinite(it->second) && it->second > 0 ? it->second : fallback;
}

Plan initial_plan(const Person& p, const SynthesisOptions& opts) {
  Plan q;
  q.female = p.sex == Sex::female;
  const double H = get(p, "stature", 0);
  if (!(H > 0)) throw InvalidInputError("synthesis of " + p.id + ": stature is missing or not positive");
  q.H = H;
  auto g = [&](const char* n, double frac) { return get(p, n, frac * H); };
  q.z_crotch = g("crotchheight", 0.46);
  q.z_hip = std::max(g("buttockheight", 0.50), q.z_crotch + 12);
  q.z_omph = std::max(g("waistheightomphalion", 0.60), q.z_hip + 40);
  const double rib = g("tenthribheight", 0.65), iliac = g("iliocristaleheight", 0.61);
  q.z_axilla = g("axillaheight", 0.745);
  q.z_bust = std::min(g("chestheight", 0.72), q.z_axilla - 2);
  q.z_underbust = q.z_bust - (q.female ? 0.045 : 0.035) * H;
  q.z_waist = std::clamp(0.5 * (rib + iliac), q.z_omph + 15, q.z_underbust - 15);
  q.z_acro = g("acromialheight", 0.815);
  q.z_ce = g("cervicaleheight", 0.855);
  q.z_su = g("suprasternaleheight", 0.815);
  q.z_knee = g("kneeheightmidpatella", 0.28);
  q.z_ankle = 1.45 * g("lateralmalleolusheight", 0.04) + 10;

  auto torso = [&](TorsoSectionPlan& s, double B, double D, double G, double share,
                   std::vector<Bump> bumps) {
    s.breadth = B, s.depth = D, s.girth = G, s.front_share = share, s.bumps = std::move(bumps);
    s.x[0] = share * D, s.x[1] = (1 - share) * D, s.x[2] = B / 2, s.x[3] = 2.5, s.x[4] = 0;
  };
  const double bustG = g("chestcircumference", 0.57), bustB = g("chestbreadth", 0.165),
               bustD = g("chestdepth", 0.15);
  const double omG = g("waistcircumference", 0.52), omB = g("waistbreadth", 0.18),
               omD = g("waistdepth", 0.13);
  const double hipG = g("buttockcircumference", 0.61), hipB = g("hipbreadth", 0.215),
               hipD = g("buttockdepth", 0.14);
  const bool f = q.female;
  torso(q.bust, bustB, bustD, bustG, f ? 0.56 : 0.50,
        f ? std::vector<Bump>{{25, 0.10, 14}, {-25, 0.10, 14}, {0, -0.04, 8}, {150, 0.03, 20}, {-150, 0.03, 20}}
          : std::vector<Bump>{{30, 0.04, 18}, {-30, 0.04, 18}, {150, 0.03, 20}, {-150, 0.03, 20}});
  // ANSUR's chest breadth is taken between the arms and is often too narrow for
  // the measured girth and depth (girth > 2 (breadth + depth) for a third of
  // men, impossible for a convex section): it is only a prior here.
  q.bust.w_breadth = 0.15;
  torso(q.omph, omB, omD, omG, 0.55, {{0, 0.03, 35}, {180, -0.03, 20}});
  torso(q.hip, hipB, hipD, hipG, 0.42, {{155, 0.05, 18}, {-155, 0.05, 18}, {180, -0.03, 8}, {0, 0.02, 30}});
  // The natural waist is the smallest girth between hip and bust. Where the navel
  // girth exceeds the hip's (an apple shape) there is no waist above the hip: the
  // girth rises from the hip up, and the definition puts the waist at the hip.
  const double waistG = omG > hipG ? omG * 1.005 : std::min(omG, hipG) * (f ? 0.94 : 0.985);
  torso(q.waist, omB * (f ? 0.93 : 0.98), omD * 0.97, waistG, 0.52, {{180, -0.03, 25}});
  // Under the bust's girth: the bust girth is the largest in the band under the
  // armpits, which an underbust above a thick waist would otherwise take.
  const double ubG = std::min(0.98 * bustG, f ? std::max(0.85 * bustG, 1.03 * waistG)
                                                : std::max(0.95 * bustG, 1.02 * waistG));
  torso(q.underbust, 0.5 * (bustB + omB) * 0.98, 0.5 * (bustD + omD) * 0.95, ubG, 0.52,
        {{150, 0.02, 20}, {-150, 0.02, 20}});
  torso(q.armpit, bustB * 0.97, bustD * 0.93, bustG * (f ? 0.93 : 0.975), 0.5,
        {{140, 0.04, 20}, {-140, 0.04, 20}, {35, f ? 0.04 : 0.02, 18}, {-35, f ? 0.04 : 0.02, 18}});
  const double biac = g("biacromialbreadth", 0.225);
  torso(q.across, 0.5 * (biac + bustB) * 0.97, bustD * 0.82, 0, 0.48, {{140, 0.03, 25}, {-140, 0.03, 25}});
  torso(q.acro, biac, bustD * 0.55, 0, kAcromionFrontShare, {});
  torso(q.shoulder, 0.5 * biac + 0.5 * g("neckcircumferencebase", 0.23) / kPi * 1.05, bustD * 0.45, 0, kShoulderSlopeFrontShare, {});

  q.thigh_g = g("thighcircumference", 0.37);
  q.lower_thigh_g = g("lowerthighcircumference", 0.245);
  q.mid_thigh_g = 0.5 * (q.thigh_g + q.lower_thigh_g) * 1.02;
  q.calf_g = g("calfcircumference", 0.225);
  q.ankle_g = g("anklecircumference", 0.13);
  q.knee_g = std::min(0.95 * q.calf_g, 0.97 * q.lower_thigh_g);
  q.lobe_y = 0.23 * hipB;
  q.lobe_x = 0.8 * q.lobe_y;
  q.crotch_pinch = 0.7 * q.lobe_x;
  q.crotch_pinch_min = 0.5 * q.lobe_x;
  q.neck_base_g = g("neckcircumferencebase", 0.23);
  q.neck_base_b = q.neck_base_g / kPi * 1.05;
  q.neck_g = g("neckcircumference", 0.20);
  q.head_g = g("headcircumference", 0.34);
  q.head_len = g("headlength", 0.117);
  q.head_br = g("headbreadth", 0.091);
  q.upper_arm_g = 0.90 * g("bicepscircumferenceflexed", 0.19);
  q.deltoid_g = std::max(1.15 * q.upper_arm_g, 0.5 * g("shouldercircumference", 0.65) * 0.62);
  q.elbow_g = 0.88 * q.upper_arm_g;
  q.forearm_g = 0.95 * g("forearmcircumferenceflexed", 0.165);
  q.wrist_g = g("wristcircumference", 0.097);
  q.hand_len = g("handlength", 0.109);
  q.hand_br = g("handbreadth", 0.049);
  q.foot_len = g("footlength", 0.152);
  q.foot_br = g("footbreadthhorizontal", 0.06);
  q.L_upper = g("shoulderelbowlength", 0.205) - 15;
  q.L_lower = g("sleeveoutseam", 0.335) - g("shoulderelbowlength", 0.205);
  q.abduction_deg = std::clamp(opts.arm_abduction_deg, 10.0, 60.0);
  q.stance = opts.stance_width_mm > 0 ? opts.stance_width_mm : 0.11 * H;
  q.trunk_depth_factor = std::isfinite(opts.trunk_depth_factor)
                             ? std::clamp(opts.trunk_depth_factor, kMinTrunkDepth, kMaxTrunkDepth)
                             : 1.0;
  return q;
}

// How far the vertical trunk girth's lever, under its depth floor, carries the
// shoulders forward: the front share added to the acromion and shoulder-slope
// rings, and the fraction by which the shoulder-slope ring drops from half-way
// between acromion and neck base. The acromion ring tilts forward-down to pass its
// front under suprasternale; with more of its depth in front it needs less tilt,
// and its back rises less (the rise is the height gap times ab / af), so the pin
// on the trapezius comes down, and with it both sides of the tape.
double shoulder_forward(const Plan& q) {
  return kShoulderForward * std::max(0.0, kMinTrunkDepth - q.trunk_depth_factor);
}

// Build the feature model of a plan.
FeatureModel build_model(Plan& q) {
  const Topology& topo = builtin_topology();
  FeatureModel m = empty_model(topo);
  auto sec = [&](const std::string& name) -> Section& { return m.sections[topo.section(name)]; };
  const int Kt = topo.parts[0].key_points, St = topo.parts[0].ring_samples;
  const Vec3 X = Vec3::UnitX(), Z = Vec3::UnitZ();

  auto torso_section = [&](const std::string& name, TorsoSectionPlan& plan, double z,
                           bool fit_girth) {
    Eigen::VectorXd r;
    if (fit_girth) {
      r = fit_torso_section(plan, Kt, St);
    } else {
      // Only breadth and depth are set: an exponent-2.5 superellipse.
      plan.x[0] = plan.front_share * plan.eff_depth(), plan.x[1] = (1 - plan.front_share) * plan.eff_depth();
      plan.x[2] = plan.breadth / 2, plan.x[3] = 2.5, plan.x[4] = 0;
      r = torso_radii(Kt, plan.x[0], plan.x[1], plan.x[2], plan.x[3], plan.bumps);
    }
    sec(name) = make_section(Vec3(0, 0, z), Z, X, r);
    sec(name).tension = plan.x[4];
  };

  // The trunk sections no survey depth fixes follow one depth factor, the lever
  // of the vertical trunk girth, down to its floor; under the floor the lever
  // rounds the shoulders instead.
  // The shoulder rings take it fully (the tape's path over the shoulder), the
  // others by its square root.
  const double depth = std::max(q.trunk_depth_factor, kMinTrunkDepth);
  for (TorsoSectionPlan* t : {&q.waist, &q.underbust, &q.across, &q.shoulder})
    t->depth_scale = std::sqrt(depth);
  // The waist and underbust stay within the deeper of the bust and navel
  // sections: deeper, their girth would exceed the bust's, and the bust girth
  // (the largest in the band under the armpits) and depth would be taken there.
  for (TorsoSectionPlan* t : {&q.waist, &q.underbust})
    t->depth_scale = std::min(t->depth_scale, std::max(q.bust.depth, q.omph.depth) / t->depth);
  q.acro.depth_scale = depth;
  const double forward = shoulder_forward(q);
  q.acro.front_share = kAcromionFrontShare + forward;
  q.shoulder.front_share = kShoulderSlopeFrontShare + forward;
  torso_section("hip", q.hip, q.z_hip, true);
  {
    // Gluteal cleft: the centre-back key point between the buttock lobes moves in,
    // at most two fifths of its radius (the lobes either side keep the hull).
    Section& hip = sec("hip");
    const double cleft = std::clamp(q.crotch_pinch_min - q.crotch_pinch, 0.0, kMaxCleft);
    hip.radii[Kt / 2] -= std::min(cleft, 0.4 * hip.radii[Kt / 2]);
  }
  q.crotch_built = {.lobe_x = q.lobe_x, .lobe_y = q.lobe_y, .pinch = q.crotch_pinch, .pinch_min = q.crotch_pinch_min};
  sec("crotch") = crotch_section(sec("hip"), q.z_crotch, q.crotch_built);
  torso_section("omphalion", q.omph, q.z_omph, true);
  torso_section("waist", q.waist, q.z_waist, true);
  torso_section("underbust", q.underbust, q.z_underbust, true);
  torso_section("bust", q.bust, q.z_bust, true);
  torso_section("armpit", q.armpit, q.z_axilla, true);

  // Upper torso: the across, acromion and shoulder-slope rings tilt forward-down
  // towards the neck base, whose front (suprasternale) may lie below the acromion.
  const double z_across = 0.5 * (q.z_axilla + q.z_acro);
  torso_section("across", q.across, z_across, false);
  torso_section("acromion", q.acro, q.z_acro, false);

  // Neck base: a plane section through suprasternale (front) and cervicale
  // (back), tilted between them. Its front reaches further from the neck's axis
  // than its back (the notch dips forward), which lifts the side neck points
  // above the mid-height of the two. Breadth is set; depth is solved for girth.
  const double x_nb = -0.12 * q.bust.depth;
  Section nb;
  {
    constexpr double kFront = 0.5;  // share of the in-plane depth in front of the axis
    const double b = q.neck_base_b / 2;
    auto radii_for = [&](double a) {
      return torso_radii(Kt, 2 * a * kFront, 2 * a * (1 - kFront), b, 2.0, {});
    };
    double lo = 15, hi = 150;
    for (int it = 0; it < 40; ++it) {
      const double a = 0.5 * (lo + hi);
      (hull_perimeter(ring_polygon(radii_for(a), 0, St)) < q.neck_base_g ? lo : hi) = a;
    }
    const double a = 0.5 * (lo + hi);
    const Eigen::VectorXd r = radii_for(a);
    // Up to 64 degrees: a long neck base (cervicale far above suprasternale for
    // its girth) needs more than the 53 degrees allowed before, which missed
    // cervicale height for 2 of 200 ANSUR subjects by 3.5 and 6.3 mm.
    const double sphi = std::clamp((q.z_ce - q.z_su) / (2 * a), -0.9, 0.9);
    const double phi = std::asin(sphi);
    const Vec3 centre(x_nb, 0, q.z_su + 2 * a * kFront * sphi);
    const Vec3 ref(std::cos(phi), 0, -std::sin(phi));
    const Vec3 n(std::sin(phi), 0, std::cos(phi));
    nb = make_section(centre, n, ref, r);
    sec("neck_base") = nb;
  }
  {
    // Acromion ring tilt: its front must pass below suprasternale, its back below
    // cervicale.
    Section& ac = sec("acromion");
    const double af = ac.radii[0], ab = ac.radii[Kt / 2];
    double s = std::clamp((q.z_acro - q.z_su + 12) / af, 0.0, 0.75);
    s = std::min(s, std::max(0.0, (q.z_ce - 10 - q.z_acro) / ab));
    const double phi = std::asin(s);
    ac.normal = Vec3(std::sin(phi), 0, std::cos(phi));
    ac.reference = Vec3(std::cos(phi), 0, -std::sin(phi));
    // Shoulder slope: half-way up from the acromion to the neck base (lower when
    // the shoulders are rounded), tilted half-way.
    const double z_ss = q.z_acro + (0.5 - shoulder_forward(q)) * (nb.centre.z() - q.z_acro);
    TorsoSectionPlan& sp = q.shoulder;
    torso_section("shoulder_slope", sp, z_ss, false);
    Section& ss = sec("shoulder_slope");
    const double phi_nb = std::atan2(nb.normal.x(), nb.normal.z());
    const double phs = 0.5 * (phi + phi_nb);
    ss.normal = Vec3(std::sin(phs), 0, std::cos(phs));
    ss.reference = Vec3(std::cos(phs), 0, -std::sin(phs));
    ss.centre.x() = 0.5 * x_nb;
    // Across: a third of the acromion's tilt, its front kept above the armpit's.
    Section& acr = sec("across");
    const double room = std::max(0.0, (acr.centre.z() - q.z_axilla - 10) / acr.radii[0]);
    const double pha = std::min(phi / 3, std::asin(std::min(room, 0.9)));
    acr.normal = Vec3(std::sin(pha), 0, std::cos(pha));
    acr.reference = Vec3(std::cos(pha), 0, -std::sin(pha));
    // Only the acromion carries a height target (at its lateral points, which a
    // tilt about the lateral axis keeps): across and shoulder slope may move.
    order_sagittal({&sec("armpit"), &acr, &ac, &ss, &sec("neck_base")}, {kFixed, kFree, kTilt, kFree, kFixed}, 5);
  }

  // Neck and head: rings parallel to the neck base, then level head rings.
  const double hs = q.H / 1700.0;
  const Vec3 nn = nb.normal;
  {
    const int Kn = topo.parts[topo.part("neck")].key_points;
    const int Sn = topo.parts[topo.part("neck")].ring_samples;
    const Vec3 fwd(1, 0, 0);
    const Eigen::VectorXd rn = limb_radii(Kn, Sn, 1.0, 1.05, q.neck_g);

    sec("neck_mid") = make_section(nb.centre + 32 * hs * nn + 6 * hs * fwd, nn, X, rn);
    sec("neck_top") = make_section(nb.centre + 62 * hs * nn + 12 * hs * fwd, nn, X, rn * 1.03);
    // Head: an ellipsoidal dome over the brow ring (largest girth), the face and
    // jaw below it.
    const double L2 = q.head_len / 2, W2 = q.head_br / 2;
    const Eigen::VectorXd rb = limb_radii(Kn, Sn, L2, W2, q.head_g);
    const double dome = 1.25 * rb[Kn / 4];  // brow to vertex
    const double z_brow = q.H - dome;
    const Vec3 chin_c = nb.centre + 80 * hs * nn + 20 * hs * fwd;
    const double xh = chin_c.x() - 6 * hs;
    auto scaled = [&](double sa, double sb) {
      Eigen::VectorXd r(Kn);
      for (int k = 0; k < Kn; ++k) {
        const double th = 2 * kPi * k / Kn;
        const double a = sa * rb[0], b = sb * rb[Kn / 4];
        r[k] = a * b / std::hypot(b * std::cos(th), a * std::sin(th));
      }
      return r;
    };
    sec("chin") = make_section(chin_c, nn, X, scaled(0.78, 0.78));
    const Vec3 nose_n = unit(nn + Z);
    sec("nose") = make_section(Vec3(xh, 0, 0.45 * chin_c.z() + 0.55 * z_brow), nose_n, X, scaled(0.97, 0.93));
    sec("brow") = make_section(Vec3(xh - 4 * hs, 0, z_brow), Z, X, rb);
    sec("crown_low") = make_section(Vec3(xh - 6 * hs, 0, z_brow + 0.5 * dome), Z, X, rb * 0.866);
    const Eigen::VectorXd rc = rb * 0.53;
    sec("crown_high") = make_section(Vec3(xh - 6 * hs, 0, q.H - kCapHeight * rc.mean()), Z, X, rc);
    order_sagittal({&sec("shoulder_slope"), &sec("neck_base"), &sec("neck_mid"), &sec("neck_top"),
                    &sec("chin"), &sec("nose"), &sec("brow")},
                   {kFixed, kFixed, kFree, kFree, kFree, kFree, kFixed}, 4);
  }

  // Legs and feet.
  for (int side = 0; side < 2; ++side) {
    const std::string sn = side == 0 ? "left" : "right";
    const double sy = side == 0 ? 1 : -1;
    const int Kl = topo.parts[topo.part("leg_" + sn)].key_points;
    const int Sl = topo.parts[topo.part("leg_" + sn)].ring_samples;
    const Vec3 top(0, sy * q.lobe_y, q.z_crotch);
    const Vec3 ank(0, sy * q.stance / 2, q.z_ankle);
    const Vec3 axis = unit(ank - top);
    auto at_z = [&](double z) { return top + axis * ((z - top.z()) / axis.z()); };
    auto ring = [&](const std::string& base, double z, double girth, double ratio,
                    std::vector<Bump> bumps = {}) {
      Eigen::VectorXd r = limb_radii(Kl, Sl, ratio, 1.0, girth, bumps);
      if (side == 1) r = mirror(r);
      sec(base + "_" + sn) = make_section(at_z(z), axis, X, r);
    };
    const double zt = q.z_crotch - 0.025 * q.H;
    ring("thigh", zt, q.thigh_g, 1.05);
    ring("mid_thigh", 0.5 * (q.z_crotch + q.z_knee), q.mid_thigh_g, 1.05);
    ring("lower_thigh", q.z_knee + 0.12 * (q.z_crotch - q.z_knee), q.lower_thigh_g, 1.0);
    ring("knee", q.z_knee, q.knee_g, 0.95);
    ring("calf", q.z_knee - 0.33 * (q.z_knee - q.z_ankle), q.calf_g, 1.05, {{180, 0.08, 40}});
    ring("ankle", q.z_ankle, q.ankle_g, 1.15);
    // Thighs press against each other: no leg ring may cross the midline, so
    // their medial side is flattened and the rest widened to keep the girth.
    for (const char* base : {"thigh", "mid_thigh", "lower_thigh", "knee"})
      flatten_medial(sec(std::string(base) + "_" + sn), side, Sl);

    // Foot: rings tilting from the leg's axis to forward, sole on the floor.
    const double FL = q.foot_len, FB = q.foot_br;
    const double xh = -0.22 * FL;  // heel back, relative to the ankle centre
    auto foot_ring = [&](const std::string& base, double x, double z, double phi_deg,
                         double r_top, double r_bottom, double half_breadth) {
      const double phi = phi_deg * kDeg;
      const Vec3 n(std::sin(phi), 0, -std::cos(phi));
      const Vec3 ref(std::cos(phi), 0, std::sin(phi));
      Eigen::VectorXd r(Kl);
      for (int k = 0; k < Kl; ++k) {
        const double t = 2 * kPi * k / Kl;
        const double c = std::cos(t), s = std::sin(t);
        const double a = c >= 0 ? r_top : r_bottom;
        r[k] = a * half_breadth / std::hypot(half_breadth * c, a * s);
      }
      if (side == 1) r = mirror(r);
      sec(base + "_" + sn) = make_section(Vec3(ank.x() + x, ank.y(), z), n, ref, r);
    };
    const double za = q.z_ankle;
    foot_ring("heel", xh + 0.27 * FL, 0.42 * za, 38, 0.42 * za, 0.95 * za, 0.30 * FB);
    foot_ring("arch", xh + 0.52 * FL, 0.30 * za, 68, 0.30 * za, 0.31 * za, 0.44 * FB);
    foot_ring("ball", xh + 0.74 * FL, 0.22 * za, 86, 0.20 * za, 0.22 * za, 0.50 * FB);
    const double rt = 0.16 * za;
    foot_ring("toes", xh + FL - 1.05 * 0.5 * (rt + 0.42 * FB) - 4, 0.16 * za, 90, rt, rt, 0.42 * FB);
  }

  // Arms and hands: from the shoulder joint along the abducted axis.
  for (int side = 0; side < 2; ++side) {
    const std::string sn = side == 0 ? "left" : "right";
    const double sy = side == 0 ? 1 : -1;
    const int Ka = topo.parts[topo.part("arm_" + sn)].key_points;
    const int Sa = topo.parts[topo.part("arm_" + sn)].ring_samples;
    const double a = q.abduction_deg * kDeg;
    const Vec3 d(0, sy * std::sin(a), -std::cos(a));
    const double r_d = q.deltoid_g / (2 * kPi);
    const Vec3 J(-0.03 * q.bust.depth, sy * (q.acro.breadth / 2 - 0.45 * r_d + q.joint_y_extra),
                 q.z_acro - 0.85 * r_d);
    auto ring = [&](const std::string& base, double s, double girth, double ratio) {
      Eigen::VectorXd r = limb_radii(Ka, Sa, ratio, 1.0, girth);
      if (side == 1) r = mirror(r);
      sec(base + "_" + sn) = make_section(J + s * d, d, X, r);
    };
    // The deltoid ring caps the armhole: just outside the hole (on the torso's
    // side between the armpit and acromion rings), its plane half-way between
    // the hole's and the arm's, so the junction band neither folds nor twists.
    {
      const Section& across = sec("across");
      const Vec3 hole(0, sy * (across.radii[Kt / 4] + q.joint_y_extra), across.centre.z() - 0.15 * r_d);
      const Vec3 nd = unit(Vec3(0, sy, 0) + d);
      Eigen::VectorXd r = limb_radii(Ka, Sa, 1.1, 1.0, q.deltoid_g);
      if (side == 1) r = mirror(r);
      sec("deltoid_" + sn) = make_section(hole + 0.65 * r_d * nd, nd, X, r);
    }
    ring("upper_arm", 0.50 * q.L_upper, q.upper_arm_g, 1.0);
    ring("elbow", q.L_upper, q.elbow_g, 1.05);
    ring("forearm", q.L_upper + 0.28 * q.L_lower, q.forearm_g, 1.15);
    ring("wrist", q.L_upper + q.L_lower, q.wrist_g, 1.4);
    const double HL = q.hand_len, HB = q.hand_br;
    const double sw = q.L_upper + q.L_lower;
    auto hand_ring = [&](const std::string& base, double s, double half_breadth, double half_thick) {
      Eigen::VectorXd r(Ka);
      for (int k = 0; k < Ka; ++k) {
        const double t = 2 * kPi * k / Ka;
        r[k] = half_breadth * half_thick / std::hypot(half_thick * std::cos(t), half_breadth * std::sin(t));
      }
      sec(base + "_" + sn) = make_section(J + s * d, d, X, r);
    };
    hand_ring("palm", sw + 0.30 * HL, 0.50 * HB, 0.17 * HB);
    hand_ring("knuckles", sw + 0.52 * HL, 0.50 * HB, 0.14 * HB);
    hand_ring("fingers", sw + 0.78 * HL, 0.42 * HB, 0.11 * HB);
  }
  return m;
}

// How far (mm) the arms reach into the torso: the deepest arm ring sample inside
// the horizontal torso slice at its height, 0 when the arms are clear.
double arm_penetration(const BodyRings& R, const Topology& topo, double z_axilla) {
  const double z_top = R.points[0][R.points[0].size() - 2].col(2).mean();
  const double z_bottom = R.points[0][0].col(2).mean();
  // Torso slices every 3 mm, made when first needed.
  std::map<int, Points2> slices;
  auto slice_at = [&](double z) -> const Points2& {
    const int key = int(std::floor(z / 3.0));
    auto it = slices.find(key);
    if (it == slices.end()) it = slices.emplace(key, torso_slice(R, 3.0 * key + 1.5)).first;
    return it->second;
  };
  double worst = 0;
  for (const char* name : {"arm_left", "arm_right"}) {
    const int p = topo.part(name);
    // Every arm ring, and the band from the armhole to the first arm ring
    // (which leaves the torso there and must not dip back into it).
    // Between rings too: a band's faces pass inside a convex torso (the bust)
    // while both of its rings stay out.
    std::vector<Points> probes;
    for (double f : {0.5, 0.75}) probes.push_back((1 - f) * R.points[p][0] + f * R.points[p][1]);
    for (std::size_t r = 1; r < R.points[p].size(); ++r) {
      probes.push_back(R.points[p][r]);
      if (r + 1 < R.points[p].size()) probes.push_back(0.5 * (R.points[p][r] + R.points[p][r + 1]));
    }
    for (const Points& ring : probes) {
      for (int k = 0; k < ring.rows(); ++k) {
        const double z = ring(k, 2);
        if (z > z_top || z < z_bottom) continue;
        const Points2& slice = slice_at(z);
        const int n = int(slice.rows());
        const Vec2 q(ring(k, 0), ring(k, 1));
        bool inside = false;
        double dmin = 1e18;
        for (int a = 0, b = n - 1; a < n; b = a++) {
          const Vec2 pa = slice.row(a).transpose(), pb = slice.row(b).transpose();
          if ((pa.y() > q.y()) != (pb.y() > q.y()) &&
              q.x() < (pb.x() - pa.x()) * (q.y() - pa.y()) / (pb.y() - pa.y()) + pa.x())
            inside = !inside;
          const Vec2 ab = pb - pa;
          const double t = std::clamp((q - pa).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
          dmin = std::min(dmin, (pa + t * ab - q).norm());
        }
        // Below the armpit the arm hangs beside the torso: keep 3 mm of air.
        if (inside) worst = std::max(worst, dmin + (z < z_axilla ? 3.0 : 0.0));
        else if (!inside && z < z_axilla && dmin < 3.0) worst = std::max(worst, 3.0 - dmin);
      }
    }
  }
  return worst;
}

// Pairs of faces, one on an arm and one on the torso, that intersect.
int arm_torso_crossings(const TriMesh& mesh) {
  static const auto groups = [] {
    const BodyTemplate& tmpl = BodyTemplate::builtin();
    const Topology& topo = tmpl.topology();
    const int arm[2] = {topo.part("arm_left"), topo.part("arm_right")};
    std::array<std::vector<int>, 2> g;  // torso faces, arm faces
    const auto& src = tmpl.sources();
    for (int f = 0; f < tmpl.faces().rows(); ++f) {
      bool on_arm = false, on_torso = true;
      for (int j = 0; j < 3; ++j) {
        const auto& v = src[tmpl.faces()(f, j)];
        on_arm |= v.part == arm[0] || v.part == arm[1];
        on_torso &= v.part == 0 || v.seam >= 0;
      }
      if (on_arm) g[1].push_back(f);
      else if (on_torso) g[0].push_back(f);
    }
    return g;
  }();
  auto count = [&](std::initializer_list<const std::vector<int>*> sets) {
    TriMesh sub;
    sub.vertices = mesh.vertices;
    std::size_t n = 0;
    for (const auto* s : sets) n += s->size();
    sub.faces.resize(Eigen::Index(n), 3);
    Eigen::Index i = 0;
    for (const auto* s : sets)
      for (int f : *s) sub.faces.row(i++) = mesh.faces.row(f);
    return check_mesh(sub).self_intersections;
  };
  return count({&groups[0], &groups[1]}) - count({&groups[0]}) - count({&groups[1]});
}

struct Control {
  std::string target;
  std::function<double&(Plan&)> var;
  double slope;  // expected d(measured) / d(var)
  double prev_x = NAN, prev_m = NAN;
  double lo = -INFINITY, hi = INFINITY;  // bounds on var, set from its first value
};

}  // namespace

double CrotchShape::max_pinch() const { return 2.0 * lobe_x + kMaxCrotchFront + 40; }

Section crotch_section(const Section& hip, double z, const CrotchShape& shape) {
  // Two thigh lobes touching at the centre (a tape around them bridges the
  // cleft), pinched at the centre front and back.
  const int Kt = int(hip.radii.size());
  const double pinch = std::max(shape.pinch, shape.pinch_min);
  Eigen::VectorXd r(Kt);
  for (int k = 0; k < Kt; ++k) {
    const double th = 2 * kPi * k / Kt;
    const double s = std::abs(std::sin(th)), c = std::cos(th);
    const double t = 2 * s / shape.lobe_y /
                     (c * c / (shape.lobe_x * shape.lobe_x) + s * s / (shape.lobe_y * shape.lobe_y));
    r[k] = std::max(t, std::min(pinch, 0.97 * hip.radii[k]));
  }
  // The buttocks stay the most posterior point, whatever the crotch-length
  // control asks of the pinch; past the hip's back its excess moves the front.
  const double back_cap = hip.radii[Kt / 2] - 3;
  const double front_extra = std::clamp(pinch - back_cap, 0.0, kMaxCrotchFront);
  r[0] = std::min(pinch, hip.radii[0] - 2) + front_extra;
  r[Kt / 2] = std::min(pinch, back_cap);
  Section out = make_section(Vec3(0, 0, z), Vec3::UnitZ(), Vec3::UnitX(), r);
  // A tight spline: between the pinch and the lobes a loose one overshoots
  // and loops about the centre.
  out.tension = 0.5;
  return out;
}

SynthesisResult synthesize_body(const Person& person, const SynthesisOptions& opts) {
  Plan q = initial_plan(person, opts);
  SynthesisResult res;
  res.targets = ansur_targets(person);
  for (const auto& [name, value] : opts.extra_targets) {
    if (name != "ankle_height")
      throw InvalidInputError(fmt::format(
          "Violated constraint: SynthesisOptions::extra_targets holds only ankle_height (has '{}')", name));
    if (!(std::isfinite(value) && value > 0))
      throw InvalidInputError(fmt::format(
          "Violated constraint: SynthesisOptions::extra_targets['{}'] > 0 (is {})", name, value));
    res.targets[name] = value;
  }
  const auto& cat = builtin_catalogue();

  std::vector<Control> controls = {
      {"stature", [](Plan& p) -> double& { return p.H; }, 1},
      {"cervicale_height", [](Plan& p) -> double& { return p.z_ce; }, 1},
      {"front_neck_height", [](Plan& p) -> double& { return p.z_su; }, 1},
      {"acromion_height", [](Plan& p) -> double& { return p.z_acro; }, 1},
      {"axilla_height", [](Plan& p) -> double& { return p.z_axilla; }, 1},
      {"bust_height", [](Plan& p) -> double& { return p.z_bust; }, 1},
      {"omphalion_height", [](Plan& p) -> double& { return p.z_omph; }, 1},
      {"hip_height", [](Plan& p) -> double& { return p.z_hip; }, 1},
      {"crotch_height", [](Plan& p) -> double& { return p.z_crotch; }, 1},
      {"knee_height", [](Plan& p) -> double& { return p.z_knee; }, 1},
      // Set before the soles go onto the floor, the ankle rides on the lowest
      // foot point's depth (10-17 mm) unless it is held.
      {"ankle_height", [](Plan& p) -> double& { return p.z_ankle; }, 1},
      {"bust_girth", [](Plan& p) -> double& { return p.bust.girth; }, 1},
      {"bust_depth", [](Plan& p) -> double& { return p.bust.depth; }, 1},
      {"omphalion_waist_girth", [](Plan& p) -> double& { return p.omph.girth; }, 1},
      {"waist_breadth", [](Plan& p) -> double& { return p.omph.breadth; }, 1},
      {"waist_depth", [](Plan& p) -> double& { return p.omph.depth; }, 1},
      {"hip_girth", [](Plan& p) -> double& { return p.hip.girth; }, 1},
      {"hip_breadth", [](Plan& p) -> double& { return p.hip.breadth; }, 1},
      {"hip_depth", [](Plan& p) -> double& { return p.hip.depth; }, 1},
      {"thigh_girth", [](Plan& p) -> double& { return p.thigh_g; }, 1},
      {"lower_thigh_girth", [](Plan& p) -> double& { return p.lower_thigh_g; }, 1},
      {"calf_girth", [](Plan& p) -> double& { return p.calf_g; }, 1},
      {"ankle_girth", [](Plan& p) -> double& { return p.ankle_g; }, 1},
      {"neck_girth", [](Plan& p) -> double& { return p.neck_g; }, 1},
      {"neck_base_girth", [](Plan& p) -> double& { return p.neck_base_g; }, 1},
      {"head_girth", [](Plan& p) -> double& { return p.head_g; }, 1},
      {"wrist_girth", [](Plan& p) -> double& { return p.wrist_g; }, 1},
      {"shoulder_breadth", [](Plan& p) -> double& { return p.acro.breadth; }, 1},
      {"shoulder_length", [](Plan& p) -> double& { return p.neck_base_b; }, -0.5},
      {"upper_arm_length", [](Plan& p) -> double& { return p.L_upper; }, 1},
      {"arm_length", [](Plan& p) -> double& { return p.L_lower; }, 1},
      {"crotch_length", [](Plan& p) -> double& { return p.crotch_pinch; }, 2},
      {"vertical_trunk_girth", [](Plan& p) -> double& { return p.trunk_depth_factor; }, 250},
  };
  // Only controls whose target the person has.
  std::erase_if(controls, [&](const Control& c) { return !res.targets.count(c.target); });
  // An infeasible combination of targets (a girth no section of that breadth and
  // depth can have) must not run a control away: each stays within a band around
  // its first value.
  for (auto& c : controls) {
    const double x0 = c.var(q);
    const double band = c.slope == 1 && x0 > 100 ? 0.15 * x0 : 2.0 * std::abs(x0);
    c.lo = x0 - band, c.hi = x0 + band;
    if (c.target == "crotch_length")
      c.lo = q.crotch_pinch_min - kMaxCleft, c.hi = CrotchShape{.lobe_x = q.lobe_x}.max_pinch();
    if (c.target == "vertical_trunk_girth") c.lo = kMinTrunkLever, c.hi = kMaxTrunkDepth;
    // Shoulder joints moved out to clear a broad chest lengthen the measured path
    // from the acromion over the deltoid; the arm's own segment shortens to match.
    if (c.target == "upper_arm_length") c.lo = (1 - kMaxUpperArmShortening) * x0;
  }

  double last_pen = 1e18;
  int it = 0;
  auto solve = [&](int max_iterations) {
    for (int round = 1; round <= max_iterations; ++round) {
      ++it;
      res.model = build_model(q);
      // Soles on the floor: shift the evaluated rings (and the model) down.
      BodyRings rings = evaluate_rings(res.model);
      double zmin = 1e18;
      for (const auto& part : rings.points)
        for (const auto& ring : part) zmin = std::min(zmin, ring.col(2).minCoeff());
      for (auto& sct : res.model.sections) sct.centre.z() -= zmin;
      for (auto& part : rings.points)
        for (auto& ring : part) ring.col(2).array() -= zmin;
      for (auto& part : rings.frames)
        for (auto& f : part) f.centre.z() -= zmin;
      rings.seam.col(2).array() -= zmin;
      for (auto& p : rings.poles) p.z() -= zmin;
      res.measured = measure_rings(rings);
      res.iterations = it;
      // Arms must hang clear of the torso: move the shoulder joints out.
      // (At most 60 mm out; a penetration the move does not cure is left to the
      // mesh check rather than chased.)
      double pen = arm_penetration(rings, builtin_topology(), q.z_axilla - zmin);
      if (pen > 0 && q.joint_y_extra < 60 && pen < last_pen) {
        last_pen = pen;
        q.joint_y_extra = std::min(60.0, q.joint_y_extra + pen + 4);
      } else {
        pen = 0;
      }
      double worst = 0;
      for (const auto& [name, target] : res.targets) {
        const double e = res.measured.values.values[cat.index(name)] - target;
        res.errors[name] = e;
        if (std::abs(e) > worst) worst = std::abs(e), res.worst = name;
      }
      res.max_abs_error_mm = worst;
      if ((worst <= opts.tolerance_mm && pen == 0) || round == max_iterations) break;

      // Stop when no control moves any more: the rest are pinned at their bounds
      // (targets no body of this topology meets together, such as a girth beyond
      // the box of its breadth and depth).
      double largest_step = 0;
      for (auto& c : controls) {
        const double m = res.measured.values.values[cat.index(c.target)];
        double& x = c.var(q);
        double slope = c.slope;
        if (std::isfinite(c.prev_x) && std::abs(x - c.prev_x) > 1e-9) {
          const double s = (m - c.prev_m) / (x - c.prev_x);
          if (s * c.slope > 0 && std::abs(s) > 0.2 * std::abs(c.slope) && std::abs(s) < 5 * std::abs(c.slope)) slope = s;
        }
        c.prev_x = x, c.prev_m = m;
        const double before = x;
        x = std::clamp(x + (res.targets[c.target] - m) / slope, c.lo, c.hi);
        largest_step = std::max(largest_step, std::abs((x - before) * slope));
      }
      if (pen == 0 && largest_step < 0.05) break;
    }
  };
  solve(opts.max_iterations);
  // The clearance probes sample the arm's rings and bands; faces can still cross
  // between the samples (a deep chest against the armhole band). The rings' own
  // surface decides (build_mesh untangles what crosses after these rounds): while
  // arm and torso faces intersect, the shoulder joints move out and the targets are
  // met again.
  for (int round = 0;
       round < kArmRounds && arm_torso_crossings(assemble_ring_mesh(evaluate_rings(res.model))) > 0;
       ++round) {
    q.joint_y_extra += kArmStepMm;
    solve(kArmRoundIterations);
  }
  res.model.landmarks = res.measured.landmarks;
  res.crotch = q.crotch_built;
  // The navel: an adult's is some 15 mm across at half its depth (radius 14 mm
  // to where it meets the belly) and 8 mm deep.
  res.navel = {.centre = res.measured.landmarks.at("omphalion"), .normal = Vec3::UnitX(),
               .radius_mm = kNavelRadiusMm, .depth_mm = kNavelDepthMm};
  return res;
}

}  // namespace sartor::modeling
