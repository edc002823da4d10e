#include "rehab/experiments/rehab_exos/exos_common.hpp"

#include <stdexcept>

#include "rehab/core/error.hpp"
#include "rehab/model/device_schema.hpp"

namespace rehab::experiments {

void require_rehab_exos(const model::Device& dev, const std::vector<std::string>& features,
                        const std::string& command) {
  std::vector<std::string> all = {"elastic_joint", "joint_torque_control"};
  all.insert(all.end(), features.begin(), features.end());
  model::require_features(dev, all, command);
  if (dev.config.dofs != 4 || dev.config.task_axes.size() != 3)
    throw ConfigError(
        dev.config.yaml_path, "--device",
        command + " needs the four-joint Rehab-Exos arm with a 3-D task (rehab-exos)");
}

MotorPd::MotorPd(const model::DeviceConfig& cfg, model::RobotModel& model, VecJ kp, VecJ kd)
    : model_(model), map_(cfg), kp_(std::move(kp)), kd_(std::move(kd)) {
  zero_.setZero(kp_.size());
  reset();
}

void MotorPd::set_excitation(int joint, std::function<double(double)> torque) {
  if (joint < 0 || joint >= kp_.size()) throw std::invalid_argument("MotorPd: no such joint");
  joint_ = joint;
  excitation_ = std::move(torque);
}

void MotorPd::reset() {
  map_.reset_rate_limit();
  started_ = false;
  tau_.setZero(kp_.size());
  cmd_.value.setZero(kp_.size());
}

const Command& MotorPd::update(const control::RobotState& s, const control::Reference& r) {
  model_.update(s.q, zero_);  // gravity only: no velocity terms needed
  tau_ = model_.gravity() + kp_.cwiseProduct(r.q - s.q) - kd_.cwiseProduct(s.qd);
  if (excitation_) tau_[joint_] += excitation_(s.t);
  // The slew limit starts where the supervisor does: at the springs' measured torque.
  if (!started_ && s.meas && s.meas->has_joint_torque) map_.reset_rate_limit(s.meas->joint_torque);
  started_ = true;
  map_.to_command(tau_, cmd_);
  return cmd_;
}

VecJ reference_pose(const model::Device& dev) {
  const auto d = dev.params.numbers("controller.jtfc.reference_pose_deg", dev.config.dofs);
  VecJ q(dev.config.dofs);
  for (int j = 0; j < dev.config.dofs; ++j) q[j] = d[j] * kPi / 180.0;
  return q;
}

control::JointTorqueOptions jtfc_options(const model::Device& dev, control::TorqueLaw law,
                                         double alpha) {
  return control::JointTorqueOptions::from_params(dev.params, dev.config.dofs, law, alpha);
}

}  // namespace rehab::experiments
