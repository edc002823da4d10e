#include "rehab/control/admittance.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/control/null_space.hpp"
#include "rehab/core/error.hpp"

namespace rehab::control {

AdmittanceParams AdmittanceParams::from_params(const core::ParamTree& p, int dofs) {
  const std::string a = "controller.admittance.";
  AdmittanceParams o;
  o.kp = p.non_negative(a + "kp_m_per_ns");
  o.ki = p.non_negative(a + "ki_m_per_ns2");
  o.integral_leak = p.non_negative(a + "integral_leak_per_s");
  o.kx = p.non_negative(a + "kx_per_s");
  o.posture_gain = p.non_negative(a + "posture_gain_per_s");
  o.posture = to_eigen<VecJ>(p.numbers(a + "posture_deg", dofs)) * (kPi / 180.0);
  o.force_filter_hz = p.positive(a + "force_filter_hz");
  o.force_filter_order = static_cast<int>(p.number(a + "force_filter_order"));
  o.debias_s = p.positive(a + "debias_s");
  o.max_speed = p.positive(a + "max_speed_mps");
  o.handle_mass = p.non_negative("sensing.force_torque.handle_mass_kg");
  return o;
}

AdmittanceController::AdmittanceController(const model::DeviceConfig& cfg, model::RobotModel& model,
                                           const AdmittanceParams& p)
    : model_(model), p_(p), actuators_(cfg) {
  if (cfg.command != model::CommandInterface::kJointVelocity || !cfg.force_torque.present ||
      cfg.task_axes.size() != 2 || cfg.dofs != 3)
    throw ConfigError(cfg.yaml_path, "actuation.command",
                      "the admittance controller needs a 3-joint planar arm with velocity drives "
                      "and a wrist F/T sensor");
  n_ = cfg.dofs;
  period_ = cfg.control_period_s;
  // The task plane's axes: x then z.
  axis_x_ = 0;
  axis_z_ = 1;
  // A margin below the supervisor's limit for the velocity loops' overshoot.
  qd_max_ = 0.8 * cfg.safety.max_joint_velocity;
  // The reference's change per tick, within 90 % of the supervisor's rate limit (the loop limits
  // itself; the supervisor is the last line).
  qd_step_ = 0.9 * period_ * cfg.safety.max_velocity_command_rate;
  force_filter_.design(p_.force_filter_order, p_.force_filter_hz, period_);
  debias_ticks_ = std::max(1L, std::lround(p_.debias_s / period_));
  for (auto& h : current_history_) h.setZero(n_);
  i0_.setZero(n_);
  JJt_.setZero(2, 2);
  v2_.setZero(2);
  N2_.setZero(n_, n_);
  J1_.setZero(1, n_);
  qd_.setZero(n_);
  effort_.setZero(n_);
  cmd_.mode = Command::Mode::kJointVelocity;
  cmd_.value.setZero(n_);
  last_velocity_.setZero(n_);
}

void AdmittanceController::reset() {
  actuators_.reset_rate_limit();
  bias_.setZero();
  bias_sum_.setZero();
  bias_count_ = 0;
  debiased_ = false;
  fx_ = fz_ = fz_filtered_ = 0.0;
  integral_ = 0.0;
  zd_ref_ = 0.0;
  force_filter_.reset(0.0);
  perturb_pending_ = false;
  perturb_ticks_left_ = 0;
  current_count_ = 0;
  for (auto& h : current_history_) h.setZero();
  effort_.setZero();
  cmd_.mode = Command::Mode::kJointVelocity;
  cmd_.value.setZero();
  last_velocity_.setZero();
}

void AdmittanceController::perturb(double force_z_n, double duration_s) {
  if (!std::isfinite(force_z_n) || !(duration_s > 0.0)) return;
  perturb_pending_ = true;
  perturb_force_ = force_z_n;
  perturb_ticks_ = std::max(1, static_cast<int>(std::lround(duration_s / period_)));
}

Eigen::Vector3d AdmittanceController::interaction_force(const Eigen::Vector3d& reading) const {
  const Eigen::Matrix3d& R = model_.ee_rotation();
  Eigen::Vector3d f = R * (reading - bias_);
  f[2] += p_.handle_mass * g_;  // the handle's weight pulled the sensor down by m_h g
  return f;
}

const Command& AdmittanceController::update(const RobotState& s, const Reference& r) {
  model_.update_kinematics(s.q);
  const Measurements& meas = *s.meas;

  // The drives' recent currents (the torque a perturbation starts from).
  if (meas.has_current) {
    current_history_[current_count_ % kCurrentHistory] = meas.current;
    ++current_count_;
  }

  // Debias at rest: nobody holds the handle; the arm holds still (zero velocity).
  if (!debiased_) {
    const Eigen::Matrix3d& R = model_.ee_rotation();
    const Eigen::Vector3d weight_in_sensor =
        R.transpose() * Eigen::Vector3d(0, 0, -p_.handle_mass * g_);
    bias_sum_ += meas.wrench.force - weight_in_sensor;
    if (++bias_count_ >= debias_ticks_) {
      bias_ = bias_sum_ / static_cast<double>(bias_count_);
      debiased_ = true;
    }
    effort_.setZero();
    cmd_.mode = Command::Mode::kJointVelocity;
    cmd_.value.setZero();
    return cmd_;
  }

  const Eigen::Vector3d f = interaction_force(meas.wrench.force);
  fx_ = f[0];
  fz_ = f[2];
  fz_filtered_ = force_filter_.update(fz_);

  const MatTJ& J = model_.jacobian();
  // A perturbation: currents i0 + J^T f_p / (Kt N) for its ticks; the outer loops hold.
  if (perturb_pending_) {
    perturb_pending_ = false;
    perturb_ticks_left_ = perturb_ticks_;
    const int have = std::min(current_count_, kCurrentHistory);
    i0_.setZero();
    for (int k = 0; k < have; ++k) i0_ += current_history_[k];
    if (have > 0) i0_ /= static_cast<double>(have);
  }
  // Admittance along z: PI on the filtered vertical force (its integral leaking at a when a > 0),
  // |zd| <= max_speed. The integral runs on through a perturbation, whose ticks only hold the
  // PI's output back: held, it would resume 45 ms of Ki int(F) behind and push the handle for a
  // few hundred milliseconds after the pulse, the same way whatever the pulse's sign, into the
  // data the estimation takes as unperturbed (docs/BALL_BOUNCING.md).
  const double prop = p_.kp * fz_filtered_;
  const double next = integral_ + (p_.ki * fz_filtered_ - p_.integral_leak * integral_) * period_;
  if (std::abs(prop + next) <= p_.max_speed || std::abs(next) < std::abs(integral_))
    integral_ = next;

  if (perturb_ticks_left_ > 0) {
    --perturb_ticks_left_;
    // tau = tau_0 + J^T f_p, tau_0 from the drives' last currents (datasheet Kt N), sent as
    // currents (the ActuatorMap keeps them within the drives' and the supervisor's limits).
    effort_ = model_.config().effort_from_current(i0_);
    for (int j = 0; j < n_; ++j) effort_[j] += J(axis_z_, j) * perturb_force_;
    actuators_.to_command(effort_, cmd_);
    return cmd_;
  }
  effort_.setZero();
  actuators_.rate_limit_from_none();  // a velocity reference this tick, not a current
  zd_ref_ = std::clamp(prop + integral_, -p_.max_speed, p_.max_speed);
  const double xd_ref = p_.kx * (r.x[axis_x_] - model_.ee_position()[axis_x_]);

  // Joint velocities: the minimum-norm solution for [xd, zd] (the handle's angle is left free)
  // plus the posture task in the z-task's null space.
  for (int c = 0; c < n_; ++c) J1_(0, c) = J(axis_z_, c);
  v2_ << xd_ref, zd_ref_;
  JJt_.noalias() = J * J.transpose();
  qd_.noalias() = J.transpose() * JJt_.ldlt().solve(v2_);
  null_space_projector(J1_, N2_);
  qd_.noalias() += N2_ * (p_.posture_gain * (p_.posture - s.q));

  // Within the joint-velocity limits, scaled together so that the direction is kept.
  double scale = 1.0;
  for (int j = 0; j < n_; ++j)
    if (std::abs(qd_[j]) > qd_max_[j]) scale = std::min(scale, qd_max_[j] / std::abs(qd_[j]));
  if (!std::isfinite(scale)) scale = 0.0;
  // Slewed from the last reference, the change scaled as a whole so that its direction is kept:
  // the first reference after the debias (the x and posture tasks' initial errors) and after a
  // perturbation (the loop resumes from the reference it left) ramps in.
  qd_ *= scale;
  double slew = 1.0;
  for (int j = 0; j < n_; ++j) {
    const double step = std::abs(qd_[j] - last_velocity_[j]);
    if (step > qd_step_[j]) slew = std::min(slew, qd_step_[j] / step);
  }
  if (!std::isfinite(slew)) slew = 0.0;
  cmd_.mode = Command::Mode::kJointVelocity;
  cmd_.value = last_velocity_ + slew * (qd_ - last_velocity_);
  last_velocity_ = cmd_.value;
  return cmd_;
}

}  // namespace rehab::control
