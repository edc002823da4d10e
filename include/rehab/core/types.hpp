// Fixed-capacity Eigen types shared by every module. Sizes are set at reset(); the storage is
// inline (no heap), so vectors and matrices of these types can be used in the real-time tick.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>
#include <vector>

namespace rehab {

/// Largest number of joints (and task-space coordinates) a device may have.
inline constexpr int kMaxJoints = 8;
inline constexpr int kMaxTask = 3;

/// Joint-space vector (n x 1), n <= kMaxJoints, inline storage.
using VecJ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
/// Task-space vector (m x 1), m <= kMaxTask.
using VecT = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxTask, 1>;
/// Joint-space matrix (n x n).
using MatJ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
/// Task-space matrix (m x m).
using MatT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxTask, kMaxTask>;
/// Task Jacobian (m x n).
using MatTJ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxTask, kMaxJoints>;
/// Transposed task Jacobian (n x m).
using MatJT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxTask>;

/// Copies a list of numbers (e.g. from ParamTree::numbers) into a fixed-capacity vector.
template <typename Vec>
Vec to_eigen(const std::vector<double>& v) {
  Vec out(static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) out[static_cast<Eigen::Index>(i)] = v[i];
  return out;
}

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kGravity = 9.81;  // [m/s^2]

}  // namespace rehab
