// What only a simulation gives the episode loop (task/runner.hpp): placing the robot at its
// start, the plant's truth for the log and scoring, and running physics on to the next control
// tick. Implemented in process (task::InProcessSimulation, which steps a SimulatedRobot with the
// simulated person acting between physics steps) and across the UDP transport
// (runtime::UdpRobot, whose server runs its own clock and sends the truth with each
// measurement). A real robot has none: the loop then runs on measurements alone.
#pragma once

#include "rehab/core/types.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::sim {

/// What only a simulation provides to the episode loop (see the file comment).
class SimulationHook {
 public:
  virtual ~SimulationHook() = default;
  /// Places the simulated robot at rest at joint positions q0 (the episode's start).
  virtual void reset(const VecJ& q0) = 0;
  /// The plant's truth at the last measurement (evaluation only: the log and scoring).
  virtual const Truth& truth() const = 0;
  /// Runs the simulation on to the next control tick. Real-time safe.
  virtual void advance() = 0;
};

}  // namespace rehab::sim
