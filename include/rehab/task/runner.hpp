// The episode runner: the one loop every experiment uses, over any RobotIO.
//   meas = io.read() -> velocity estimate -> ref = exercise(t) -> cmd = controller.update()
//   -> safe = safety.filter() -> io.write(safe) -> log -> sim.advance()
// What only a simulation has reaches the loop through an optional SimulationHook: placing the
// robot at its start, the plant's truth for the log and scoring, and advancing physics to the
// next tick with the simulated person acting between physics steps. In process the hook steps
// the SimulatedRobot; across the UDP transport (runtime/udp_transport.hpp) the server runs its own
// clock and the hook only carries the truth the server sends; on a real robot there is no hook
// (the log then has no truth columns and the error is the measured one).
// Control runs at the device's control period, physics at its physics step (zero-order hold in
// between). The tick's time is the measurement's time stamp on the control grid, so a tick the
// transport lost leaves a gap in the log instead of shifting the reference. Every signal is
// logged at the control rate with its unit. A safety trip ends the episode at that tick (the
// device's safe state) and is reported in the result.
#pragma once

#include <optional>

#include "rehab/control/controller.hpp"
#include "rehab/core/simulation_hook.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/exercise.hpp"

namespace rehab::task {

struct EpisodeOptions {
  double velocity_filter_hz = 20.0;  ///< low-pass of the encoder velocity estimate
  double duration = -1.0;            ///< [s]; < 0: the exercise's duration
  /// Called after each tick's measurement, before the controller (test hook: e.g. a fault).
  std::function<void(Measurements&)> corrupt_measurement;
  /// Called every tick with what the controller is about to see, before its update: an
  /// experiment's per-tick logic that lives outside the controller (a game driven by the
  /// measured handle, a perturbation schedule, a recorder). Must be real-time safe.
  std::function<void(const control::RobotState&)> on_tick;
};

/// The in-process simulation: steps `plant` substeps() physics steps per tick, the person (if
/// any) acting before each.
class InProcessSimulation final : public core::SimulationHook {
 public:
  InProcessSimulation(sim::SimulatedRobot& plant, human::Subject* subject)
      : plant_(plant), subject_(subject) {}
  void reset(const VecJ& q0) override { plant_.reset(q0); }
  const sim::Truth& truth() const override { return plant_.truth(); }
  void advance() override;

 private:
  sim::SimulatedRobot& plant_;
  human::Subject* subject_;
};

struct EpisodeResult {
  core::TrialLog log;
  /// True only when it ran to the exercise's end: false when the supervisor stopped it or the
  /// measurements jumped past the end (a gap: trip says so).
  bool completed = false;
  runtime::TripRecord trip;
  /// Column indices of the standard signals.
  int col_t = -1, col_err = -1;
};

/// Runs one episode of the device `cfg` on `io` from the exercise's start point (`sim`, when
/// given, places the robot there at rest; a real robot must be brought there first). `model` is
/// used for the start configuration and the logged measured end-effector position.
EpisodeResult run_episode(RobotIO& io, core::SimulationHook* sim, const model::DeviceConfig& cfg,
                          model::RobotModel& model, control::Controller& controller,
                          const Exercise& exercise, runtime::SafetySupervisor& safety,
                          const EpisodeOptions& options);

/// The in-process episode: run_episode over `plant` with an InProcessSimulation of it and
/// `subject`.
EpisodeResult run_episode(sim::SimulatedRobot& plant, model::RobotModel& model,
                          control::Controller& controller, const Exercise& exercise,
                          runtime::SafetySupervisor& safety, human::Subject* subject,
                          const EpisodeOptions& options);

/// Joint configuration whose end-effector is at x (damped Gauss-Newton on the model).
VecJ inverse_kinematics(model::RobotModel& model, const VecT& x, const VecJ& q_guess);

}  // namespace rehab::task
