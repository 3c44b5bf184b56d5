#include "modeling/core/section_geometry.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "modeling/core/cardinal_spline.h"
#include "modeling/core/errors.h"

namespace sartor::modeling {

Points2 polar_key_points(const Eigen::VectorXd& radii) {
  const int k = int(radii.size());
  Points2 p(k, 2);
  for (int i = 0; i < k; ++i) {
    const double th = 2 * M_PI * i / k;
    p(i, 0) = radii[i] * std::cos(th);
    p(i, 1) = radii[i] * std::sin(th);
  }
  return p;
}

Points2 convex_hull(const Points2& points) {
  const int n = int(points.rows());
  if (n < 3) return points;
  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return points(a, 0) < points(b, 0) || (points(a, 0) == points(b, 0) && points(a, 1) < points(b, 1));
  });
  auto cross = [&](int o, int a, int b) {
    return (points(a, 0) - points(o, 0)) * (points(b, 1) - points(o, 1)) -
           (points(a, 1) - points(o, 1)) * (points(b, 0) - points(o, 0));
  };
  std::vector<int> h(2 * n);
  int m = 0;
  for (int i = 0; i < n; ++i) {
    while (m >= 2 && cross(h[m - 2], h[m - 1], idx[i]) <= 0) --m;
    h[m++] = idx[i];
  }
  for (int i = n - 2, lo = m + 1; i >= 0; --i) {
    while (m >= lo && cross(h[m - 2], h[m - 1], idx[i]) <= 0) --m;
    h[m++] = idx[i];
  }
  m = std::max(m - 1, 1);
  Points2 out(m, 2);
  for (int i = 0; i < m; ++i) out.row(i) = points.row(h[i]);
  return out;
}

double polygon_perimeter(const Points2& poly) {
  const int n = int(poly.rows());
  double p = 0;
  for (int i = 0; i < n; ++i) p += (poly.row((i + 1) % n) - poly.row(i)).norm();
  return p;
}

double polygon_area(const Points2& poly) {
  const int n = int(poly.rows());
  double a = 0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    a += poly(i, 0) * poly(j, 1) - poly(j, 0) * poly(i, 1);
  }
  return 0.5 * a;
}

double hull_perimeter(const Points2& points) { return polygon_perimeter(convex_hull(points)); }

std::vector<double> polar_resample(const Points2& contour, const std::vector<double>& angles) {
  const int n = int(contour.rows());
  SARTOR_ASSERT(n >= 3, "contour too small");
  // Polar coordinates, unwrapped so they increase around the contour.
  std::vector<double> th(n), r(n);
  for (int i = 0; i < n; ++i) {
    th[i] = std::atan2(contour(i, 1), contour(i, 0));
    r[i] = std::hypot(contour(i, 0), contour(i, 1));
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  for (int i = 0; i < n; ++i)
    if (th[i] < 0) th[i] += 2 * M_PI;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return th[a] < th[b]; });
  std::vector<double> ts(n), rs(n);
  for (int i = 0; i < n; ++i) ts[i] = th[order[i]], rs[i] = r[order[i]];
  std::vector<double> out(angles.size());
  for (std::size_t q = 0; q < angles.size(); ++q) {
    double a = std::fmod(angles[q], 2 * M_PI);
    if (a < 0) a += 2 * M_PI;
    auto it = std::upper_bound(ts.begin(), ts.end(), a);
    int hi = int(it - ts.begin());
    int lo = hi - 1;
    double t_lo, t_hi;
    if (hi == 0) {
      lo = n - 1, hi = 0, t_lo = ts[lo] - 2 * M_PI, t_hi = ts[0];
    } else if (hi == n) {
      lo = n - 1, hi = 0, t_lo = ts[lo], t_hi = ts[0] + 2 * M_PI;
    } else {
      t_lo = ts[lo], t_hi = ts[hi];
    }
    const double f = t_hi > t_lo ? (a - t_lo) / (t_hi - t_lo) : 0.0;
    out[q] = rs[lo] + f * (rs[hi] - rs[lo]);
  }
  return out;
}

Points2 section_contour(const Eigen::VectorXd& radii, double tension, int per_segment) {
  return sample_cardinal(polar_key_points(radii), tension, per_segment);
}

}  // namespace sartor::modeling
