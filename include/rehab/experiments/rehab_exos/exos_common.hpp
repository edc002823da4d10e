// Shared pieces of the Rehab-Exos experiments: the device check, the controller's options from
// device.yaml, and the per-tick record of what the experiments score.
#pragma once

#include <string>

#include "rehab/control/joint_torque.hpp"
#include "rehab/model/device.hpp"

namespace rehab::experiments {

/// ConfigError unless `dev` is a four-joint elastic-joint arm with the given features.
void require_rehab_exos(const model::Device& dev, const std::vector<std::string>& features,
                        const std::string& command);

/// controller.jtfc.* for `law`; alpha from the file unless given.
control::JointTorqueOptions jtfc_options(const model::Device& dev, control::TorqueLaw law,
                                         double alpha);

}  // namespace rehab::experiments
