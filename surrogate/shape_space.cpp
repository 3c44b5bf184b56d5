#include "surrogate/shape_space.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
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
  // The right singular vectors of the centred data are the principal directions;
  // the squared singular values over n - 1 their variances.
  Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
  const Eigen::VectorXd var = svd.singularValues().array().square() / double(n - 1);
  const double total = var.sum();
  int keep = 0;
  double kept = 0;
  while (keep < var.size() && keep < opts.max_components &&
         (total <= 0 || kept / total < opts.keep_variance)) {
    kept += var[keep];
    ++keep;
  }
  keep = std::max(keep, 1);
  return ShapeSpace(mean, svd.matrixV().leftCols(keep), var.head(keep),
                    total > 0 ? kept / total : 1.0);
}

}  // namespace sartor::surrogate
