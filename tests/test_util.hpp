// Shared helpers of the tests: the one tolerance helper, paths to test data, running the CLI.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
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
/// Runs `args --json`, expects exit 0 (a test failure naming the command and its stderr
/// otherwise) and returns the parsed object; an empty object if it failed.
nlohmann::json cli_json(const std::string& args);

/// A fresh folder under the temp dir (mkdtemp, `prefix`XXXXXX), removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix) {
    std::string t = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
    EXPECT_NE(::mkdtemp(t.data()), nullptr);
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path / name).string(); }
};

}  // namespace rehab::test
