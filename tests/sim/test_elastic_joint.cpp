// The elastic-joint plant (Rehab-Exos eq. 7) against the two-mass closed form: with the other
// links clamped, a step of motor torque T on J4 drives the deflection d = theta_m - q of
//   d'' + (c / I_i) d' + (k / I_i) d = T / I_m,   1 / I_i = 1 / I_l + 1 / I_m,
// whose step response is d(t) = d_inf (1 - e^(-z w t) (cos(w_d t) + z / sqrt(1 - z^2) sin(w_d t)))
// with d_inf = T I_i / (I_m k), w = sqrt(k / I_i), z = c / (2 I_i w). I_l is MuJoCo's own M_44
// of the unit at that pose; the plant's friction, sensor errors and latency are switched off so
// that nothing but eq. (7) acts. Also: the torque sensor reads the spring's torque k d.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

namespace {

model::Device ideal_exos() {
  std::vector<std::string> o;
  for (const char* s :
       {"plant.friction.coulomb=[0,0,0,0]", "plant.friction.viscous=[0,0,0,0]",
        "plant.joint_torque.crosstalk_sensitivity=[0,0,0,0]",
        "plant.joint_torque.mounting_error_nm=[0,0,0,0]",
        "sensing.joint_torque.noise_std_nm=[0,0,0,0]", "sensing.latency_s=0",
        "actuation.current_loop_bandwidth_hz=[50000,50000,50000,50000]", "plant.variation.scale=0"})
    o.push_back(s);
  return model::load_device("rehab-exos", o);
}

}  // namespace

TEST(ElasticJoint, StepResponseMatchesTheTwoMassClosedForm) {
  const auto dev = ideal_exos();
  const auto& cfg = dev.config;
  sim::SimulatedRobot plant(cfg, sim::nominal_unit(dev), 1);
  VecJ q(4);
  q << 0.0, 24.8, 0.0, 89.2;
  q *= kPi / 180.0;
  for (int j = 0; j < 3; ++j) plant.clamp_link(j);
  plant.reset(q);
  // The link inertia J4 sees with the others clamped: the plant's M_44 (mass_scale 1, the
  // nominal unit: the controller's RobotModel at scale 1 is the same MJCF).
  model::RobotModel m(cfg, 1.0);
  m.update(q, VecJ::Zero(4));
  const double il = m.mass_matrix()(3, 3);
  const double im = cfg.reflected_inertia[3];
  const double k = cfg.elastic.stiffness[3], c = cfg.elastic.damping[3];
  const double ii = 1.0 / (1.0 / il + 1.0 / im);
  const double w = std::sqrt(k / ii), z = c / (2.0 * ii * w), wd = w * std::sqrt(1.0 - z * z);
  const double T = 20.0;  // [N m] step on the motor
  const double d_inf = T * ii / (im * k);
  // Hold gravity at the start (the spring carries it), then add the step.
  const VecJ g = m.gravity();
  Command cmd;
  cmd.mode = Command::Mode::kJointTorque;
  cmd.value = g;
  const double d0 = plant.truth().motor_q[3] - plant.truth().q[3];
  cmd.value[3] += T;
  const double dt = cfg.physics_timestep_s;
  double worst = 0.0;
  for (int step = 1; step <= static_cast<int>(0.06 / dt); ++step) {
    plant.write(cmd);
    plant.step();
    const double t = step * dt;
    const double d = plant.truth().motor_q[3] - plant.truth().q[3] - d0;
    const double ref =
        d_inf * (1.0 - std::exp(-z * w * t) *
                           (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) * std::sin(wd * t)));
    worst = std::max(worst, std::abs(d - ref));
  }
  // 0.06 s = 2.4 periods of the 40 Hz mode, before the link has turned far (the step also
  // accelerates it: by 0.14 s it has turned 0.05 rad and its changing gravity torque shifts the
  // deflection by ~15 %); the explicit coupling at 4 kHz stays within 2 % of the peak.
  EXPECT_LT(worst, 0.02 * 2.0 * d_inf)
      << "d_inf " << d_inf << " rad, w " << w / (2 * kPi) << " Hz, zeta " << z;
  // The sensor reads the spring's torque k (theta_m - q), to its 14-bit step.
  const auto& meas = plant.read();
  const double spring = k * (plant.truth().motor_q[3] - plant.truth().q[3]);
  EXPECT_TRUE(test::near(meas.joint_torque[3], spring, cfg.joint_torque.resolution(3)));
  EXPECT_TRUE(meas.has_joint_torque);
}

TEST(ElasticJoint, EncodersReadTheMotorAndTheSensorCarriesCrosstalk) {
  // With crosstalk on, a gravity-loaded pose reads away from the spring torque by at most the
  // sensitivity times the non-axial moment (plus the mounting error and the bias), and the
  // encoders follow the motor, not the link.
  const auto dev = model::load_device("rehab-exos");
  sim::SimulatedRobot plant(dev.config, sim::draw_unit(dev, 3), 3);
  VecJ q(4);
  q << 0.0, 24.8, 0.0, 89.2;  // the arm forward, the elbow bent: its weight loads J1 off-axis
  q *= kPi / 180.0;
  plant.reset(q);
  // Hold the pose a moment (the motors give the model's gravity; it barely moves in 10 ms).
  model::RobotModel m(dev.config, 1.0);
  m.update(q, VecJ::Zero(4));
  Command hold;
  hold.mode = Command::Mode::kJointTorque;
  hold.value = m.gravity();
  for (int k = 0; k < 40; ++k) {
    plant.write(hold);
    plant.step();
  }
  const auto& meas = plant.read();
  const auto& tr = plant.truth();
  const auto& u = plant.unit().elastic;
  bool some_crosstalk = false;
  for (int j = 0; j < 4; ++j) {
    const double spring = u.stiffness[j] * (tr.motor_q[j] - tr.q[j]);
    const double bound = u.crosstalk_sensitivity[j] * tr.non_axial_moment[j] +
                         u.mounting_error_nm[j] + std::abs(u.sensor_bias_nm[j]) +
                         6.0 * dev.config.joint_torque.noise_std_nm[j] +
                         dev.config.joint_torque.resolution(j);
    EXPECT_LE(std::abs(meas.joint_torque[j] - spring), bound) << "joint " << j;
    some_crosstalk = some_crosstalk || u.crosstalk_sensitivity[j] * tr.non_axial_moment[j] > 0.5;
    EXPECT_LE(std::abs(meas.q[j] - tr.motor_q[j]), dev.config.encoder_resolution[j]);
  }
  EXPECT_TRUE(some_crosstalk) << "the arm's weight loads the shoulder's bearings off-axis";
}
