// RobotModel: the controller's model of a device over MuJoCo. Built from the device file with the
// controller's parameters (model.mass_scale), never from the plant's truth. update(q, qd) fills,
// without allocating, the end-effector position in the task plane, the task Jacobian J, the term
// Jdot*qdot, the joint-space inertia M(q), the bias c(q, qd) + g(q) and the gravity g(q).
// Used by controllers, estimators and the ellipse analysis.
#pragma once

#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/mujoco_util.hpp"

namespace rehab::model {

class RobotModel {
 public:
  /// Controller model: the device's MJCF with `mass_scale` applied to its inertias.
  RobotModel(const DeviceConfig& cfg, double mass_scale);
  /// The controller's model as the device file states it (cfg.model_mass_scale).
  explicit RobotModel(const DeviceConfig& cfg) : RobotModel(cfg, cfg.model_mass_scale) {}

  int dofs() const { return n_; }
  int task_dims() const { return m_task_; }
  const DeviceConfig& config() const { return cfg_; }

  /// Evaluates every term at (q, qd). Real-time safe.
  void update(const VecJ& q, const VecJ& qd);

  /// The kinematic terms only (position, J, orientation, angular Jacobian) at q: cheaper than
  /// update() when the dynamics terms are not needed. Real-time safe.
  void update_kinematics(const VecJ& q);
  /// World-from-site rotation of the `ee` site (the axes of a sensor mounted there).
  const Eigen::Matrix3d& ee_rotation() const { return R_; }
  /// (3 x n) angular-velocity Jacobian of the `ee` site, world axes [rad/s per joint unit].
  const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints>& angular_jacobian() const {
    return Jr_;
  }
  const VecT& ee_position() const { return x_; }      ///< (m x 1) [m], task-plane coordinates
  const MatTJ& jacobian() const { return J_; }        ///< (m x n) translational Jacobian
  const VecT& jdot_qdot() const { return jdot_qd_; }  ///< (m x 1) [m/s^2]
  const MatJ& mass_matrix() const { return M_; }      ///< (n x n) M(q) incl. armature
  const VecJ& bias() const { return bias_; }          ///< (n x 1) c(q, qd) + g(q)
  const VecJ& gravity() const { return g_; }          ///< (n x 1) g(q)
  /// The compiled MuJoCo model (KdlChain builds the same chain from it).
  const mjModel& mujoco_model() const { return *m_; }
  int ee_site() const { return site_; }

 private:
  void kinematics(const VecJ& q);
  void site_jacobian(MatTJ& J);
  void orientation();

  DeviceConfig cfg_;
  MjModelPtr m_;
  MjDataPtr d_;
  int n_ = 0;
  int m_task_ = 0;
  int site_ = -1;
  double jacp_[3 * kMaxJoints] = {};  // MuJoCo row-major 3 x nv
  double jacr_[3 * kMaxJoints] = {};  // MuJoCo row-major 3 x nv (rotation)
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints> Jr_;
  double fullM_[kMaxJoints * kMaxJoints] = {};  // MuJoCo row-major nv x nv
  VecT x_;
  MatTJ J_, Jp_, Jm_;
  VecT jdot_qd_;
  MatJ M_;
  VecJ bias_, g_, q_shift_;
};

}  // namespace rehab::model
