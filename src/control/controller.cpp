#include "rehab/control/controller.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/control/friction_compensation.hpp"

namespace rehab::control {

ActuatorMap::ActuatorMap(const model::DeviceConfig& cfg) {
  if (cfg.command == model::CommandInterface::kCurrent) {
    mode_ = Command::Mode::kCurrent;
    effort_per_command_ = cfg.torque_constant.cwiseProduct(cfg.transmission_ratio);
  } else {
    mode_ = Command::Mode::kJointTorque;
    effort_per_command_.setOnes(cfg.dofs);
  }
  effort_limit_ = effort_limit(cfg);
}

VecJ ActuatorMap::effort_limit(const model::DeviceConfig& cfg) {
  return cfg.peak_joint_effort().cwiseMin(kTripMargin * cfg.effort_trip_level());
}

void ActuatorMap::to_command(const VecJ& effort, Command& cmd) const {
  cmd.mode = mode_;
  cmd.value.resize(effort.size());
  for (int j = 0; j < effort.size(); ++j) {
    // NaN passes through unclamped (std::clamp would keep it too): the supervisor trips on it.
    const double e = std::isnan(effort[j])
                         ? effort[j]
                         : std::clamp(effort[j], -effort_limit_[j], effort_limit_[j]);
    cmd.value[j] = e / effort_per_command_[j];
  }
}

const VecJ& FrictionCompensation::compute(const VecJ& qd_ref, const VecJ& qd_est) {
  const int n = static_cast<int>(qd_ref.size());
  out_.resize(n);
  for (int j = 0; j < n; ++j) {
    double v, s;
    if (std::abs(qd_ref[j]) > band_) {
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
  }
  return out_;
}

}  // namespace rehab::control
