// Task-space interaction controllers of a planar device (Zollo 2011, sec. 5):
//  - ComplianceController: PD plus gravity compensation,
//      tau = J^T (K_P x~ + K_D x~') + g(q) [+ friction compensation]
//  - ImpedanceController: inverse dynamics impedance control with force feedback h, eq. (18)-(20),
//      y   = J^-1 M_d^-1 (M_d x_d'' + K_D x~' + K_P x~ - M_d J' q' - h)          (20)
//      tau = B(q) y + c(q, q') + F_v q' + f_s(q') + J^T h                         (18)
//    so that, with a good model, M_d x~'' + K_D x~' + K_P x~ = h (21). Zollo's h is the force the
//    end-effector exerts on the environment, i.e. minus the ForceSource's force on the handle.
//    M_d = 0 in the parameters means M_d = Lambda(q), the device's own apparent mass (no inertia
//    shaping); then tau = J^T (K_P x~ + K_D x~') + inverse-dynamics feed-forward.
// Both use only the controller model, the estimated state and the nominal friction they are given.
#pragma once

#include <memory>

#include "rehab/control/controller.hpp"
#include "rehab/control/friction_compensation.hpp"
#include "rehab/core/params.hpp"
#include "rehab/model/robot_model.hpp"

namespace rehab::control {

/// Gains and switches common to the task-space controllers (from the `controller` block).
struct TaskGains {
  VecT kp;                  ///< [N/m]
  VecT kd;                  ///< [N s/m]
  double desired_mass = 0;  ///< M_d [kg]; 0: Lambda(q)
  bool friction_compensation = true;
  double friction_sign_band = 0.002;       ///< ramp of ssign on the reference [m/s] or [rad/s]
  double friction_deadband = 0.005;        ///< dead band on the velocity estimate [m/s] or [rad/s]
  FrictionAdaptation friction_adaptation;  ///< online adaptation of the levels (off by default)
  FrictionVelocity friction_velocity = FrictionVelocity::kReference;

  /// Reads controller.kp, .kd, .desired_mass_kg, .friction_compensation, .friction_sign_band_mps,
  /// .friction_velocity_deadband_mps, .friction_velocity, .friction_adaptation(_gains).
  static TaskGains from_params(const core::ParamTree& p, int task_dims);
};

class ImpedanceController final : public Controller {
 public:
  /// `model` and `force` must outlive the controller.
  ImpedanceController(model::RobotModel& model, const TaskGains& gains,
                      const model::FrictionModel& friction, ForceSource& force);
  void reset() override;
  const Command& update(const RobotState& s, const Reference& r) override;
  /// New K_P [N/m] and K_D [N s/m] (task_dims each) from the next update on: the therapist
  /// console's stiffness and damping, set between exercises. Real-time safe.
  void set_stiffness_damping(const VecT& kp, const VecT& kd) {
    g_.kp = kp;
    g_.kd = kd;
  }
  const VecJ& effort() const override { return tau_; }
  const VecT* interaction_force_estimate() const override {
    return force_.senses() ? &f_in_ : nullptr;
  }
  /// Zollo's h of the last update: force the end-effector exerts on the environment [N].
  const VecT& last_h() const { return h_; }
  /// The friction levels in use (adapted if controller.friction_adaptation is on).
  const model::FrictionModel& friction_levels() const { return friction_.model(); }

 private:
  model::RobotModel& model_;
  TaskGains g_;
  FrictionCompensation friction_;
  ForceSource& force_;
  ActuatorMap map_;
  Command cmd_;
  VecJ tau_, y_, qd_ref_, pd_joint_;
  VecT e_, ed_, a_, h_, f_in_, pd_;
  MatT Md_;
};

class ComplianceController final : public Controller {
 public:
  ComplianceController(model::RobotModel& model, const TaskGains& gains,
                       const model::FrictionModel& friction);
  void reset() override;
  const Command& update(const RobotState& s, const Reference& r) override;
  /// As ImpedanceController::set_stiffness_damping. Real-time safe.
  void set_stiffness_damping(const VecT& kp, const VecT& kd) {
    g_.kp = kp;
    g_.kd = kd;
  }
  const VecJ& effort() const override { return tau_; }

 private:
  model::RobotModel& model_;
  TaskGains g_;
  FrictionCompensation friction_;
  ActuatorMap map_;
  Command cmd_;
  VecJ tau_, qd_ref_;
  VecT e_, ed_;
};

}  // namespace rehab::control
