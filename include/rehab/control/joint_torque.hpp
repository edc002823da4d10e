// Joint torque control of an elastic-joint exoskeleton with joint torque sensors (Rehab-Exos
// sec. III-B, IV): the three joint-torque feedback controllers JTFC1-3, the dynamics and gravity
// compensation, and an outer impedance loop for haptic rendering (eq. 29).
//
// Signs. The torque sensor reads r = k_t (theta_m - q), the spring's torque on the link; the
// paper's tau_s = k_t (q - theta_m) = -r (eq. 11) acts on the motor. The controller works in the
// paper's convention, "net of gravity" (sec. IV-B: readings and commands net of u_g):
//   tau = tau_s + G^(q^) = G^(q^) - r_bar,    u = tau_m - G^(q^)   (eq. 21-22)
// with r_bar the reading after the crosstalk compensation (sec. II-B) and q^ = theta_m - r_bar /
// k_t the link position the spring's deflection implies. At rest tau is the torque the person
// applies to the link (link: M q'' + C q' + G = r + tau_h), so the desired tau^D is the person's
// desired torque minus the link dynamics the controller compensates (eq. 18, scaled by alpha):
//   tau^D = J^T h^D - alpha (M^(q^) q''^ + C^(q^, q'^) q'^),   q''^ = the motor acceleration
//   observer's (eq. 13, 15-17), q'^ its velocity; h^D the force the person should feel (0 for
//   transparency, the virtual wall's for haptic rendering). The alpha term is JTFC1's (its full
//   model, Fig. 9); JTFC2 and JTFC3 run without it, as the paper's benchmarks.
// Per joint a six-state Kalman filter (estimation/kalman.hpp, eq. 19-20) estimates tau, tau',
// theta_m', the link-side load tau_l and the motor disturbance tau_d from (u, tau, theta_m). With
// e = tau^ - tau^D, 1/I_i = 1/M_bar + 1/I_m (M_bar: the link inertia at the reference pose):
//   JTFC1 (eq. 23): u = -(I_m/I_i) tau^D + (I_m/k_t)(K_d e' + K_p e) + (I_m/M_bar) tau_l^
//                       + b_m theta_m'^ - tau_d^
//   JTFC2 (eq. 27): u = -(I_m/I_i) tau^D + (I_m/k_t)(K_d e' + K_p e)
//   JTFC3 (eq. 28): u = -(I_m/I_theta) tau^D - (1 - I_m/I_theta)(tau^ + (c_t/k_t) tau'^)
// The error dynamics of JTFC1 (eq. 25) e'' + (c_t/I_i + K_d) e' + (k_t/I_i + K_p) e = 0 are set to
// the minimum-ITAE second-order form s^2 + 1.4 w_c s + w_c^2 (Graham and Lathrop 1953):
//   K_p = w_c^2 - k_t/I_i,  K_d = 1.4 w_c - c_t/I_i,  w_c = bandwidth_ratio x sqrt(k_t / I_i);
// JTFC2 uses the same gains (its error dynamics have the same homogeneous part, eq. 27). JTFC3
// has one degree of freedom: its error dynamics e'' + c_t a e' + k_t a e, a = 1/I_theta +
// 1/M_bar, have an ITAE that falls monotonically as a grows (w = sqrt(k_t a) and zeta =
// c_t sqrt(a) / (2 sqrt(k_t)) both grow), so the minimum under the same bandwidth w_c is at
// k_t a = w_c^2: I_theta = 1 / (w_c^2 / k_t - 1/M_bar). A joint may instead be held in position
// by a motor-side PD: J3 (the tendon joint), which the paper runs with "the same PD feedback
// control in all the experiments" (sec. V-A2), read here as a position hold of the humeral
// rotation. It is also what makes a handle-only contact well posed: with J3 free the arm's
// swivel about the shoulder-hand line is a null-space motion no hand force can hold, and under
// a 3 % gravity-model error it drifts to a joint limit within a second.
// Every command goes through ActuatorMap (the drive's limits); update() is real-time safe.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "rehab/control/controller.hpp"
#include "rehab/core/params.hpp"
#include "rehab/estimation/kalman.hpp"
#include "rehab/identification/crosstalk_network.hpp"
#include "rehab/model/robot_model.hpp"

namespace rehab::control {

enum class TorqueLaw { kJtfc1, kJtfc2, kJtfc3 };
/// "jtfc1", "jtfc2", "jtfc3"; throws ConfigError(option) otherwise.
TorqueLaw torque_law_from_name(const std::string& name, const std::string& option);
const char* torque_law_name(TorqueLaw law);

/// The force the person should feel at the end-effector, from the estimated handle position and
/// velocity (task coordinates): h^D, the force the person applies on the handle at equilibrium.
class TaskForceLaw {
 public:
  virtual ~TaskForceLaw() = default;
  /// Real-time safe.
  virtual void desired_force(const VecT& x, const VecT& xd, VecT& h) = 0;
};

/// Rehab-Exos eq. (29): a plane through `point` with unit normal `normal` pointing into the
/// wall; penetration p = (x - point) . normal; h^D = (K p + D p') normal while p >= 0, zero
/// outside (the person pushes against the wall's stiffness K and damping D).
class VirtualWall final : public TaskForceLaw {
 public:
  VirtualWall(const VecT& point, const VecT& normal, double stiffness, double damping);
  void desired_force(const VecT& x, const VecT& xd, VecT& h) override;
  const VecT& normal() const { return n_; }
  const VecT& point() const { return p0_; }
  double stiffness() const { return k_; }
  double damping() const { return d_; }

 private:
  VecT p0_, n_;
  double k_, d_;
};

struct JointTorqueOptions {
  TorqueLaw law = TorqueLaw::kJtfc1;
  double alpha = 0.0;            ///< dynamics compensation scale, eq. (18) [0, 1]
  double bandwidth_ratio = 2.0;  ///< w_c / sqrt(k_t / I_i)
  VecJ reference_pose;           ///< where M_bar = diag M^(q) is taken [rad]
  /// Joints held in position instead (kp > 0): tau_m = G^ + kp (q_ref - theta_m) - kd theta_m'^,
  /// q_ref the joint-space reference (else reference_pose) [N m/rad], [N m s/rad].
  VecJ hold_kp, hold_kd;
  /// Bumpless start [s]: over this long after reset() the motor torque blends from the torque
  /// the joints measured at the first update (what the drives were holding) to the control law,
  /// linearly, so the first commands start from the measured state (the safety supervisor's
  /// rate check, safety.max_effort_rate) instead of stepping onto the law's correction of the
  /// model-sensor mismatch.
  double bumpless_start_s = 0.02;

  // Kalman filter (eq. 19-20) noise model.
  double link_torque_psd = 0.0;  ///< V_l [(N m)^2/s]
  double disturbance_psd = 0.0;  ///< V_d [(N m)^2/s]
  VecJ torque_variance;          ///< W_tau per joint [(N m)^2]
  VecJ encoder_variance;         ///< W_theta per joint [rad^2]
  // Acceleration observer (eq. 13, 15-17).
  double jerk_psd = 0.0;              ///< [rad^2/s^5]
  double model_accel_variance = 0.0;  ///< [(rad/s^2)^2]
  /// Reads controller.jtfc.* (law and alpha from the arguments).
  static JointTorqueOptions from_params(const core::ParamTree& p, int n, TorqueLaw law,
                                        double alpha);
};

/// Joint j's elastic-joint Kalman filter (eq. 19-20) as the controller sets it up: k_t, c_t,
/// I_m and b_m from `cfg`, the link inertia `link_inertia` [kg m^2] (M(q)_jj at the reference
/// pose), the noise densities and variances from `o`, the control period.
estimation::ElasticJointParams elastic_joint_params(const model::DeviceConfig& cfg,
                                                    const JointTorqueOptions& o, int j,
                                                    double link_inertia);
/// Joint j's motor-acceleration observer (eq. 13) as the controller sets it up.
estimation::MotorAccelerationParams motor_acceleration_params(const model::DeviceConfig& cfg,
                                                              const JointTorqueOptions& o, int j);

class JointTorqueController final : public Controller {
 public:
  /// `model` (the controller's RobotModel) must outlive this. Design time: builds the filters
  /// and gains (may throw). `cfg` gives k_t, c_t (actuation.elastic), I_m (reflected rotor
  /// inertia), and the catalogue motor friction b_m, tau_A (model.friction).
  JointTorqueController(const model::DeviceConfig& cfg, model::RobotModel& model,
                        const JointTorqueOptions& o);
  /// Crosstalk networks per joint (sec. II-B), inputs (q1..q4, G_j^); joints without one are
  /// read raw. Not real-time.
  void set_crosstalk(std::vector<std::optional<identification::CrosstalkNetwork>> nets);
  /// An outer impedance loop (haptic rendering); null: transparency (h^D = 0). Borrowed.
  void set_task_force(TaskForceLaw* law) { task_ = law; }

  void reset() override;
  const Command& update(const RobotState& s, const Reference& r) override;
  const VecJ& effort() const override { return tau_m_; }

  // Diagnostics of the last tick (evaluation, plots).
  const VecJ& torque_estimate() const { return tau_hat_; }   ///< tau^ (net of gravity) [N m]
  const VecJ& torque_desired() const { return tau_des_; }    ///< tau^D [N m]
  const VecJ& torque_measured() const { return tau_meas_; }  ///< tau from the reading [N m]
  const VecJ& link_position() const { return q_link_; }      ///< q^ [rad]
  const VecJ& dynamics_torque() const { return tau_dyn_; }   ///< M^ q''^ + C^ q'^ [N m]
  const VecJ& acceleration() const { return qdd_; }          ///< q''^ [rad/s^2]
  const VecT& desired_force() const { return h_des_; }       ///< h^D [N]
  const VecT& handle_position() const { return x_; }         ///< x(q^) [m]
  double kp(int j) const { return kp_[j]; }
  double kd(int j) const { return kd_[j]; }
  double desired_inertia(int j) const { return i_theta_[j]; }
  double link_inertia(int j) const { return m_bar_[j]; }
  /// Joints whose last command the drive's limits cut (effort or slew, ActuatorMap): the law
  /// asked for more than the actuator gives, and the loop ran open there.
  int saturated_joints() const { return saturated_; }

 private:
  const model::DeviceConfig& cfg_;
  model::RobotModel& model_;
  JointTorqueOptions o_;
  ActuatorMap map_;
  int n_;
  std::vector<estimation::ElasticJointKalman> kalman_;
  std::vector<estimation::MotorAccelerationObserver> accel_;
  std::vector<std::optional<identification::CrosstalkNetwork>> crosstalk_;
  TaskForceLaw* task_ = nullptr;
  VecJ k_, c_, im_, m_bar_, ii_, kp_, kd_, i_theta_, bm_;
  VecJ tau_m_, tau_applied_, u_prev_, gravity_prev_, tau_hat_, tau_des_, tau_meas_, q_link_,
      tau_dyn_, qdd_, qd_hat_, reading_;
  VecT h_des_, x_, xd_;
  bool started_ = false;
  int saturated_ = 0;
  double t_start_ = 0.0;  ///< time of the first update after reset() [s]
  VecJ tau_start_;        ///< the joints' measured torque then [N m]
  Command cmd_;
};

}  // namespace rehab::control
