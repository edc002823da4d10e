// The youbot-planar plant's new channels against independent expectations: the drives' inner
// velocity loops track a velocity reference and take a current command bumplessly; the wrist F/T
// sensor reads the handle's weight rotated into its own axes plus the unit's bias, and an applied
// force rotated the same way; the supervisor checks velocity commands, current commands and the
// F/T reading (NaN trips, limits trip, the tripped command holds zero velocity).
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/motion_capture.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

namespace {

VecJ posture() {
  VecJ q(3);
  q << 30.0, 70.0, -10.0;
  return q * (kPi / 180.0);
}

Command velocity_command(const VecJ& v) {
  Command c;
  c.mode = Command::Mode::kJointVelocity;
  c.value = v;
  return c;
}

void run(sim::SimulatedRobot& plant, const Command& c, double seconds) {
  const int steps = static_cast<int>(std::lround(seconds / plant.config().physics_timestep_s));
  for (int k = 0; k < steps; ++k) {
    plant.write(c);
    plant.step();
  }
}

}  // namespace

TEST(VelocityDrive, TracksAJointVelocityReference) {
  const auto dev = model::load_device("youbot-planar");
  sim::SimulatedRobot plant(dev.config, sim::nominal_unit(dev), 1);
  plant.reset(posture());
  VecJ v(3);
  v << 0.2, -0.3, 0.25;  // rad/s
  run(plant, velocity_command(v), 0.5);
  // The PI's integral removes the steady error against gravity and friction.
  EXPECT_TRUE(test::all_near(plant.truth().qd, v, 0.01)) << plant.truth().qd.transpose();
  // Zero velocity holds the arm against gravity: it does not sag.
  const VecJ q_hold = plant.truth().q;
  run(plant, velocity_command(VecJ::Zero(3)), 1.0);
  EXPECT_TRUE(test::all_near(plant.truth().q, q_hold, 0.01));
  EXPECT_TRUE(test::all_near(plant.truth().qd, VecJ::Zero(3), 1e-3));
}

TEST(VelocityDrive, ACurrentCommandBypassesTheLoopAndItResumesWithoutAJump) {
  const auto dev = model::load_device("youbot-planar");
  sim::SimulatedRobot plant(dev.config, sim::nominal_unit(dev), 1);
  plant.reset(posture());
  run(plant, velocity_command(VecJ::Zero(3)), 1.0);  // holding: the current carries gravity
  const VecJ holding = plant.truth().motor_current;
  EXPECT_GT(holding.cwiseAbs().maxCoeff(), 0.1);  // gravity needs current
  Command cur;
  cur.mode = Command::Mode::kCurrent;
  cur.value = holding;
  run(plant, cur, 0.02);
  // The drive followed the current command (first-order current loop, 1 kHz bandwidth).
  EXPECT_TRUE(test::all_near(plant.truth().motor_current, holding, 0.02));
  const VecJ before = plant.truth().motor_current;
  run(plant, velocity_command(VecJ::Zero(3)), 0.001);
  // Back on the velocity loop: it restarts from the current it was given.
  EXPECT_TRUE(test::all_near(plant.truth().motor_current, before, 0.05));
}

TEST(ForceTorqueSensor, ReadsTheHandleWeightInItsAxesAndAnAppliedForceRotated) {
  const auto dev = model::load_device("youbot-planar", {"sensing.force_torque.noise_std_n=0",
                                                        "sensing.force_torque.resolution_n=0"});
  const auto unit = sim::draw_unit(dev, 3);
  sim::SimulatedRobot plant(dev.config, unit, 3);
  model::RobotModel model(dev.config, 1.0);
  plant.reset(posture());
  run(plant, velocity_command(VecJ::Zero(3)), 0.5);
  model.update_kinematics(plant.truth().q);
  const Eigen::Matrix3d R = model.ee_rotation();
  const double mh = dev.plant.number("force_torque.handle_mass_kg");
  const Eigen::Vector3d weight(0.0, 0.0, -mh * kGravity);
  const Eigen::Vector3d expected_rest = R.transpose() * weight + unit.force_torque.bias_force;
  const Measurements& m0 = plant.read();
  ASSERT_TRUE(m0.has_wrench);
  // At rest: the handle's weight in the sensor's axes plus the bias (acceleration ~0).
  EXPECT_TRUE(test::all_near(m0.wrench.force, expected_rest, 0.01));
  EXPECT_GT(unit.force_torque.bias_force.norm(), 0.0);  // the unit has a bias to remove
  // A hand force (x, z) = (3, -5) N: the reading changes by R^T f once the arm is held still.
  VecT f(2);
  f << 3.0, -5.0;
  plant.set_ee_force(f);
  run(plant, velocity_command(VecJ::Zero(3)), 1.0);
  model.update_kinematics(plant.truth().q);
  const Eigen::Vector3d expected =
      model.ee_rotation().transpose() * (Eigen::Vector3d(3.0, 0.0, -5.0) + weight) +
      unit.force_torque.bias_force;
  EXPECT_TRUE(test::all_near(plant.read().wrench.force, expected, 0.02));
}

TEST(MotionCapture, SamplesAtItsRateWithNoise) {
  const auto dev = model::load_device("youbot-planar");
  sim::SimulatedRobot plant(dev.config, sim::nominal_unit(dev), 1);
  plant.reset(posture());
  sim::MotionCapture mocap(dev.config, 5, 2.0);
  double se = 0.0;
  for (int k = 0; k < 2000; ++k) {
    plant.step();
    mocap.poll(plant);
  }
  const auto& fr = mocap.frames();
  // 120 Hz over 2 s: frames at 0, 1/120, ..., 2 s.
  EXPECT_EQ(fr.size(), 241u);
  for (const auto& f : fr) se += std::pow(f.x[1] - plant.truth().ee_position[1], 2);
  const double sd = std::sqrt(se / fr.size());
  EXPECT_TRUE(test::near(sd, dev.config.mocap.noise_std_m, 0.0, 0.25));  // 241 samples: +-25 %
}

TEST(SafetyVelocityDrive, ChecksTheNewChannelsAndHoldsZeroVelocity) {
  const auto dev = model::load_device("youbot-planar");
  const auto& cfg = dev.config;
  Measurements m;
  m.q = posture();
  m.has_current = true;
  m.current = VecJ::Zero(3);
  m.has_wrench = true;
  const VecJ qd = VecJ::Zero(3);
  VecJ v = VecJ::Constant(3, 0.1);
  {  // A velocity command within the limits passes (the arm moving at it: no step from the
     // measured velocity); a current command (perturbation) too.
    runtime::SafetySupervisor s(cfg);
    const Command c = velocity_command(v);
    EXPECT_EQ(s.filter(m, v, c).value, c.value);
    Command cur;
    cur.mode = Command::Mode::kCurrent;
    cur.value = VecJ::Constant(3, 0.5);
    Measurements next = m;  // the next tick's frame
    next.t = m.t + cfg.control_period_s;
    EXPECT_EQ(s.filter(next, v, cur).mode, Command::Mode::kCurrent);
    EXPECT_FALSE(s.tripped());
  }
  {  // Beyond the joint-velocity limit: trips, and holds zero velocity.
    runtime::SafetySupervisor s(cfg);
    VecJ fast = v;
    fast[1] = 1.1 * cfg.safety.max_joint_velocity[1];
    const Command& out = s.filter(m, v, velocity_command(fast));
    EXPECT_TRUE(s.tripped());
    EXPECT_EQ(s.record().cause, runtime::TripCause::kVelocityCommand);
    EXPECT_EQ(out.mode, Command::Mode::kJointVelocity);
    // The stop ramps from the measured velocity (no reference was sent before) at the rate
    // limit: 0.1 rad/s less one step, down to zero and not beyond.
    VecJ expect = v - cfg.safety.max_velocity_command_rate * cfg.control_period_s;
    expect = expect.cwiseMax(0.0);
    EXPECT_TRUE(test::all_near(out.value, expect, 1e-12));
    // Latched: a good command afterwards still gets the ramp, down to zero velocity.
    for (int k = 0; k < 10; ++k) s.filter(m, qd, velocity_command(v));
    EXPECT_TRUE(test::all_near(s.filter(m, qd, velocity_command(v)).value, VecJ::Zero(3), 0.0));
  }
  {  // A NaN velocity command trips.
    runtime::SafetySupervisor s(cfg);
    VecJ bad = v;
    bad[0] = std::nan("");
    s.filter(m, qd, velocity_command(bad));
    EXPECT_EQ(s.record().cause, runtime::TripCause::kNonFiniteCommand);
  }
  {  // A NaN F/T reading trips (fail closed), on force or torque.
    for (int which = 0; which < 2; ++which) {
      runtime::SafetySupervisor s(cfg);
      Measurements bad = m;
      (which == 0 ? bad.wrench.force : bad.wrench.torque)[2] = std::nan("");
      s.filter(bad, qd, velocity_command(v));
      EXPECT_EQ(s.record().cause, runtime::TripCause::kNonFiniteMeasurement);
    }
  }
  {  // A force beyond safety.max_interaction_force_n trips.
    runtime::SafetySupervisor s(cfg);
    Measurements hard = m;
    hard.wrench.force = Eigen::Vector3d(0.0, 0.0, 1.01 * cfg.safety.max_interaction_force_n);
    s.filter(hard, qd, velocity_command(v));
    EXPECT_EQ(s.record().cause, runtime::TripCause::kInteractionForce);
  }
  {  // A torque command is the wrong mode for this drive.
    runtime::SafetySupervisor s(cfg);
    Command tq;
    tq.mode = Command::Mode::kJointTorque;
    tq.value = VecJ::Zero(3);
    s.filter(m, qd, tq);
    EXPECT_EQ(s.record().cause, runtime::TripCause::kBadCommand);
  }
}
