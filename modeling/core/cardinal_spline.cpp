#include "modeling/core/cardinal_spline.h"

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {
// Basis weights of [P_{i-1}, P_i, P_{i+1}, P_{i+2}] at u (Wang-Qin-Guan eq. 3).
inline void cardinal_weights(double s, double u, double w[4]) {
  const double u2 = u * u, u3 = u2 * u;
  w[0] = -s * u3 + 2 * s * u2 - s * u;
  w[1] = (2 - s) * u3 + (s - 3) * u2 + 1;
  w[2] = (s - 2) * u3 + (3 - 2 * s) * u2 + s * u;
  w[3] = s * u3 - s * u2;
}
}  // namespace

Vec2 cardinal_point(const Points2& keys, double tension, int segment, double u) {
  const int k = int(keys.rows());
  SARTOR_ASSERT(k >= 3, "a closed spline needs 3 key points");
  const double s = 0.5 * (1.0 - tension);
  double w[4];
  cardinal_weights(s, u, w);
  Vec2 p = Vec2::Zero();
  for (int j = 0; j < 4; ++j) {
    int idx = ((segment - 1 + j) % k + k) % k;
    p += w[j] * keys.row(idx).transpose();
  }
  return p;
}

Points2 sample_cardinal(const Points2& keys, double tension, int per_segment) {
  const int k = int(keys.rows());
  SARTOR_ASSERT(k >= 3 && per_segment >= 1, "bad spline sampling");
  const double s = 0.5 * (1.0 - tension);
  // The weights depend only on u, so compute them once per sample position.
  std::vector<double> w(4 * per_segment);
  for (int q = 0; q < per_segment; ++q) cardinal_weights(s, double(q) / per_segment, &w[4 * q]);
  Points2 out(k * per_segment, 2);
  for (int i = 0; i < k; ++i) {
    const int i0 = (i - 1 + k) % k, i1 = i, i2 = (i + 1) % k, i3 = (i + 2) % k;
    for (int q = 0; q < per_segment; ++q) {
      const double* ww = &w[4 * q];
      out.row(i * per_segment + q) = ww[0] * keys.row(i0) + ww[1] * keys.row(i1) +
                                     ww[2] * keys.row(i2) + ww[3] * keys.row(i3);
    }
  }
  return out;
}

}  // namespace sartor::modeling
