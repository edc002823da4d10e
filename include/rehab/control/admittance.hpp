// Cartesian admittance control of a planar 3R arm in the vertical plane with drives that take
// joint velocities (Fortineau 2020 sec. III-B, Fig. 3; the youBot of the ball-bouncing rig).
//
// Force processing (sec. IV-A): the wrist F/T reading r (sensor frame) is debiased, rotated to the
// base frame with the site's orientation R(q) from forward kinematics, and the handle's weight is
// removed:
//   f_e = R (r - b) + m_h g e_z,    b = mean(r at rest) - R^T (-m_h g e_z)    [N]
// (b measured over controller.admittance.debias_s with nobody holding the handle), then low-passed
// by a Butterworth filter (4th order at 30 Hz); only the vertical component f_z is used.
//
// Loops (Fig. 3), every control tick:
//   zd_d = C_z(s) f_z,  C_z = Kp + Ki / (s + a)           (admittance along z)   [m/s]
//   xd_d = Kx (x0 - x)                                    (holds x at x0)         [m/s]
//   qd_d = J+ [xd_d, zd_d]^T + N2 K2 (q0 - q)             (eq. 5)                 [rad/s]
// J the 2 x 3 Jacobian of the handle's (x, z) and J+ = J^T (J J^T)^-1 its minimum-norm inverse;
// N2 = I - J1+ J1 with J1 the z-row of J (eq. 6, control/null_space.hpp): the posture task
// cannot move z (its x part is taken back by the Kx loop). Fig. 3 inverts the 3 x 3 Jacobian of
// (x, z, theta) with theta' = 0; on the youBot's short links holding the handle's angle as well
// needs 3-5 x the joint speed for the same vertical speed (0.57 rad/s on joint 3 per 0.1 m/s at
// our posture, against the 1.57 rad/s limit), so the angle is left to the posture task. The
// velocity references go to the drives' inner velocity loops; they are kept within the
// supervisor's joint-velocity limit (x 0.8), their change per tick within 90 % of
// safety.max_velocity_command_rate (so the first reference after the debias and after a
// perturbation ramps in), and |zd_d| within max_speed_mps, by the controller itself (the
// integral stops where the output saturates).
//
// a = 0 is the paper's PI (a damper 1/Kp in series with a mass 1/Ki); a > 0 (ours, off by default)
// puts a virtual damper a/Ki in parallel with that mass, which damps the hand's spring against
// it (docs/BALL_BOUNCING.md, "Why the soft arm loses the game").
//
// Perturbation (sec. III-C1): perturb(f, T) bypasses the velocity loops for T (< 50 ms): the drives
// get currents i = i0 + (J^T f_p) / (Kt N), i0 the current the drive was giving just before (the
// mean measured current over the last 5 ticks: the "last torque input tau_0"), f_p = (0, f) in
// (x, z). The outer loops' output is held meanwhile (their response time exceeds 50 ms); the
// admittance's integral runs on, so that the loop resumes where the force has brought it.
//
// Before the debias is complete the controller commands zero velocity (the arm holds still).
// Real-time safe: update() allocates nothing and does not throw.
#pragma once

#include "rehab/control/controller.hpp"
#include "rehab/core/params.hpp"
#include "rehab/estimation/butterworth.hpp"
#include "rehab/model/robot_model.hpp"

namespace rehab::control {

struct AdmittanceParams {
  double kp = 0.0;             ///< Kp [(m/s)/N]
  double ki = 0.0;             ///< Ki [(m/s)/(N s)]
  double integral_leak = 0.0;  ///< a [1/s]: C_z = Kp + Ki / (s + a); 0 is the paper's PI
  double kx = 0.0;             ///< Kx [1/s]
  double posture_gain = 0.0;   ///< K2 [1/s]
  VecJ posture;                ///< q0 [rad]
  double force_filter_hz = 30.0;
  int force_filter_order = 4;
  double debias_s = 0.5;     ///< [s]
  double max_speed = 0.6;    ///< [m/s]
  double handle_mass = 0.0;  ///< the handle beyond the sensor, as stated [kg]
  /// Reads controller.admittance.* and sensing.force_torque.handle_mass_kg.
  static AdmittanceParams from_params(const core::ParamTree& p, int dofs);
};

class AdmittanceController final : public Controller {
 public:
  /// `model` is the controller's model (kinematics only are used). Throws ConfigError if the
  /// device has no F/T sensor, no velocity drives, or not two task axes.
  AdmittanceController(const model::DeviceConfig& cfg, model::RobotModel& model,
                       const AdmittanceParams& p);

  void reset() override;
  /// r.x[0] is x0 (the horizontal set point); the rest of the reference is not used.
  const Command& update(const RobotState& s, const Reference& r) override;
  /// The joint effort asked of the drives during a perturbation (zero otherwise) [N m].
  const VecJ& effort() const override { return effort_; }

  /// Starts a vertical force perturbation f [N] lasting `duration` [s] at the next update.
  void perturb(double force_z_n, double duration_s);
  bool perturbing() const { return perturb_ticks_left_ > 0 || perturb_pending_; }
  bool debiased() const { return debiased_; }
  /// The sensor bias measured at rest (sensor frame) [N].
  const Eigen::Vector3d& bias() const { return bias_; }
  /// Interaction force of the last update, base frame, debiased, handle weight removed:
  /// unfiltered (x, z) and the filtered vertical component the loop uses [N].
  double force_x() const { return fx_; }
  double force_z() const { return fz_; }
  double force_z_filtered() const { return fz_filtered_; }
  /// The admittance's vertical velocity reference of the last update [m/s].
  double z_velocity_reference() const { return zd_ref_; }
  const AdmittanceParams& params() const { return p_; }
  void set_gains(double kp, double ki) {
    p_.kp = kp;
    p_.ki = ki;
  }

 private:
  /// f_e in the base frame from the raw reading (bias removed, handle weight added back).
  Eigen::Vector3d interaction_force(const Eigen::Vector3d& reading) const;

  model::RobotModel& model_;
  AdmittanceParams p_;
  ActuatorMap actuators_;
  int n_ = 0;
  int axis_x_ = 0, axis_z_ = 1;  ///< rows of the task Jacobian
  double period_ = 0.001;
  double g_ = kGravity;
  VecJ qd_max_;
  VecJ qd_step_;        ///< largest change of the reference per tick [rad/s]
  VecJ last_velocity_;  ///< the last velocity reference sent [rad/s]

  estimation::ButterworthLowPass force_filter_;
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_sum_ = Eigen::Vector3d::Zero();
  long bias_count_ = 0, debias_ticks_ = 0;
  bool debiased_ = false;
  double fx_ = 0.0, fz_ = 0.0, fz_filtered_ = 0.0;
  double integral_ = 0.0;  ///< Ki int(f_z) [m/s]
  double zd_ref_ = 0.0;

  // Perturbation state.
  bool perturb_pending_ = false;
  double perturb_force_ = 0.0;
  int perturb_ticks_ = 0, perturb_ticks_left_ = 0;
  static constexpr int kCurrentHistory = 5;
  VecJ current_history_[kCurrentHistory];
  int current_count_ = 0;
  VecJ i0_;

  MatJ N2_;
  MatTJ J1_;
  MatT JJt_;
  VecT v2_;
  VecJ qd_, effort_;
  Command cmd_;
};

}  // namespace rehab::control
