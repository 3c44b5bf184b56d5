#include "modeling/garment/bspline.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {

// Uniform cubic B-spline basis at local parameter s in [0, 1].
Eigen::Vector4d basis(double s) {
  const double s2 = s * s, s3 = s2 * s;
  return Eigen::Vector4d((1 - s) * (1 - s) * (1 - s) / 6, (3 * s3 - 6 * s2 + 4) / 6,
                         (-3 * s3 + 3 * s2 + 3 * s + 1) / 6, s3 / 6);
}

}  // namespace

CubicBSpline::CubicBSpline(const Points2& p, bool closed) : closed_(closed) {
  const int n = int(p.rows());
  if (n < (closed ? 3 : 2))
    throw InvalidInputError("feature curve: a cubic B-spline needs at least " +
                            std::to_string(closed ? 3 : 2) + " points, got " + std::to_string(n));
  for (int i = 0; i + 1 < n + (closed ? 1 : 0); ++i)
    if ((p.row((i + 1) % n) - p.row(i)).norm() < 1e-9)
      throw InvalidInputError("feature curve: points " + std::to_string(i) + " and " +
                              std::to_string((i + 1) % n) + " coincide");
  // A point at a knot is (c[i-1] + 4 c[i] + c[i+1]) / 6.
  if (closed) {
    segments_ = n;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) {
      A(i, (i + n - 1) % n) += 1.0 / 6;
      A(i, i) += 4.0 / 6;
      A(i, (i + 1) % n) += 1.0 / 6;
    }
    control_ = A.partialPivLu().solve(Eigen::MatrixXd(p));
  } else {
    segments_ = n - 1;
    // Control points c[0..n+1]; c[0] = 2 c[1] - c[2] and c[n+1] = 2 c[n] - c[n-1]
    // put zero curvature at the ends, and then the ends interpolate exactly.
    const int m = n + 2;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(m, 2);
    A(0, 0) = 1, A(0, 1) = -2, A(0, 2) = 1;
    A(m - 1, m - 1) = 1, A(m - 1, m - 2) = -2, A(m - 1, m - 3) = 1;
    for (int i = 0; i < n; ++i) {
      A(i + 1, i) = 1.0 / 6, A(i + 1, i + 1) = 4.0 / 6, A(i + 1, i + 2) = 1.0 / 6;
      b.row(i + 1) = p.row(i);
    }
    control_ = A.partialPivLu().solve(b);
  }
}

Vec2 CubicBSpline::at(double u) const {
  const int n = int(control_.rows());
  int i;
  double s;
  if (closed_) {
    u = std::fmod(u, double(segments_));
    if (u < 0) u += segments_;
    i = std::min(int(std::floor(u)), segments_ - 1);
    s = u - i;
    const Eigen::Vector4d w = basis(s);
    Vec2 out = Vec2::Zero();
    for (int k = 0; k < 4; ++k) out += w[k] * control_.row((i - 1 + k + n) % n).transpose();
    return out;
  }
  u = std::clamp(u, 0.0, double(segments_));
  i = std::min(int(std::floor(u)), segments_ - 1);
  s = u - i;
  const Eigen::Vector4d w = basis(s);
  Vec2 out = Vec2::Zero();
  for (int k = 0; k < 4; ++k) out += w[k] * control_.row(i + k).transpose();
  return out;
}

Points2 CubicBSpline::sample(double u0, double u1, double spacing) const {
  SARTOR_ASSERT(u1 > u0 && spacing > 0);
  // A fine polyline, then points at equal arc length along it.
  const int fine = std::max(16, int(std::ceil((u1 - u0) * 128)));
  std::vector<double> us(fine + 1), cum(fine + 1, 0.0);
  Vec2 prev = at(u0);
  for (int k = 0; k <= fine; ++k) {
    us[k] = u0 + (u1 - u0) * k / fine;
    const Vec2 q = at(us[k]);
    if (k > 0) cum[k] = cum[k - 1] + (q - prev).norm();
    prev = q;
  }
  const double len = cum.back();
  const int steps = std::max(1, int(std::ceil(len / spacing)));
  Points2 out(steps + 1, 2);
  int j = 0;
  for (int k = 0; k <= steps; ++k) {
    const double target = len * k / steps;
    while (j + 1 < fine && cum[j + 1] < target) ++j;
    const double span = std::max(cum[j + 1] - cum[j], 1e-12);
    const double f = std::clamp((target - cum[j]) / span, 0.0, 1.0);
    out.row(k) = at(us[j] + f * (us[j + 1] - us[j])).transpose();
  }
  out.row(0) = at(u0).transpose();
  out.row(steps) = at(u1).transpose();
  return out;
}

}  // namespace sartor::modeling
