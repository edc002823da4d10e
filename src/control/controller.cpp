#include "rehab/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rehab/control/friction_compensation.hpp"

namespace rehab::control {

ActuatorMap::ActuatorMap(const model::DeviceConfig& cfg) {
  // A velocity drive takes efforts as currents (its velocity loop bypassed).
  mode_ = cfg.command != model::CommandInterface::kJointTorque ? Command::Mode::kCurrent
                                                               : Command::Mode::kJointTorque;
  datasheet_effort_per_command_ = cfg.effort_per_command();
  effort_per_command_ = datasheet_effort_per_command_;
  effort_limit_ = effort_limit(cfg);
  command_limit_ = effort_limit_.cwiseQuotient(datasheet_effort_per_command_);
  command_step_ = (kRateMargin * cfg.control_period_s * cfg.safety.max_effort_rate)
                      .cwiseQuotient(datasheet_effort_per_command_);
  last_command_.setZero(cfg.dofs);
  cut_.setZero(cfg.dofs);
}

void ActuatorMap::reset_rate_limit(const VecJ& from) {
  // Within the command limit: no command beyond it was, or will be, sent.
  last_command_ = from.cwiseQuotient(datasheet_effort_per_command_)
                      .cwiseMax(-command_limit_)
                      .cwiseMin(command_limit_);
  cut_.setZero(last_command_.size());
  have_last_ = true;
}

void ActuatorMap::reset_rate_limit() {
  last_command_.setZero(datasheet_effort_per_command_.size());
  cut_.setZero(last_command_.size());
  have_last_ = true;
}

void ActuatorMap::effort_of(const Command& cmd, VecJ& effort) const {
  effort = cmd.value.cwiseProduct(effort_per_command_);
}

void ActuatorMap::set_torque_gain(const VecJ& gain) {
  if (gain.size() != datasheet_effort_per_command_.size())
    throw std::invalid_argument("ActuatorMap::set_torque_gain: one gain per joint expected");
  for (int j = 0; j < gain.size(); ++j)
    if (!(gain[j] > 0.5 && gain[j] < 2.0))  // also refuses NaN
      throw std::invalid_argument("ActuatorMap::set_torque_gain: gain outside (0.5, 2)");
  effort_per_command_ = datasheet_effort_per_command_.cwiseProduct(gain);
}

VecJ ActuatorMap::effort_limit(const model::DeviceConfig& cfg) {
  return cfg.peak_joint_effort().cwiseMin(kTripMargin * cfg.effort_trip_level());
}

void ActuatorMap::to_command(const VecJ& effort, Command& cmd) {
  cmd.mode = mode_;
  cmd.value.resize(effort.size());
  for (int j = 0; j < effort.size(); ++j) {
    const double c = effort[j] / effort_per_command_[j];
    // NaN passes through both limits (every comparison with it is false), and the memory keeps
    // the last finite command: the supervisor trips on the NaN.
    double v = c;
    if (v < -command_limit_[j]) v = -command_limit_[j];
    if (v > command_limit_[j]) v = command_limit_[j];
    if (have_last_) {
      const double lo = last_command_[j] - command_step_[j];
      const double hi = last_command_[j] + command_step_[j];
      if (v < lo) v = lo;
      if (v > hi) v = hi;
    }
    cmd.value[j] = v;
    cut_[j] = v == c || std::isnan(c) ? 0.0 : 1.0;
    if (std::isfinite(v)) last_command_[j] = v;
  }
  have_last_ = true;
}

void ActuatorMap::applied_effort(const VecJ& effort, VecJ& applied) const {
  applied.resize(effort.size());
  for (int j = 0; j < effort.size(); ++j)
    applied[j] = cut_[j] == 0.0 ? effort[j] : last_command_[j] * effort_per_command_[j];
}

int ActuatorMap::cut_joints() const {
  int n = 0;
  for (int j = 0; j < cut_.size(); ++j) n += cut_[j] != 0.0;
  return n;
}

FrictionAdaptation FrictionAdaptation::from_params(const core::ParamTree& p) {
  FrictionAdaptation a;
  a.enabled = p.boolean("controller.friction_adaptation");
  if (!a.enabled) return a;
  const std::string g = "controller.friction_adaptation_gains.";
  a.coulomb_per_s = p.non_negative(g + "coulomb_per_s");
  a.viscous_per_m2 = p.non_negative(g + "viscous_per_m2");
  a.coulomb_slew = p.non_negative(g + "coulomb_slew");
  a.viscous_slew = p.non_negative(g + "viscous_slew");
  a.min_factor = p.non_negative(g + "min_factor");
  a.max_factor = p.positive(g + "max_factor");
  if (!(a.min_factor <= 1.0 && a.max_factor >= 1.0))
    p.fail(g + "min_factor", "the bounds must hold the calibration: min_factor <= 1 <= max_factor");
  return a;
}

const VecJ& FrictionCompensation::compute(const VecJ& qd_ref, const VecJ& qd_est) {
  const int n = static_cast<int>(qd_ref.size());
  out_.resize(n);
  sign_.resize(n);
  v_.resize(n);
  for (int j = 0; j < n; ++j) {
    double v, s;
    if (vel_ == FrictionVelocity::kMeasured) {
      // Eq. (18): the measured velocity; no sign inside the dead band, full one dead band above.
      v = qd_est[j];
      s = std::clamp((std::abs(v) - dead_) / dead_, 0.0, 1.0) * (v > 0.0 ? 1.0 : -1.0);
    } else if (std::abs(qd_ref[j]) > band_) {
      v = qd_ref[j];
      s = v > 0.0 ? 1.0 : -1.0;
    } else if (std::abs(qd_est[j]) > dead_) {
      v = qd_est[j];
      s = std::clamp((std::abs(v) - dead_) / dead_, 0.0, 1.0) * (v > 0.0 ? 1.0 : -1.0);
    } else {
      // Reference at rest and no measurable motion: ramp on the reference only.
      v = qd_ref[j];
      s = std::clamp(v / band_, -1.0, 1.0);
    }
    // Per-direction levels (the calibration identifies both, Zollo eq. (14)-(15)).
    out_[j] = (s >= 0.0 ? f_.coulomb_pos[j] : f_.coulomb_neg[j]) * s +
              (v >= 0.0 ? f_.viscous_pos[j] : f_.viscous_neg[j]) * v;
    sign_[j] = std::abs(qd_ref[j]) > band_ ? s : 0.0;  // adapt only where the direction is known
    v_[j] = v;
  }
  return out_;
}

void FrictionCompensation::adapt(const VecJ& pd_effort, double dt) {
  if (!ad_.enabled) return;
  auto step = [&](double& level, double level0, double rate, double slew) {
    const double d = std::clamp(rate * dt, -slew * dt, slew * dt);
    if (!std::isfinite(d)) return;  // a NaN effort leaves the levels alone (the supervisor trips)
    level = std::clamp(level + d, ad_.min_factor * level0, ad_.max_factor * level0);
  };
  for (int j = 0; j < sign_.size(); ++j) {
    if (sign_[j] == 0.0) continue;
    const bool pos = sign_[j] > 0.0;
    const double f = pd_effort[j];
    step(pos ? f_.coulomb_pos[j] : f_.coulomb_neg[j], pos ? f0_.coulomb_pos[j] : f0_.coulomb_neg[j],
         ad_.coulomb_per_s * f * sign_[j], ad_.coulomb_slew);
    step(pos ? f_.viscous_pos[j] : f_.viscous_neg[j], pos ? f0_.viscous_pos[j] : f0_.viscous_neg[j],
         ad_.viscous_per_m2 * f * v_[j], ad_.viscous_slew);
    f_.coulomb[j] = 0.5 * (f_.coulomb_pos[j] + f_.coulomb_neg[j]);
    f_.viscous[j] = 0.5 * (f_.viscous_pos[j] + f_.viscous_neg[j]);
  }
}

}  // namespace rehab::control
