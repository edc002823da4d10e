#include "rehab/control/controller.hpp"

#include <algorithm>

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
}

void ActuatorMap::to_command(const VecJ& effort, Command& cmd) const {
  cmd.mode = mode_;
  cmd.value = effort.cwiseQuotient(effort_per_command_);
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
    out_[j] = f_.coulomb[j] * s + f_.viscous[j] * v;
  }
  return out_;
}

}  // namespace rehab::control
