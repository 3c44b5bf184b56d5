#include "modeling/scan/orient.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDeg = std::numbers::pi / 180;
constexpr std::size_t kSample = 100'000;

void validate(const OrientOptions& o) {
  auto check = [](bool ok, const char* what) {
    if (!ok) throw InvalidInputError(std::string("Violated constraint: OrientOptions::") + what);
  };
  auto share = [](double v) { return std::isfinite(v) && v > 0 && v < 1; };
  check(share(o.knee_level), "knee_level in (0, 1)");
  check(share(o.knee_half_thickness), "knee_half_thickness in (0, 1)");
  check(std::isfinite(o.coarse_step_deg) && o.coarse_step_deg > 0 && o.coarse_step_deg <= 45,
        "coarse_step_deg in (0, 45]");
  check(std::isfinite(o.fine_step_deg) && o.fine_step_deg > 0, "fine_step_deg > 0");
  check(std::isfinite(o.fine_range_deg) && o.fine_range_deg >= 0 && o.fine_range_deg <= 90, "fine_range_deg in [0, 90]");
  check(std::isfinite(o.width_quantile) && o.width_quantile >= 0 && o.width_quantile < 0.5, "width_quantile in [0, 0.5)");
  check(std::isfinite(o.foot_height_mm) && o.foot_height_mm > 0, "foot_height_mm > 0");
  check(share(o.ankle_level), "ankle_level in (0, 1)");
  check(share(o.ankle_half_thickness), "ankle_half_thickness in (0, 1)");
  check(share(o.torso_level), "torso_level in (0, 1)");
  check(o.min_slice_points >= 3, "min_slice_points >= 3");
}

double quantile_inplace(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Horizontal positions of the points with z in [z0, z1].
std::vector<Vec2> slice(const Points& p, double z0, double z1) {
  std::vector<Vec2> s;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    if (p(i, 2) >= z0 && p(i, 2) <= z1) s.emplace_back(p(i, 0), p(i, 1));
  return s;
}

void require(const std::vector<Vec2>& s, const OrientOptions& o, const char* what, double z0, double z1) {
  if (s.size() < o.min_slice_points)
    throw InvalidInputError(fmt::format(
        "orient: the {} slice at {:.0f}-{:.0f} mm holds {} points (at least {} needed); is this a standing "
        "body, z up with the soles at z = 0?",
        what, z0, z1, s.size(), o.min_slice_points));
}

// Robust extent of the slice along direction theta (radians), and low quantile.
struct Extent {
  double width, lo, hi;
};
Extent extent_along(const std::vector<Vec2>& s, double theta, double q, std::vector<double>& buf) {
  const double c = std::cos(theta), sn = std::sin(theta);
  buf.resize(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) buf[i] = c * s[i].x() + sn * s[i].y();
  const double lo = quantile_inplace(buf, q), hi = quantile_inplace(buf, 1 - q);
  return {hi - lo, lo, hi};
}

double wrap180(double deg) {  // into (-180, 180]
  deg = std::fmod(deg, 360);
  if (deg <= -180) deg += 360;
  if (deg > 180) deg -= 360;
  return deg;
}

}  // namespace

std::string OrientResult::brief_report() const {
  return fmt::format(
      "orient: facing {:.1f} deg, turned {:+.1f} deg; knee slice {:.0f} mm from the side, {:.0f} mm across "
      "(contrast {:.2f}, {} points); toes {:.0f} mm ahead of the ankles, heels {:.0f} mm behind (confidence "
      "{:.2f}, {} foot points); centre ({:.1f}, {:.1f}) mm; {:.0f} ms",
      facing_deg, yaw_deg, knee_width_mm, knee_across_mm, width_contrast, knee_points, toe_reach_mm, heel_reach_mm,
      front_confidence, foot_points, centre.x(), centre.y(), 1000 * seconds);
}

OrientResult orient(const Points& points, const OrientOptions& opts) {
  const auto t0 = Clock::now();
  validate(opts);
  if (!points.allFinite()) throw InvalidInputError("orient: the scan has a non-finite coordinate");
  if (points.rows() < static_cast<Eigen::Index>(opts.min_slice_points))
    throw InvalidInputError(fmt::format("orient: {} points; a body scan has many more", points.rows()));
  OrientResult res;

  // Levels are shares of the height from the soles (robust low and high z).
  std::vector<double> zs;
  const Eigen::Index step = std::max<Eigen::Index>(1, points.rows() / static_cast<Eigen::Index>(kSample));
  for (Eigen::Index i = 0; i < points.rows(); i += step) zs.push_back(points(i, 2));
  const double sole = quantile_inplace(zs, 0.001), crown = quantile_inplace(zs, 0.9995);
  const double h = crown - sole;
  res.height_mm = h;
  if (!(h > 0)) throw InvalidInputError("orient: the scan has no height");

  // Wang, Chang & Yuen §4.2: the knee slice is narrowest seen from the side, where
  // the legs overlap; the direction of least projected width is the front-back axis.
  const double kz0 = sole + (opts.knee_level - opts.knee_half_thickness) * h;
  const double kz1 = sole + (opts.knee_level + opts.knee_half_thickness) * h;
  const std::vector<Vec2> knee = slice(points, kz0, kz1);
  require(knee, opts, "knee", kz0, kz1);
  res.knee_points = knee.size();
  std::vector<double> buf;
  double best = 0, best_w = std::numeric_limits<double>::infinity(), across = 0;
  for (double deg = 0; deg < 180; deg += opts.coarse_step_deg) {
    const double w = extent_along(knee, deg * kDeg, opts.width_quantile, buf).width;
    across = std::max(across, w);
    if (w < best_w) {
      best_w = w;
      best = deg;
    }
  }
  const double coarse = best;
  for (double d = -opts.fine_range_deg; d <= opts.fine_range_deg + 1e-9; d += opts.fine_step_deg) {
    const double w = extent_along(knee, (coarse + d) * kDeg, opts.width_quantile, buf).width;
    if (w < best_w) {
      best_w = w;
      best = coarse + d;
    }
  }
  res.knee_width_mm = best_w;
  res.knee_across_mm = across;
  res.width_contrast = across > 0 ? 1 - best_w / across : 0;

  // Wang, Chang & Yuen §4.2, toe and heel: the feet point forward, so at the lowest
  // few centimetres the points reach farther ahead of the ankle centre than behind.
  const double az0 = sole + (opts.ankle_level - opts.ankle_half_thickness) * h;
  const double az1 = sole + (opts.ankle_level + opts.ankle_half_thickness) * h;
  const std::vector<Vec2> ankle = slice(points, az0, az1);
  require(ankle, opts, "ankle", az0, az1);
  const std::vector<Vec2> feet = slice(points, -std::numeric_limits<double>::infinity(), sole + opts.foot_height_mm);
  require(feet, opts, "foot", sole, sole + opts.foot_height_mm);
  res.ankle_points = ankle.size();
  res.foot_points = feet.size();
  const double theta = best * kDeg;
  const Vec2 axis(std::cos(theta), std::sin(theta));
  buf.clear();
  for (const auto& a : ankle) buf.push_back(axis.dot(a));
  const double ankle_centre = quantile_inplace(buf, 0.5);
  const Extent fe = extent_along(feet, theta, opts.width_quantile, buf);
  const double ahead = fe.hi - ankle_centre, behind = ankle_centre - fe.lo;
  const bool forward = ahead >= behind;
  res.toe_reach_mm = forward ? ahead : behind;
  res.heel_reach_mm = forward ? behind : ahead;
  const double sum = res.toe_reach_mm + res.heel_reach_mm;
  res.front_confidence = sum > 0 ? (res.toe_reach_mm - res.heel_reach_mm) / sum : 0;

  double facing = forward ? best : best + 180;
  facing = std::fmod(std::fmod(facing, 360) + 360, 360);
  res.facing_deg = facing;
  res.yaw_deg = wrap180(-facing);
  const double yaw = res.yaw_deg * kDeg;
  res.rotation = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  const Eigen::Matrix2d r2 = res.rotation.topLeftCorner<2, 2>();

  // The centre, in the turned frame: midway between the two ankles (2-means on y),
  // or the torso slice's median.
  Vec2 centre = Vec2::Zero();
  if (opts.centre == OrientCentre::ankles) {
    std::vector<Vec2> a(ankle.size());
    for (std::size_t i = 0; i < ankle.size(); ++i) a[i] = r2 * ankle[i];
    buf.resize(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) buf[i] = a[i].y();
    double left = quantile_inplace(buf, 0.9), right = quantile_inplace(buf, 0.1);
    Vec2 ml = Vec2::Zero(), mr = Vec2::Zero();
    for (int it = 0; it < 10; ++it) {
      ml.setZero();
      mr.setZero();
      std::size_t nl = 0, nr = 0;
      for (const auto& q : a)
        if (std::abs(q.y() - left) < std::abs(q.y() - right)) {
          ml += q;
          ++nl;
        } else {
          mr += q;
          ++nr;
        }
      if (nl == 0 || nr == 0) {  // one blob: feet together
        ml = mr = (ml + mr) / static_cast<double>(nl + nr);
        break;
      }
      ml /= static_cast<double>(nl);
      mr /= static_cast<double>(nr);
      left = ml.y();
      right = mr.y();
    }
    centre = 0.5 * (ml + mr);
  } else {
    const double tz0 = sole + (opts.torso_level - 0.01) * h, tz1 = sole + (opts.torso_level + 0.01) * h;
    const std::vector<Vec2> torso = slice(points, tz0, tz1);
    require(torso, opts, "torso", tz0, tz1);
    std::vector<double> xs(torso.size()), ys(torso.size());
    for (std::size_t i = 0; i < torso.size(); ++i) {
      const Vec2 q = r2 * torso[i];
      xs[i] = q.x();
      ys[i] = q.y();
    }
    centre = Vec2(quantile_inplace(xs, 0.5), quantile_inplace(ys, 0.5));
  }
  res.translation = Vec3(-centre.x(), -centre.y(), 0);
  const Vec2 c_in = r2.transpose() * centre;
  res.centre = Vec3(c_in.x(), c_in.y(), 0);

  res.points.resize(points.rows(), 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    res.points.row(i) = (res.rotation * points.row(i).transpose() + res.translation).transpose();
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

}  // namespace sartor::modeling
