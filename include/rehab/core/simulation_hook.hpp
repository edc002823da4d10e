// What only a simulation gives the episode loop (task/runner.hpp): placing the robot at its
// start, the plant's truth for the log and scoring, and running physics on to the next control
// tick. Implemented in process (task::InProcessSimulation, which steps a SimulatedRobot with the
// simulated person acting between physics steps) and across the UDP transport
// (runtime::UdpRobot, whose server, task::SimServer, runs its own clock and sends the truth with
// each measurement). A real robot has none: the loop then runs on measurements alone.
// It lives in core/ so that runtime/ (the same code on hardware) can carry a simulation's truth
// across the transport without including sim/. Controllers, estimators and identification must
// not include it (cmake/check_layers.cmake): the truth is for evaluation code only.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::core {

/// The plant's true state and forces (evaluation only; sim::Truth names the same type).
struct Truth {
  double t = 0.0;
  VecJ q, qd, qdd;
  VecJ motor_current;      ///< actual current in the windings [A]
  VecJ actuator_effort;    ///< joint effort produced by the motors [N] / [N m]
  VecJ friction_effort;    ///< joint friction (opposing motion) [N] / [N m]
  VecJ external_effort;    ///< joint effort of all external loads [N] / [N m]
  VecT ee_position;        ///< [m], task plane
  VecT ee_velocity;        ///< [m/s]
  VecT ee_external_force;  ///< force applied on the end-effector by person and loads [N]
  VecT ee_acceleration;    ///< [m/s^2], task plane (over the last physics step)
  /// What the tool side (handle, hand) exerts on the F/T sensor, base frame, task plane [N]:
  /// the applied force minus the weight and inertia of every mass beyond the sensor.
  VecT sensor_force;
  // Elastic joints (actuation.elastic): the motor's own state (link side: motor angle / N) and
  // the torque the transmission passes to the link, k (theta_m - q) + c (dtheta_m - dq).
  VecJ motor_q, motor_qd;    ///< [rad], [rad/s]
  VecJ transmission_torque;  ///< on the link [N m] (what an ideal torque sensor reads)
  VecJ non_axial_moment;     ///< |m_perp| the joint's bearings carry [N m]
};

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

}  // namespace rehab::core
