// The tick's data types and the one interface between controllers and a robot. A controller sees
// Measurements (what a real robot measures) and emits a Command; SimulatedRobot and a hardware
// driver both implement RobotIO. Sizes are fixed at construction; copying these allocates nothing.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab {

/// A force/torque sensor's reading: what the tool side (handle, hand) exerts on the robot, in
/// the sensor's own axes, as the sensor gives it (its bias and the weight and inertia of the
/// tool beyond it included). The sensor sits at the end-effector site; its axes are the site's
/// (SensorFrame::kSensor) so that expressing it in the base frame takes the site's orientation,
/// R_base_sensor(q), from forward kinematics.
struct Wrench {
  enum class Frame { kSensor, kBase };
  Frame frame = Frame::kSensor;
  double t = 0.0;                                    ///< sample instant [s] (sensor clock)
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   ///< [N]
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  ///< [N m], about the sensor origin
};

/// What the robot measures at one control tick.
struct Measurements {
  double t = 0.0;  ///< [s]
  VecJ q;          ///< joint positions from encoders (quantized) [m] or [rad]
  bool has_current = false;
  VecJ current;  ///< measured motor currents [A] (noisy, quantized)
  bool has_joint_torque = false;
  VecJ joint_torque;  ///< joint torque sensors [N m] (elastic-joint devices)
  bool has_wrench = false;
  Wrench wrench;  ///< end-effector force/torque sensor (sensor frame, raw: bias and tool weight in)
};

/// What the controller asks of the actuators.
/// kJointVelocity is for drives with their own inner velocity loop (a PI on the motor current,
/// as the KUKA youBot's): the value is each joint's velocity reference. Such a drive also takes
/// kCurrent commands, which bypass its velocity loop (Fortineau 2020 sec. III-C1: brief torque
/// perturbations); when velocity commands resume, the drive's loop restarts bumplessly from the
/// current it was last given.
struct Command {
  enum class Mode { kCurrent, kJointTorque, kJointVelocity };
  Mode mode = Mode::kCurrent;
  /// motor currents [A] (kCurrent), joint efforts [N] / [N m] (kJointTorque) or joint velocity
  /// references [m/s] / [rad/s] (kJointVelocity)
  VecJ value;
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
