// The episode runner: the one loop every experiment uses.
//   meas = io.read() -> velocity estimate -> ref = exercise(t) -> cmd = controller.update()
//   -> safe = safety.filter() -> io.write(safe) -> log -> plant steps (subject force each step)
// Control runs at the device's control period, physics at its physics step (zero-order hold in
// between). Every signal is logged at the control rate with its unit. A safety trip ends the
// episode at that tick (torque off) and is reported in the result.
#pragma once

#include <optional>

#include "rehab/control/controller.hpp"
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

struct EpisodeResult {
  core::TrialLog log;
  bool completed = false;  ///< false when the safety supervisor stopped it
  runtime::TripRecord trip;
  /// Column indices of the standard signals.
  int col_t = -1, col_err = -1;
};

/// Runs one episode from the exercise's start point (the plant is reset there, at rest).
/// `model` is used for the start configuration and the logged measured end-effector position.
EpisodeResult run_episode(sim::SimulatedRobot& plant, model::RobotModel& model,
                          control::Controller& controller, const Exercise& exercise,
                          runtime::SafetySupervisor& safety, human::Subject* subject,
                          const EpisodeOptions& options);

/// Joint configuration whose end-effector is at x (damped Gauss-Newton on the model).
VecJ inverse_kinematics(model::RobotModel& model, const VecT& x, const VecJ& q_guess);

}  // namespace rehab::task
