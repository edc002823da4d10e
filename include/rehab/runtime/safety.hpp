// SafetySupervisor: sits in every tick between the controller and the robot (Zollo 2011 sec. 6.2:
// torques, velocities and displacements monitored; the system disabled past a limit). Every check
// is written to fail closed: a NaN or infinity in a measurement, an estimate or a command trips it
// in the same tick. A trip latches: from then on the command is zero effort (torque off) until
// reset(). The first cause is kept for the log. There is no way to switch it off.
// A drive with an inner velocity loop (the youBot's) is stopped by a zero velocity command
// instead: its own loop brakes the arm and holds it against gravity (the device's safe state;
// torque off would let the arm fall). It also takes current commands (a brief perturbation),
// which are judged by the effort they ask for; velocity commands by the joint velocity limit.
// An F/T sensor's reading must be finite and its force within safety.max_interaction_force_n;
// joint torque sensors' readings (elastic joints) and the time stamp must be finite.
#pragma once

#include <string>

#include "rehab/core/robot_io.hpp"
#include "rehab/model/device.hpp"

namespace rehab::runtime {

enum class TripCause {
  kNone,
  kNonFiniteMeasurement,
  kNonFiniteEstimate,
  kNonFiniteCommand,
  kBadCommand,
  kJointPosition,
  kJointVelocity,
  kEffort,
  kVelocityCommand,
  kInteractionForce,
};

struct TripRecord {
  TripCause cause = TripCause::kNone;
  int joint = -1;
  double value = 0.0;
  double limit = 0.0;
  double t = 0.0;
  /// Human-readable cause with value, limit and unit (not for the real-time path).
  std::string describe(const model::DeviceConfig& cfg) const;
};

class SafetySupervisor {
 public:
  explicit SafetySupervisor(const model::DeviceConfig& cfg);

  /// Checks this tick and returns the command to send: `cmd` unchanged when every check passes,
  /// a zero-effort command once tripped. Real-time safe.
  const Command& filter(const Measurements& meas, const VecJ& qd_est, const Command& cmd);

  bool tripped() const { return record_.cause != TripCause::kNone; }
  const TripRecord& record() const { return record_; }
  void reset();

 private:
  bool trip(TripCause cause, int joint, double value, double limit, double t);

  model::SafetyLimits lim_;
  VecJ effort_per_command_;
  VecJ effort_limit_;
  Command::Mode mode_;
  double max_interaction_force_ = 0.0;
  Command out_;
  TripRecord record_;
};

}  // namespace rehab::runtime
