#include "rehab/experiments/rehab_exos/exos_common.hpp"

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
