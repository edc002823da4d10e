// Shared helpers of the tests: the one tolerance helper and paths to test data.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "rehab/core/types.hpp"

namespace rehab::test {

/// |a - b| <= abs_tol + rel_tol * |b|.
inline ::testing::AssertionResult near(double a, double b, double abs_tol, double rel_tol = 0.0) {
  const double err = std::abs(a - b);
  if (err <= abs_tol + rel_tol * std::abs(b)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs " << b << " (error " << err << ")";
}

template <typename A, typename B>
::testing::AssertionResult all_near(const A& a, const B& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << "size mismatch";
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "max error " << err << "\n" << a << "\nvs\n" << b;
}

inline std::string data_path(const std::string& rel) {
  return std::string(REHAB_TEST_DATA_DIR) + "/" + rel;
}

/// Runs the CLI with `args` split on white space (no shell); returns the exit code (-1 if it
/// was killed), fills stdout and stderr.
int run_cli(const std::string& args, std::string* out = nullptr, std::string* err = nullptr);
/// The same with an explicit argument vector (arguments may hold spaces); the CLI path is added.
int run_cli(const std::vector<std::string>& argv, std::string* out = nullptr,
            std::string* err = nullptr);

}  // namespace rehab::test
