// Reusable test helpers (COLMAP's rigid3_matchers.h style): pose comparisons
// with separate rotation and translation tolerances; NaN always fails.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim::testing {

// Rotation angle between the two poses <= max_angle_rad and
// |t_a - t_b| <= max_translation (absolute, same units as t).
inline ::testing::AssertionResult PosesNear(const Rigid3& a, const Rigid3& b, double max_angle_rad,
                                            double max_translation) {
  if (!a.IsFinite() || !b.IsFinite()) {
    return ::testing::AssertionFailure() << "non-finite pose: " << a.ToString() << " vs " << b.ToString();
  }
  const double angle = RotationAngle(a.rotation, b.rotation);
  const double dt = (a.translation - b.translation).norm();
  if (!(angle <= max_angle_rad) || !(dt <= max_translation)) {
    return ::testing::AssertionFailure()
           << a.ToString() << " vs " << b.ToString() << ": rotation differs by " << angle << " rad (max "
           << max_angle_rad << "), translation by " << dt << " (max " << max_translation << ")";
  }
  return ::testing::AssertionSuccess();
}

template <typename A, typename B>
::testing::AssertionResult VecNear(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b, double tol) {
  if (!a.allFinite() || !b.allFinite()) {
    return ::testing::AssertionFailure()
           << "non-finite: [" << a.transpose() << "] vs [" << b.transpose() << "]";
  }
  const double d = (a - b).template lpNorm<Eigen::Infinity>();
  if (!(d <= tol)) {
    return ::testing::AssertionFailure()
           << "[" << a.transpose() << "] vs [" << b.transpose() << "]: max abs diff " << d << " > " << tol;
  }
  return ::testing::AssertionSuccess();
}

// A fresh, empty temporary folder for one test (removed at the start of the
// next run of the same test, so failures can be inspected).
inline std::filesystem::path TestTempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  // The process id keeps concurrent runs of the same test (ctest -j, several
  // build folders) apart.
  std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "cpsim_tests" /
      (std::string(info->test_suite_name()) + "." + info->name() + "." + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace cpsim::testing
