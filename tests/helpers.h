#pragma once
/// \file Fixtures shared by the test suites.

#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <string>

#include "modeling/core/types.h"

namespace sartor::test {

/// ../shared/data beside the repository, or nullopt when it is absent.
std::optional<std::filesystem::path> shared_data();

/// The built sartor executable.
std::string sartor_binary();

/// A fresh empty folder under the system temp dir, unique per test.
std::filesystem::path scratch_dir();

/// Run a shell command; returns its exit code and fills `out` with stdout
/// (stderr goes to `err` when given).
int run(const std::string& command, std::string* out = nullptr, std::string* err = nullptr);

/// #n by 3 points on an ellipse in the z = `z` plane, semi-axes a (x) and b (y).
modeling::Points ellipse_ring(double a, double b, int n, double z = 0);

/// #n by 3 points on the side of a vertical cylinder (radius r, height h),
/// with Gaussian noise of sd `noise` (mm) along the normal.
modeling::Points cylinder_cloud(double r, double h, int n, double noise = 0,
                                unsigned seed = 1);

}  // namespace sartor::test

/// Skips the test when ../shared/data is absent; defines `data` (a path).
#define SARTOR_REQUIRE_SHARED_DATA(data)                              \
  const auto data##_opt = ::sartor::test::shared_data();               \
  if (!data##_opt) GTEST_SKIP() << "../shared/data is absent";          \
  const std::filesystem::path data = *data##_opt
