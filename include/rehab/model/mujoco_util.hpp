// RAII ownership of MuJoCo objects and the one function that builds a MuJoCo model of a device
// with a given mass scale and the datasheet rotor inertia. Used by model/ (controller side) and
// sim/ (plant side), each with its own mass scale.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

#include "rehab/model/device.hpp"

namespace rehab::model {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

/// Routes MuJoCo's warnings to stderr and its fatal errors to a RunFailure exception, so that
/// nothing is printed on stdout and no MUJOCO_LOG.TXT is written. Called by load_mjcf; idempotent.
void install_mujoco_handlers();

/// Loads an MJCF file (at most kMaxModelBytes). Refuses, with ConfigError naming the file (and
/// line): an unreadable file, a non-finite number in any attribute or in the compiled model,
/// MuJoCo's load errors and warnings.
MjModelPtr load_mjcf(const std::string& path);

/// Loads the device's MJCF, scales every body mass and inertia and the MJCF armature by
/// `mass_scale`, then adds the reflected rotor inertia (rotor_inertia * ratio^2) as armature.
MjModelPtr build_device_model(const DeviceConfig& cfg, double mass_scale);

}  // namespace rehab::model
