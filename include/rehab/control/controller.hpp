// The control-law interface. A controller is a small object with explicit state: reset() fixes
// sizes, update() maps the estimated robot state and the reference to a Command and must not
// allocate, lock or throw. Controllers get only measurements, estimates, the controller model
// (RobotModel) and datasheet or calibration values; never the plant's truth.
#pragma once

#include "rehab/core/robot_io.hpp"
#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"

namespace rehab::control {

/// What estimators made of the measurements at this tick.
struct RobotState {
  double t = 0.0;
  VecJ q;                              ///< [m] or [rad] (encoders)
  VecJ qd;                             ///< estimated joint velocity
  const Measurements* meas = nullptr;  ///< the raw measurements of this tick
};

/// Reference of one tick: task space (task plane of the device) for end-effector devices, joint
/// space for exoskeletons. An exercise fills the part its controllers use.
struct Reference {
  bool joint_space = false;  ///< true: q, qd, qdd are the reference; false: x, xd, xdd
  VecT x;                    ///< [m]
  VecT xd;                   ///< [m/s]
  VecT xdd;                  ///< [m/s^2]
  VecJ q;                    ///< [m] or [rad]
  VecJ qd;                   ///< [m/s] or [rad/s]
  VecJ qdd;                  ///< [m/s^2] or [rad/s^2]
};

/// Source of the interaction force h fed back by impedance control (eq. 18, 20 of Zollo 2011):
/// none, a force sensor, or an estimate from motor currents.
class ForceSource {
 public:
  virtual ~ForceSource() = default;
  /// Force the person/environment applies on the robot's end-effector [N] (task plane). (Zollo's
  /// h, the force the robot exerts on the environment, is minus this.)
  virtual const VecT& force(const RobotState& s) = 0;
  /// false for a source that senses nothing (NoForce): its zeros are not an estimate the
  /// safety supervisor may check.
  virtual bool senses() const { return true; }
};

class NoForce final : public ForceSource {
 public:
  explicit NoForce(int task_dims) { h_.setZero(task_dims); }
  const VecT& force(const RobotState&) override { return h_; }
  bool senses() const override { return false; }

 private:
  VecT h_;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual void reset() = 0;
  virtual const Command& update(const RobotState& s, const Reference& r) = 0;
  /// Joint effort of the last update [N] / [N m] (before conversion to the command unit).
  virtual const VecJ& effort() const = 0;
  /// The force the person applies at the end-effector as this controller measured or estimated
  /// it in its last update [N] (task plane; e.g. from motor currents), or null when it has none.
  /// The safety supervisor holds it to safety.max_interaction_force_n.
  virtual const VecT* interaction_force_estimate() const { return nullptr; }
  /// A bound on that estimate's error [N] (what it cannot see: friction at rest, the nominal
  /// model's gravity on a drawn unit): the supervisor trips when |estimate| + bound exceeds the
  /// limit, so that the true force stays below it. 0: the estimate is taken as exact.
  virtual double interaction_force_error_bound() const { return 0.0; }
};

/// A controller that wraps another (a probe, an injected fault): everything but update() is the
/// inner controller's, so that a wrapper cannot drop what the supervisor reads of it (the
/// interaction-force estimate and its error bound). `inner` must outlive this.
class ForwardingController : public Controller {
 public:
  explicit ForwardingController(Controller& inner) : inner_(inner) {}
  void reset() override { inner_.reset(); }
  const VecJ& effort() const override { return inner_.effort(); }
  const VecT* interaction_force_estimate() const override {
    return inner_.interaction_force_estimate();
  }
  double interaction_force_error_bound() const override {
    return inner_.interaction_force_error_bound();
  }

 protected:
  Controller& inner_;
};

/// Converts joint efforts to the device's command with datasheet values (Kt, transmission) and,
/// once a calibration has measured them, each drive's actual torque gain; saturated at what the
/// actuators may give: the drive's peak effort, and a margin below the supervisor's trip level
/// (kTripMargin), so that a controller limits itself and the supervisor stays the last line.
/// Every controller sends its command through this.
class ActuatorMap {
 public:
  /// The command limit as a fraction of the supervisor's effort trip level.
  static constexpr double kTripMargin = 0.95;

  explicit ActuatorMap(const model::DeviceConfig& cfg);
  /// The calibrated gain of each drive: effort delivered per effort the datasheet promises for
  /// the same command [-] (1 = datasheet). Every entry finite and in (0.5, 2); throws
  /// std::invalid_argument otherwise. Not real-time (call before the loop).
  void set_torque_gain(const VecJ& gain);
  /// The one actuator path of every controller: cmd = effort / (Kt ratio x gain), each joint
  /// clamped to the command that the datasheet turns into +-limit(j) (the supervisor judges
  /// commands by the datasheet), then slew limited: the change from the last command is held to
  /// kRateMargin x safety.max_effort_rate x the control period (the supervisor's rate check), so
  /// a controller's start, a step of its reference or of its gains ramps within the rate limit
  /// instead of tripping the supervisor. NaN passes through (the supervisor trips on it).
  /// Real-time safe.
  void to_command(const VecJ& effort, Command& cmd);
  /// The effort the drives are asked for by the last to_command(effort): `effort` itself on
  /// every joint that neither the effort limit nor the slew limit cut (bit for bit), the cut
  /// command's effort on the others. Real-time safe.
  void applied_effort(const VecJ& effort, VecJ& applied) const;
  /// Joints whose last command the effort or the slew limit cut.
  int cut_joints() const;
  /// Largest joint effort a command may ask for [N] / [N m].
  const VecJ& effort_limit() const { return effort_limit_; }
  /// Starts the slew limit afresh (a controller's reset()): the next command is limited from the
  /// effort `from` [N] / [N m], where the supervisor starts too (zero after its reset, or the
  /// measured joint torque where the joints sense it). Real-time safe.
  void reset_rate_limit(const VecJ& from);
  /// The same from zero effort.
  void reset_rate_limit();
  /// The controller sent a command of another kind (a velocity reference) instead: the next
  /// effort command is not limited as a step from an earlier one, as the supervisor judges an
  /// effort step only against the last effort command. Real-time safe.
  void rate_limit_from_none() { have_last_ = false; }
  /// The effort a command asks for, with the calibrated gains [N] / [N m]. Real-time safe.
  void effort_of(const Command& cmd, VecJ& effort) const;
  static constexpr double kRateMargin = 0.9;
  /// The largest of the drive's peak effort and this map's limit on every joint:
  /// min(peak effort, kTripMargin x trip level).
  static VecJ effort_limit(const model::DeviceConfig& cfg);

 private:
  Command::Mode mode_;
  VecJ datasheet_effort_per_command_;
  VecJ effort_per_command_;  ///< datasheet x calibrated gain
  VecJ effort_limit_;
  VecJ command_limit_;     ///< the command the datasheet turns into effort_limit_
  VecJ command_step_;      ///< largest command change per tick (kRateMargin x max_effort_rate x T)
  VecJ last_command_;      ///< the slew limit's memory: the last finite command
  VecJ cut_;               ///< 1 where the last to_command cut the joint's command, else 0
  bool have_last_ = true;  ///< false: the next command has no step to limit
};

}  // namespace rehab::control
