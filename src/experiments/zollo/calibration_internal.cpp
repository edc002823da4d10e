#include "calibration_internal.hpp"

#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::experiments::detail {

ProbeController::ProbeController(model::RobotModel& model, const VecJ& start_a, double approach_s,
                                 const VecJ& rate_a_per_s, double sign, double speed_threshold)
    : model_(model),
      start_(start_a),
      rate_(rate_a_per_s),
      approach_(approach_s),
      sign_(sign),
      threshold_(speed_threshold) {
  const auto& cfg = model.config();
  effort_per_amp_ = cfg.torque_constant.cwiseProduct(cfg.transmission_ratio);
  reset();
}

void ProbeController::reset() {
  const int n = model_.dofs();
  tau_.setZero(n);
  q0_.setZero(n);
  i_break_.setConstant(n, std::nan(""));
  t_break_.setConstant(n, std::nan(""));
  for (int j = 0; j < kMaxJoints; ++j) {
    detected_[j] = false;
    for (int k = 0; k < kWindow; ++k) hist_[j][k] = 0.0;
    for (int k = 0; k < kSpeedTicks; ++k) qhist_[j][k] = 0.0;
  }
  ticks_ = 0;
  cmd_.mode = model_.config().command == model::CommandInterface::kCurrent
                  ? Command::Mode::kCurrent
                  : Command::Mode::kJointTorque;
  cmd_.value.setZero(n);
}

bool ProbeController::all_detected() const {
  for (int j = 0; j < model_.dofs(); ++j)
    if (!detected_[j]) return false;
  return true;
}

const Command& ProbeController::update(const control::RobotState& s, const control::Reference&) {
  const int n = model_.dofs();
  if (ticks_ == 0) q0_ = s.q;
  model_.update(s.q, VecJ::Zero(n));
  for (int j = 0; j < n; ++j) {
    const double i_meas = s.meas && s.meas->has_current ? s.meas->current[j] : cmd_.value[j];
    const double q_old = ticks_ >= kSpeedTicks ? qhist_[j][ticks_ % kSpeedTicks] : q0_[j];
    const double speed =
        std::abs(s.q[j] - q_old) / (kSpeedTicks * model_.config().control_period_s);
    qhist_[j][ticks_ % kSpeedTicks] = s.q[j];
    if (!detected_[j] && ticks_ >= kSpeedTicks && speed > threshold_) {
      // Motion: the breakaway current is what flowed just before the encoder saw it.
      double sum = 0.0;
      const int k = std::min(ticks_, kWindow);
      for (int i = 0; i < k; ++i) sum += hist_[j][i];
      i_break_[j] = k > 0 ? sum / k : i_meas;
      t_break_[j] = s.t;
      detected_[j] = true;
    }
    hist_[j][ticks_ % kWindow] = i_meas;
    double i_cmd = 0.0;
    if (!detected_[j]) {
      i_cmd =
          s.t < approach_ ? start_[j] * s.t / approach_ : start_[j] + rate_[j] * (s.t - approach_);
      i_cmd *= sign_;
    }
    // The joints hold their own weight (gravity from the model); the probe current adds to it.
    tau_[j] = model_.gravity()[j] + i_cmd * effort_per_amp_[j];
  }
  ++ticks_;
  if (cmd_.mode == Command::Mode::kCurrent)
    cmd_.value = tau_.cwiseQuotient(effort_per_amp_);
  else
    cmd_.value = tau_;
  return cmd_;
}

TrackingController::TrackingController(model::RobotModel& model, double bandwidth_hz,
                                       double damping_ratio)
    : model_(model), wn_(2.0 * kPi * bandwidth_hz), zeta_(damping_ratio), map_(model.config()) {
  reset();
}

void TrackingController::reset() {
  map_.reset_rate_limit();
  tau_.setZero(model_.dofs());
  a_.setZero(model_.dofs());
  cmd_.value.setZero(model_.dofs());
}

const Command& TrackingController::update(const control::RobotState& s,
                                          const control::Reference& r) {
  model_.update(s.q, s.qd);
  a_ = r.qdd + wn_ * wn_ * (r.q - s.q) + 2.0 * zeta_ * wn_ * (r.qd - s.qd);
  tau_.noalias() = model_.mass_matrix() * a_;
  tau_ += model_.bias();
  map_.to_command(tau_, cmd_);
  return cmd_;
}

RigSensor::RigSensor(const Params& p, uint64_t seed, int substeps, double dt, size_t ticks)
    : p_(p), noise_(seed, core::kStreamForceSensor), substeps_(substeps), dt_(dt) {
  // First-order Butterworth = one real pole at the cutoff; exact discretization at the 1 kHz rate.
  alpha_ = 1.0 - std::exp(-2.0 * kPi * p.filter_hz * dt);
  const int m = static_cast<int>(p.direction.size());
  v_prev_.setZero(m);
  filt_.setZero(m);
  tension_.setZero(m);
  sensed_.reserve(ticks + 1);
  truth_.reserve(ticks + 1);
}

void RigSensor::act(double, sim::SimulatedRobot& plant) {
  const auto& tr = plant.truth();
  const int m = static_cast<int>(p_.direction.size());
  // String tension T = m (g - u . a): the mass rides the handle's motion along u.
  const VecT a = primed_ ? VecT((tr.ee_velocity - v_prev_) / dt_) : VecT(VecT::Zero(m));
  v_prev_ = tr.ee_velocity;
  const double tension = p_.mass_kg > 0.0 ? p_.mass_kg * (kGravity - p_.direction.dot(a)) : 0.0;
  tension_ = tension * p_.direction;
  VecT raw = tension_;
  for (int i = 0; i < m; ++i) raw[i] += p_.noise_std * noise_.normal();
  if (!primed_) filt_ = raw;
  primed_ = true;
  filt_ += alpha_ * (raw - filt_);
  if (calls_ % substeps_ == 0 && sensed_.size() < sensed_.capacity()) {
    VecT out = filt_;
    for (int i = 0; i < m; ++i) {
      double f = std::clamp(out[i], -p_.full_scale, p_.full_scale);
      if (p_.resolution > 0.0) f = std::round(f / p_.resolution) * p_.resolution;
      out[i] = f;
    }
    sensed_.push_back(out);
    truth_.push_back(tension_);
  }
  ++calls_;
}

int column(const core::TrialLog& log, const std::string& name) {
  const int c = log.find(name);
  if (c < 0) throw RunFailure("calibration: no log column '" + name + "'");
  return c;
}

void ramp_hold_profile(double t, double v, double ramp, double hold, double& pos, double& vel,
                       double& acc) {
  const double w = kPi / ramp;
  if (t <= 0.0) {
    pos = vel = acc = 0.0;
  } else if (t < ramp) {
    pos = v * (0.5 * t - std::sin(w * t) / (2.0 * w));
    vel = 0.5 * v * (1.0 - std::cos(w * t));
    acc = 0.5 * v * w * std::sin(w * t);
  } else if (t < ramp + hold) {
    pos = v * (0.5 * ramp + (t - ramp));
    vel = v;
    acc = 0.0;
  } else if (t < 2.0 * ramp + hold) {
    const double tau = t - ramp - hold;
    pos = v * (0.5 * ramp + hold + 0.5 * tau + std::sin(w * tau) / (2.0 * w));
    vel = 0.5 * v * (1.0 + std::cos(w * tau));
    acc = -0.5 * v * w * std::sin(w * tau);
  } else {
    pos = v * (ramp + hold);
    vel = acc = 0.0;
  }
}

}  // namespace rehab::experiments::detail
