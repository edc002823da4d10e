// The control tick: the one sequence every loop runs, with one safety policy (docs/ARCHITECTURE.md,
// "The tick").
//   meas = io.read() -> qd = velocity estimate -> RobotState -> cmd = controller.update(state, ref)
//   -> safe = supervisor.filter(meas, qd, cmd, controller's force estimate, its error bound)
//   -> io.write(safe)
// The episode runner (task::run_episode), the therapist console's session and the real-time
// loop's posture-hold tick (task::SimulatedHoldTick) all drive this, so the supervisor sees the
// same inputs everywhere: the measurements, the velocity estimate, the command, and the
// interaction-force estimate the controller reports with the bound on its error
// (control::Controller::interaction_force_estimate/_error_bound; a loop with a force estimator
// of its own hands it to the supervisor by wrapping the controller, control::ForwardingController).
// What stays outside, with the caller: the tick's time (the runner's control grid, the console's
// measured time stamp), the reference, the log, and the physics (SimulationHook::advance).
// The tick is split in two so that a caller can act between the measurement and the control
// law: read() (the runner's fault injection alters the measurements; the console applies the
// operator's commands, which need them), then step(t, ref).
// Real-time safe: no allocation, no lock, no exception (sizes are fixed by the caller's reset of
// the estimator, the controller and the supervisor).
#pragma once

#include <functional>

#include "rehab/control/controller.hpp"
#include "rehab/core/robot_io.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/runtime/safety.hpp"

namespace rehab::runtime {

/// What one tick produced, for the caller's log. The references stay valid until the next
/// read() or step().
struct TickResult {
  const Measurements* meas = nullptr;  ///< this tick's measurements (after any alteration)
  const VecJ* qd = nullptr;            ///< the velocity estimate the controller saw
  const Command* command = nullptr;    ///< the controller's command
  const Command* safe = nullptr;       ///< what was written: the command, or the safe state's
  bool tripped = false;                ///< the supervisor has latched a fault
};

class ControlTick {
 public:
  /// Every argument must outlive the tick; their reset() (sizes, the velocity filter) is the
  /// caller's, before the first tick.
  ControlTick(RobotIO& io, estimation::VelocityEstimator& velocity, control::Controller& controller,
              SafetySupervisor& safety);
  ControlTick(const ControlTick&) = delete;
  ControlTick& operator=(const ControlTick&) = delete;

  /// The first half: io.read(), copied into the tick; the caller may alter the copy before
  /// step() (fault injection).
  Measurements& read();
  /// The second half, on the measurements of the last read(): the velocity estimate, the
  /// controller's update at time `t` [s] against `ref`, the supervisor's filter and the write.
  const TickResult& step(double t, const control::Reference& ref);

  /// The controller of the next step() on (the console switches between its controllers
  /// between exercises). `c` must outlive the tick.
  void set_controller(control::Controller& c) { controller_ = &c; }
  control::Controller& controller() const { return *controller_; }
  /// Called in step() with what the controller is about to see, before its update (an
  /// experiment's per-tick logic outside the controller); null: none. Must be real-time safe
  /// and outlive the tick.
  void set_observer(const std::function<void(const control::RobotState&)>* observer) {
    observer_ = observer;
  }

  /// A stop from outside the tick's checks (the real-time loop's deadline policy): trips the
  /// supervisor with `cause` (value against limit) at a fresh measurement's time and writes the
  /// safe state's command now, damped with the last velocity estimate.
  void stop(TripCause cause, double value, double limit);

  const Measurements& measurements() const { return meas_; }
  const control::RobotState& state() const { return state_; }
  const TickResult& last() const { return result_; }

 private:
  RobotIO& io_;
  estimation::VelocityEstimator& velocity_;
  control::Controller* controller_;
  SafetySupervisor& safety_;
  const std::function<void(const control::RobotState&)>* observer_ = nullptr;
  Measurements meas_;
  control::RobotState state_;
  Command none_;  ///< what stop() hands the tripped supervisor (which ignores it)
  TickResult result_;
};

}  // namespace rehab::runtime
