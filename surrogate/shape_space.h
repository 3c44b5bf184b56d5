#pragma once
/// \file A low-dimensional shape space of fixed-topology bodies: principal
/// components of their flat feature-model vectors (FeatureModel::to_vector), the
/// space the surrogate regresses into and the generator's Mahalanobis prior lives
/// in.

#include <Eigen/Core>

namespace sartor::surrogate {

/// Options for fit_shape_space.
struct ShapeSpaceOptions {
  double keep_variance = 0.995;  ///< share of the total variance the kept components explain
  int max_components = 200;      ///< never more than this many components
};

/// Principal components of a set of body vectors.
class ShapeSpace {
 public:
  ShapeSpace() = default;
  /// \param mean #P vector; \param components #P by #C, orthonormal columns;
  /// \param variances #C variances (descending) along the components.
  ShapeSpace(Eigen::VectorXd mean, Eigen::MatrixXd components, Eigen::VectorXd variances,
             double explained);

  int dimension() const { return int(mean_.size()); }          ///< P
  int components() const { return int(variances_.size()); }   ///< C
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& basis() const { return components_; }
  const Eigen::VectorXd& variances() const { return variances_; }
  double explained_variance() const { return explained_; }     ///< share kept, in [0, 1]

  /// Coefficients of a body vector (#P) in the space (#C).
  Eigen::VectorXd project(const Eigen::VectorXd& x) const;
  /// The body vector (#P) of coefficients (#C).
  Eigen::VectorXd reconstruct(const Eigen::VectorXd& coefficients) const;
  /// Mahalanobis distance of coefficients from the mean body.
  double mahalanobis(const Eigen::VectorXd& coefficients) const;

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd components_;
  Eigen::VectorXd variances_;
  double explained_ = 0;
};

/// \brief Fit a shape space to #N by #P body vectors (one body per row). Large sets
/// (min(N, P) >= 4 (max_components + 20)) use a randomised SVD with two power
/// iterations, seeded, so the result is the same on every run.
/// \throw InvalidInputError for fewer than 2 rows, non-finite values or invalid
/// options.
ShapeSpace fit_shape_space(const Eigen::MatrixXd& bodies, const ShapeSpaceOptions& opts = {});

}  // namespace sartor::surrogate
