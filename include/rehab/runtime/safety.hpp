// SafetySupervisor: sits in every tick between the controller and the robot (Zollo 2011 sec. 6.2:
// torques, velocities and displacements monitored; the system disabled past a limit). The same
// code runs in simulation, across the UDP transport and on hardware; no build flag or option
// switches it off. Every check is written to fail closed: a NaN or infinity in a measurement, an
// estimate or a command trips it in the same tick (each comparison is `within(v, lo, hi)`, which
// a NaN fails). A trip latches: from then on the device's safe state (safety.safe_state) is
// commanded until reset():
//  - torque off;
//  - a damped stop: effort g(q) - D qd_est within 95 % of the effort limit, g from the nominal
//    model at the last finite encoder reading, so that an exoskeleton does not drop the wearer's
//    arm (no damping on a joint whose velocity estimate is not finite);
//  - for a drive with an inner velocity loop (the youBot's), a velocity reference ramped to zero
//    at safety.max_velocity_command_rate from the last reference sent (or the measured velocity
//    after a current command), within the speed limit: a controlled stop within the drive's
//    current, which its own loop then holds against gravity (torque off would let the arm fall).
// After reset() the first command is judged by the rate checks against the measured joint
// torque where the joints have torque sensors, against zero effort elsewhere, and a velocity
// reference against the measured velocity: the controller starts from the measured state or from
// zero torque. The first cause is kept for the log (docs/SAFETY.md lists every check). Checks, in
// order, each tick:
//  - sizes and mode of the measurement and the command;
//  - the time stamp: finite (a non-finite one is reported at the last good time stamp), advancing
//  (a measurement that stops advancing: a frozen sensor bus,
//    or the transport returning its last frame after safety.watchdog_s without a new one), and
//    no gap longer than safety.watchdog_s;
//  - the F/T sensor: finite, no axis at its full scale (a saturated sensor), force within
//    safety.max_interaction_force_n;
//  - per joint: encoder, current and torque-sensor readings finite, a torque sensor not at its
//    ADC's rail (saturated: the reading no longer tells the torque); an encoder step no motion
//    within the speed limit can make (more than 2 x safety.max_joint_velocity x the time since
//    the last measurement); velocity estimate and command finite; position within the range;
//    speed within the limit; a velocity drive's measured current within the effort limit (its
//    own loop sets the current); the command: a velocity reference within the speed limit whose
//    change from the last one stays within safety.max_velocity_command_rate x the period, or an
//    effort within the effort limit whose change from the last tick's stays within
//    safety.max_effort_rate x the period;
//  - an interaction-force estimate (from motor currents, if the controller makes one): finite,
//    and with the controller's bound on its error added, within safety.max_interaction_force_n
//    (after the raw channels, so that a sensor fault is named as such).
// A velocity drive's current commands (a perturbation) are judged by effort and rate among
// themselves; the switch between its two modes is not a rate step (its own loop restarts
// bumplessly).
#pragma once

#include <memory>
#include <string>

#include "rehab/core/robot_io.hpp"
#include "rehab/model/device.hpp"

namespace rehab::model {
class RobotModel;
}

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
  kDeadlineMiss,
  kWatchdog,
  kStaleMeasurement,
  kMeasurementGap,
  kEncoderJump,
  kEffortRate,
  kSensorSaturation,
  kVelocityCommandRate,
  kMeasuredEffort,
  kEmergencyStop,  ///< the operator's emergency stop (trip_external; the therapist console)
  /// A frame whose sequence number lies outside the transport's window (trip_external by
  /// runtime::UdpRobot; value: the number received, limit: the one expected).
  kTransportFault,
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
  ~SafetySupervisor();
  SafetySupervisor(const SafetySupervisor&) = delete;
  SafetySupervisor& operator=(const SafetySupervisor&) = delete;

  /// Checks this tick and returns the command to send: `cmd` unchanged when every check passes,
  /// the safe state's command once tripped. `interaction_force`: an estimate of the force the
  /// person applies at the end-effector [N] (task plane), or null when the controller makes
  /// none; `force_error_bound`: the controller's bound on that estimate's error [N]. Real-time
  /// safe.
  const Command& filter(const Measurements& meas, const VecJ& qd_est, const Command& cmd,
                        const VecT* interaction_force = nullptr, double force_error_bound = 0.0);
  /// Trips from outside the tick's checks (the real-time loop's deadline-miss policy, a
  /// transport's watchdog, the operator's emergency stop): `cause` with its value and limit at
  /// time t. Real-time safe.
  void trip_external(TripCause cause, double value, double limit, double t);

  bool tripped() const { return record_.cause != TripCause::kNone; }
  const TripRecord& record() const { return record_; }
  void reset();

 private:
  bool trip(TripCause cause, int joint, double value, double limit, double t);
  void check(const Measurements& meas, const VecJ& qd_est, const Command& cmd,
             const VecT* interaction_force, double force_error_bound);
  void safe_command(const Measurements& meas, const VecJ& qd_est);

  model::SafetyLimits lim_;
  double period_ = 0.0;
  bool have_last_ = false;  ///< a measurement was seen since reset()
  double last_t_ = 0.0;
  VecJ last_q_;
  VecJ last_effort_;  ///< the effort of the last command sent (zero after reset)
  bool last_was_effort_ = true;
  VecJ last_velocity_;              ///< the last velocity reference sent
  bool last_was_velocity_ = false;  ///< ... and it was one (not after a reset or a current)
  VecJ good_q_;                     ///< the last finite encoder reading (the stop's gravity)
  bool have_good_q_ = false;
  bool stop_started_ = false;                         ///< the zero-velocity ramp has its start
  std::unique_ptr<model::RobotModel> gravity_model_;  ///< the damped stop's g(q); null: none
  VecJ effort_per_command_;
  VecJ effort_limit_;
  Command::Mode mode_;
  double max_interaction_force_ = 0.0;
  VecJ torque_sensor_rail_;  ///< |reading| at or beyond this is a saturated sensor [N m]
  double ft_rail_n_ = 0.0;   ///< per F/T axis [N]; 0: no F/T sensor
  Command out_;
  TripRecord record_;
};

}  // namespace rehab::runtime
