#include "surrogate/shape_space.h"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "modeling/core/errors.h"

namespace sartor::surrogate {

ShapeSpace::ShapeSpace(Eigen::VectorXd mean, Eigen::MatrixXd components, Eigen::VectorXd variances,
                       double explained)
    : mean_(std::move(mean)), components_(std::move(components)), variances_(std::move(variances)),
      explained_(explained) {}

Eigen::VectorXd ShapeSpace::project(const Eigen::VectorXd& x) const {
  return components_.transpose() * (x - mean_);
}

Eigen::VectorXd ShapeSpace::reconstruct(const Eigen::VectorXd& c) const {
  return mean_ + components_ * c;
}

double ShapeSpace::mahalanobis(const Eigen::VectorXd& c) const {
  double d2 = 0;
  for (int i = 0; i < c.size(); ++i)
    if (variances_[i] > 0) d2 += c[i] * c[i] / variances_[i];
  return std::sqrt(d2);
}

ShapeSpace fit_shape_space(const Eigen::MatrixXd& bodies, const ShapeSpaceOptions& opts) {
  if (!(opts.keep_variance > 0 && opts.keep_variance <= 1))
    throw InvalidInputError("Violated constraint: ShapeSpaceOptions::keep_variance in (0, 1]");
  if (opts.max_components < 1)
    throw InvalidInputError("Violated constraint: ShapeSpaceOptions::max_components >= 1");
  const int n = int(bodies.rows());
  if (n < 2) throw InvalidInputError("a shape space needs at least 2 bodies, got " + std::to_string(n));
  if (!bodies.allFinite()) throw InvalidInputError("body vectors contain NaN or infinite values");

  const Eigen::VectorXd mean = bodies.colwise().mean().transpose();
  const Eigen::MatrixXd centred = bodies.rowwise() - mean.transpose();
  const double total_ss = centred.squaredNorm();
  const int small = int(std::min(centred.rows(), centred.cols()));
  const int sketch = opts.max_components + 20;
  if (4 * sketch <= small && total_ss > 0) {
    // Randomised range finder (Halko, Martinsson & Tropp 2011, algorithm 4.4 with
    // two power iterations): the leading components of a 2,000 by 1,088 body
    // matrix in a tenth of a full SVD's time. The share of variance is against
    // the exact total, so the cut at keep_variance is the same; when the sketch
    // cannot reach it, the full SVD below decides.
    std::mt19937_64 rng(12345);
    std::normal_distribution<double> gauss(0, 1);
    Eigen::MatrixXd omega(centred.cols(), sketch);
    for (Eigen::Index i = 0; i < omega.size(); ++i) omega.data()[i] = gauss(rng);
    auto orth = [](const Eigen::MatrixXd& a) {
      return Eigen::MatrixXd(Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ() *
                             Eigen::MatrixXd::Identity(a.rows(), a.cols()));
    };
    Eigen::MatrixXd q = orth(centred * omega);
    for (int it = 0; it < 2; ++it) q = orth(centred * orth(centred.transpose() * q));
    const Eigen::MatrixXd b = q.transpose() * centred;  // sketch by #P
    Eigen::BDCSVD<Eigen::MatrixXd> small_svd(b, Eigen::ComputeThinV);
    const Eigen::VectorXd var = small_svd.singularValues().array().square() / double(n - 1);
    const double total = total_ss / double(n - 1);
    int keep = 0;
    double kept = 0;
    while (keep < var.size() && keep < opts.max_components && kept / total < opts.keep_variance) {
      kept += var[keep];
      ++keep;
    }
    if (kept / total >= opts.keep_variance || keep == opts.max_components) {
      keep = std::max(keep, 1);
      return ShapeSpace(mean, small_svd.matrixV().leftCols(keep), var.head(keep), kept / total);
    }
  }
  // The right singular vectors of the centred data are the principal directions;
  // the squared singular values over n - 1 their variances.
  Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
  const Eigen::VectorXd var = svd.singularValues().array().square() / double(n - 1);
  const double total = var.sum();
  int keep = 0;
  double kept = 0;
  // A direction of no variance (rounding's share of it) is never kept: with
  // keep_variance = 1 the sum of the others can fall short of the total by an ulp.
  while (keep < var.size() && keep < opts.max_components &&
         (total <= 0 || (kept / total < opts.keep_variance && var[keep] > 1e-12 * total))) {
    kept += var[keep];
    ++keep;
  }
  keep = std::max(keep, 1);
  return ShapeSpace(mean, svd.matrixV().leftCols(keep), var.head(keep),
                    total > 0 ? kept / total : 1.0);
}

}  // namespace sartor::surrogate
