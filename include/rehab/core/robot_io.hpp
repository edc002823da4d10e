// The tick's data types and the one interface between controllers and a robot. A controller sees
// Measurements (what a real robot measures) and emits a Command; SimulatedRobot and a hardware
// driver both implement RobotIO. Sizes are fixed at construction; copying these allocates nothing.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab {

/// What the robot measures at one control tick.
struct Measurements {
  double t = 0.0;  ///< [s]
  VecJ q;          ///< joint positions from encoders (quantized) [m] or [rad]
  bool has_current = false;
  VecJ current;  ///< measured motor currents [A] (noisy, quantized)
  bool has_joint_torque = false;
  VecJ joint_torque;  ///< joint torque sensors [N m] (elastic-joint devices)
};

/// What the controller asks of the actuators.
struct Command {
  enum class Mode { kCurrent, kJointTorque };
  Mode mode = Mode::kCurrent;
  VecJ value;  ///< motor currents [A] (kCurrent) or joint efforts [N] / [N m] (kJointTorque)
};

class RobotIO {
 public:
  virtual ~RobotIO() = default;
  virtual int dofs() const = 0;
  /// Latest measurements (valid until the next read()).
  virtual const Measurements& read() = 0;
  /// Holds `cmd` until the next write (zero-order hold).
  virtual void write(const Command& cmd) = 0;
};

}  // namespace rehab
