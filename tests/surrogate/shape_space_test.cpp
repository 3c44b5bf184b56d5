#include "surrogate/shape_space.h"

#include <gtest/gtest.h>

#include <random>

#include "modeling/core/errors.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::surrogate {
namespace {

// Rows drawn from a known 3-dimensional subspace of R^20 plus tiny noise.
Eigen::MatrixXd low_rank_rows(int n, Eigen::MatrixXd* basis_out) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  Eigen::MatrixXd basis = Eigen::MatrixXd::NullaryExpr(20, 3, [&] { return g(rng); });
  basis = Eigen::HouseholderQR<Eigen::MatrixXd>(basis).householderQ() * Eigen::MatrixXd::Identity(20, 3);
  Eigen::MatrixXd rows(n, 20);
  const double sd[3] = {10, 5, 2};
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(20, 7.0);
    for (int k = 0; k < 3; ++k) x += sd[k] * g(rng) * basis.col(k);
    for (int j = 0; j < 20; ++j) x[j] += 1e-4 * g(rng);
    rows.row(i) = x.transpose();
  }
  if (basis_out) *basis_out = basis;
  return rows;
}

TEST(ShapeSpace, recovers_a_known_subspace_and_its_variances) {
  Eigen::MatrixXd basis;
  const Eigen::MatrixXd rows = low_rank_rows(4000, &basis);
  const ShapeSpace s = fit_shape_space(rows, {.keep_variance = 0.999});
  ASSERT_EQ(s.components(), 3);
  EXPECT_NEAR(s.variances()[0], 100, 6);
  EXPECT_NEAR(s.variances()[1], 25, 1.5);
  EXPECT_NEAR(s.variances()[2], 4, 0.3);
  // The fitted basis spans the true one: projecting it loses (almost) nothing.
  const Eigen::MatrixXd residual = basis - s.basis() * (s.basis().transpose() * basis);
  EXPECT_LT(residual.norm(), 1e-3);
  EXPECT_NEAR(s.mean()[0], 7.0, 0.5);
}

TEST(ShapeSpace, projection_round_trips_inside_the_space) {
  const ShapeSpace s = fit_shape_space(low_rank_rows(500, nullptr), {.keep_variance = 0.9999});
  const Eigen::VectorXd c = Eigen::Vector3d(3, -2, 1);
  EXPECT_LT((s.project(s.reconstruct(c)) - c).norm(), 1e-9);
  EXPECT_NEAR(s.mahalanobis(Eigen::VectorXd::Zero(3)), 0, 1e-12);
  EXPECT_GT(s.mahalanobis(c), s.mahalanobis(0.5 * c));
}

TEST(ShapeSpace, keeps_the_requested_share_of_variance) {
  const ShapeSpace s = fit_shape_space(low_rank_rows(500, nullptr), {.keep_variance = 0.8});
  EXPECT_GE(s.explained_variance(), 0.8);
  EXPECT_LT(s.components(), 3);
}

TEST(ShapeSpace, spans_synthesised_bodies) {
  // Twenty bodies of the fixed topology: all of them lie in the space that keeps
  // every direction, and the mean body is a valid feature model.
  using namespace modeling;
  const auto people = sample_people(builtin_population(), Sex::female, 20, 9);
  Eigen::MatrixXd rows(20, builtin_topology().parameter_count());
  for (int i = 0; i < 20; ++i) rows.row(i) = synthesize_body(people[i]).model.to_vector().transpose();
  const ShapeSpace s = fit_shape_space(rows, {.keep_variance = 1.0});
  EXPECT_LE(s.components(), 19);
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd x = rows.row(i).transpose();
    EXPECT_LT((s.reconstruct(s.project(x)) - x).cwiseAbs().maxCoeff(), 1e-6);
  }
  const FeatureModel mean = FeatureModel::from_vector(builtin_topology(), s.mean());
  EXPECT_NO_THROW(validate_model(builtin_topology(), mean));
}

TEST(ShapeSpace, refuses_bad_input) {
  EXPECT_THROW(fit_shape_space(Eigen::MatrixXd::Zero(1, 4)), InvalidInputError);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Zero(3, 2);
  nan(1, 1) = std::nan("");
  EXPECT_THROW(fit_shape_space(nan), InvalidInputError);
  EXPECT_THROW(fit_shape_space(Eigen::MatrixXd::Zero(3, 2), {.keep_variance = 0}), InvalidInputError);
}

}  // namespace
}  // namespace sartor::surrogate

namespace sartor::surrogate {
namespace {

// Large sets go through the randomised SVD: it must agree with a full SVD.
TEST(ShapeSpace, randomised_path_matches_a_full_svd_on_a_large_set) {
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0, 1);
  const int n = 700, p = 600, rank = 30;
  Eigen::MatrixXd factors = Eigen::MatrixXd::NullaryExpr(n, rank, [&] { return g(rng); });
  for (int k = 0; k < rank; ++k) factors.col(k) *= 50.0 * std::pow(0.8, k);  // decaying spectrum
  const Eigen::MatrixXd loadings = Eigen::MatrixXd::NullaryExpr(rank, p, [&] { return g(rng); });
  Eigen::MatrixXd rows = factors * loadings;
  rows += Eigen::MatrixXd::NullaryExpr(n, p, [&] { return 0.01 * g(rng); });
  const ShapeSpace s = fit_shape_space(rows, {.keep_variance = 0.99, .max_components = 25});

  const Eigen::MatrixXd centred = rows.rowwise() - rows.colwise().mean();
  Eigen::BDCSVD<Eigen::MatrixXd> full(centred, Eigen::ComputeThinV);
  const Eigen::VectorXd var = full.singularValues().array().square() / double(n - 1);
  double kept = 0;
  int keep = 0;
  while (kept / var.sum() < 0.99) kept += var[keep++];
  ASSERT_EQ(s.components(), keep);
  for (int k = 0; k < keep; ++k) EXPECT_NEAR(s.variances()[k], var[k], 1e-6 * var[0]) << k;
  EXPECT_NEAR(s.explained_variance(), kept / var.sum(), 1e-9);
  // The same subspace: the cosines of the principal angles are all 1.
  const Eigen::VectorXd cosines =
      Eigen::JacobiSVD<Eigen::MatrixXd>(s.basis().transpose() * full.matrixV().leftCols(keep)).singularValues();
  EXPECT_GT(cosines.minCoeff(), 1 - 1e-6);
}

}  // namespace
}  // namespace sartor::surrogate
