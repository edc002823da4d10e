#include "rehab/control/joint_torque.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::control {

TorqueLaw torque_law_from_name(const std::string& name, const std::string& option) {
  if (name == "jtfc1") return TorqueLaw::kJtfc1;
  if (name == "jtfc2") return TorqueLaw::kJtfc2;
  if (name == "jtfc3") return TorqueLaw::kJtfc3;
  throw ConfigError("", option, "expected jtfc1, jtfc2 or jtfc3 (got '" + name + "')");
}

const char* torque_law_name(TorqueLaw law) {
  switch (law) {
    case TorqueLaw::kJtfc1:
      return "jtfc1";
    case TorqueLaw::kJtfc2:
      return "jtfc2";
    case TorqueLaw::kJtfc3:
      return "jtfc3";
  }
  return "?";
}

VirtualWall::VirtualWall(const VecT& point, const VecT& normal, double stiffness, double damping)
    : p0_(point), n_(normal.normalized()), k_(stiffness), d_(damping) {}

void VirtualWall::desired_force(const VecT& x, const VecT& xd, VecT& h) {
  // Rehab-Exos eq. (29): zero outside the wall, K p + D p' inside.
  const double p = (x - p0_).dot(n_);
  h.setZero(x.size());
  if (p >= 0.0) h = (k_ * p + d_ * xd.dot(n_)) * n_;
}

JointTorqueOptions JointTorqueOptions::from_params(const core::ParamTree& p, int n, TorqueLaw law,
                                                   double alpha) {
  JointTorqueOptions o;
  o.law = law;
  o.alpha = alpha;
  const std::string b = "controller.jtfc.";
  o.bandwidth_ratio = p.positive(b + "bandwidth_ratio");
  const auto pose = p.numbers(b + "reference_pose_deg", n);
  o.reference_pose.resize(n);
  for (int j = 0; j < n; ++j) o.reference_pose[j] = pose[j] * kPi / 180.0;
  o.link_torque_psd = p.positive(b + "kalman.link_torque_psd");
  o.disturbance_psd = p.positive(b + "kalman.disturbance_psd");
  o.torque_variance = to_eigen<VecJ>(p.numbers(b + "kalman.torque_variance", n));
  o.encoder_variance = to_eigen<VecJ>(p.numbers(b + "kalman.encoder_variance", n));
  o.hold_kp = to_eigen<VecJ>(p.numbers(b + "hold_kp_nm_per_rad", n));
  o.hold_kd = to_eigen<VecJ>(p.numbers(b + "hold_kd_nms_per_rad", n));
  o.jerk_psd = p.positive(b + "acceleration.jerk_psd");
  o.model_accel_variance = p.positive(b + "acceleration.model_variance");
  return o;
}

estimation::ElasticJointParams elastic_joint_params(const model::DeviceConfig& cfg,
                                                    const JointTorqueOptions& o, int j,
                                                    double link_inertia) {
  estimation::ElasticJointParams p;
  p.k_t = cfg.elastic.stiffness[j];
  p.c_t = cfg.elastic.damping[j];
  p.I_m = cfg.reflected_inertia[j];
  p.I_l = link_inertia;
  p.b_m = cfg.model_friction.viscous[j];
  p.V_l = o.link_torque_psd;
  p.V_d = o.disturbance_psd;
  p.W_tau = o.torque_variance[j];
  p.W_theta = o.encoder_variance[j];
  p.dt = cfg.control_period_s;
  return p;
}

estimation::MotorAccelerationParams motor_acceleration_params(const model::DeviceConfig& cfg,
                                                              const JointTorqueOptions& o, int j) {
  estimation::MotorAccelerationParams p;
  p.J_m = cfg.reflected_inertia[j];
  p.c_m = cfg.model_friction.viscous[j];
  p.tau_A = cfg.model_friction.coulomb[j];
  p.jerk_psd = o.jerk_psd;
  p.encoder_variance = o.encoder_variance[j];
  p.model_accel_variance = o.model_accel_variance;
  p.dt = cfg.control_period_s;
  return p;
}

JointTorqueController::JointTorqueController(const model::DeviceConfig& cfg,
                                             model::RobotModel& model, const JointTorqueOptions& o)
    : cfg_(cfg), model_(model), o_(o), map_(cfg), n_(cfg.dofs) {
  if (!cfg.elastic.present)
    throw ConfigError(cfg.yaml_path, "actuation.elastic",
                      "joint torque control needs elastic joints");
  k_ = cfg.elastic.stiffness;
  c_ = cfg.elastic.damping;
  im_ = cfg.reflected_inertia;
  bm_ = cfg.model_friction.viscous;
  model_.update(o.reference_pose, VecJ::Zero(n_));
  m_bar_.resize(n_);
  ii_.resize(n_);
  kp_.resize(n_);
  kd_.resize(n_);
  i_theta_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    m_bar_[j] = model_.mass_matrix()(j, j);
    ii_[j] = 1.0 / (1.0 / m_bar_[j] + 1.0 / im_[j]);
    // Minimum-ITAE second-order error dynamics at w_c (header).
    const double wc = o.bandwidth_ratio * std::sqrt(k_[j] / ii_[j]);
    kp_[j] = wc * wc - k_[j] / ii_[j];
    kd_[j] = 1.4 * wc - c_[j] / ii_[j];
    i_theta_[j] = 1.0 / (wc * wc / k_[j] - 1.0 / m_bar_[j]);
    kalman_.emplace_back(elastic_joint_params(cfg, o, j, m_bar_[j]));
    accel_.emplace_back(motor_acceleration_params(cfg, o, j));
  }
  crosstalk_.resize(n_);
  reset();
}

void JointTorqueController::set_crosstalk(
    std::vector<std::optional<identification::CrosstalkNetwork>> nets) {
  nets.resize(n_);
  crosstalk_ = std::move(nets);
}

void JointTorqueController::reset() {
  const int m = static_cast<int>(cfg_.task_axes.size());
  for (VecJ* v : {&tau_m_, &tau_applied_, &u_prev_, &gravity_prev_, &tau_hat_, &tau_des_,
                  &tau_meas_, &q_link_, &tau_dyn_, &qdd_, &qd_hat_, &reading_, &tau_start_})
    v->setZero(n_);
  h_des_.setZero(m);
  x_.setZero(m);
  xd_.setZero(m);
  cmd_.mode = Command::Mode::kJointTorque;
  cmd_.value.setZero(n_);
  started_ = false;
}

const Command& JointTorqueController::update(const RobotState& s, const Reference& r) {
  const Measurements& m = *s.meas;
  // The readings, crosstalk compensated (sec. II-B): r_bar = r + delta^(q^, G^) with the last
  // tick's pose and gravity as the network's inputs.
  for (int j = 0; j < n_; ++j) {
    double reading = m.joint_torque[j];
    if (crosstalk_[j]) {
      double in[identification::CrosstalkNetwork::kMaxInputs] = {};
      for (int i = 0; i < n_ && i < 4; ++i) in[i] = started_ ? q_link_[i] : s.q[i];
      in[4] = gravity_prev_[j];
      reading += crosstalk_[j]->predict(in);
    }
    reading_[j] = reading;
    q_link_[j] = s.q[j] - reading / k_[j];  // the spring's deflection
  }
  model_.update(q_link_, started_ ? qd_hat_ : s.qd);
  const VecJ& g = model_.gravity();
  tau_meas_ = g - reading_;  // tau = tau_s + G^, net of gravity
  for (int j = 0; j < n_; ++j) {
    if (!started_) {
      kalman_[j].reset(tau_meas_[j], s.q[j]);
      accel_[j].reset(s.q[j]);
    } else {
      kalman_[j].update(u_prev_[j], tau_meas_[j], s.q[j]);
      // Eq. (13): the motor's net torque, tau_m + tau_s (header of estimation/kalman.hpp).
      accel_[j].update(tau_applied_[j], -reading_[j], s.q[j]);
    }
    tau_hat_[j] = kalman_[j].torque();
    qdd_[j] = accel_[j].acceleration();
    qd_hat_[j] = accel_[j].velocity();
  }
  // Eq. (18): the link dynamics the sensors carry, M^(q^) q''^ + C^ q'^ (bias minus gravity).
  tau_dyn_.noalias() = model_.mass_matrix() * qdd_;
  tau_dyn_ += model_.bias() - g;
  // The outer loop (eq. 29) on the handle's estimated position and velocity.
  const MatTJ& J = model_.jacobian();
  h_des_.setZero();
  if (task_) {
    x_ = model_.ee_position();
    xd_.noalias() = J * qd_hat_;
    task_->desired_force(x_, xd_, h_des_);
  }
  tau_des_.noalias() = J.transpose() * h_des_;
  // Eq. (18)'s compensation belongs to JTFC1's full model (Fig. 9); JTFC2 and JTFC3 are the
  // benchmarks without it (sec. IV-C, IV-D).
  if (o_.law == TorqueLaw::kJtfc1) tau_des_ -= o_.alpha * tau_dyn_;
  for (int j = 0; j < n_; ++j) {
    const auto& kf = kalman_[j];
    const double e = tau_hat_[j] - tau_des_[j];
    const double de = kf.torque_rate();  // eq. (24): tau^D held, e' = tau'
    double u = 0.0;
    if (o_.hold_kp[j] > 0.0) {
      // A joint held in position (J3: the same PD in every experiment), on its motor encoder.
      const double q_ref = r.joint_space ? r.q[j] : o_.reference_pose[j];
      tau_m_[j] = g[j] + o_.hold_kp[j] * (q_ref - s.q[j]) - o_.hold_kd[j] * qd_hat_[j];
      continue;
    }
    switch (o_.law) {
      case TorqueLaw::kJtfc1:  // eq. (23)
        u = -(im_[j] / ii_[j]) * tau_des_[j] + (im_[j] / k_[j]) * (kd_[j] * de + kp_[j] * e) +
            (im_[j] / m_bar_[j]) * kf.link_torque() + bm_[j] * kf.motor_velocity() -
            kf.disturbance_torque();
        break;
      case TorqueLaw::kJtfc2:  // eq. (27)
        u = -(im_[j] / ii_[j]) * tau_des_[j] + (im_[j] / k_[j]) * (kd_[j] * de + kp_[j] * e);
        break;
      case TorqueLaw::kJtfc3: {  // eq. (28)
        const double ratio = im_[j] / i_theta_[j];
        u = -ratio * tau_des_[j] - (1.0 - ratio) * (tau_hat_[j] + (c_[j] / k_[j]) * de);
        break;
      }
    }
    tau_m_[j] = g[j] + u;  // eq. (21)-(22): u_g = G^(q^)
  }
  if (!started_) {
    t_start_ = s.t;
    tau_start_ = m.has_joint_torque ? m.joint_torque : VecJ(VecJ::Zero(n_));
  }
  const double blend =
      o_.bumpless_start_s > 0.0 ? std::min(1.0, (s.t - t_start_) / o_.bumpless_start_s) : 1.0;
  if (blend < 1.0) tau_m_ = tau_start_ + blend * (tau_m_ - tau_start_);
  if (!started_) map_.reset_rate_limit(tau_start_);
  map_.to_command(tau_m_, cmd_);
  map_.effort_of(cmd_, tau_applied_);
  saturated_ = 0;
  for (int j = 0; j < n_; ++j)
    if (std::abs(tau_applied_[j] - tau_m_[j]) > 1e-6 * (1.0 + std::abs(tau_m_[j]))) ++saturated_;
  u_prev_ = tau_applied_ - g;
  gravity_prev_ = g;
  started_ = true;
  return cmd_;
}

}  // namespace rehab::control
