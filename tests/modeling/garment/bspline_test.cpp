#include "modeling/garment/bspline.h"

#include <gtest/gtest.h>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

Points2 some_points() {
  Points2 p(5, 2);
  p << 0, 0, 40, 10, 80, -5, 120, 30, 150, 0;
  return p;
}

TEST(CubicBSpline, open_curve_passes_through_its_points) {
  const Points2 p = some_points();
  const CubicBSpline s(p, false);
  ASSERT_EQ(s.segments(), 4);
  for (int i = 0; i < p.rows(); ++i) EXPECT_LT((s.at(i) - p.row(i).transpose()).norm(), 1e-9) << i;
}

TEST(CubicBSpline, closed_curve_passes_through_its_points_and_closes) {
  Points2 p(6, 2);
  for (int i = 0; i < 6; ++i) p.row(i) << 50 * std::cos(i * M_PI / 3), 30 * std::sin(i * M_PI / 3);
  const CubicBSpline s(p, true);
  for (int i = 0; i < p.rows(); ++i) EXPECT_LT((s.at(i) - p.row(i).transpose()).norm(), 1e-9) << i;
  EXPECT_LT((s.at(0) - s.at(6)).norm(), 1e-9);
}

TEST(CubicBSpline, samples_are_evenly_spaced_and_keep_the_ends) {
  const CubicBSpline s(some_points(), false);
  const Points2 q = s.sample(0, 4, 3.0);
  EXPECT_LT((q.row(0) - some_points().row(0)).norm(), 1e-9);
  EXPECT_LT((q.row(q.rows() - 1) - some_points().row(4)).norm(), 1e-9);
  double lo = 1e9, hi = 0;
  for (int i = 1; i < q.rows(); ++i) {
    const double d = (q.row(i) - q.row(i - 1)).norm();
    lo = std::min(lo, d), hi = std::max(hi, d);
  }
  EXPECT_LE(hi, 3.0 + 1e-6);
  EXPECT_GT(lo, 0.9 * hi);
}

TEST(CubicBSpline, rejects_too_few_or_coincident_points) {
  Points2 one(1, 2);
  one << 0, 0;
  EXPECT_TRUE(
      test::throws_with<InvalidInputError>([&] { CubicBSpline(one, false); }, {"at least 2"}));
  Points2 dup(3, 2);
  dup << 0, 0, 0, 0, 1, 1;
  EXPECT_TRUE(
      test::throws_with<InvalidInputError>([&] { CubicBSpline(dup, false); }, {"coincide"}));
}

}  // namespace
}  // namespace sartor::modeling
