// TTI-Exo building blocks against closed forms: the DOB on a pure inertia (first-order lag of
// eq. 6-7), full dynamics compensation leaving J_m q'' = T_inp (eq. 5), the wearer's closed-form
// arm dynamics against MuJoCo, the ramp fit on synthetic data, eq. (9)-(12) sign logic, and the
// real-time path of the joint controller.
#include <gtest/gtest.h>

#include <cmath>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/control/joint_control.hpp"
#include "rehab/estimation/disturbance_observer.hpp"
#include "rehab/human/wearer.hpp"
#include "rehab/identification/ramp_friction.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/mujoco_util.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

TEST(DisturbanceObserver, RecoversATorqueStepOnAPureInertiaWithItsFirstOrderLag) {
  // J q'' = u + d, u held over each period (ZOH) and integrated exactly; d steps at t_s.
  const double J = 0.215, T = 1e-3, f_hz = 20.0, d = 1.7;
  const int ks = 200;
  estimation::DisturbanceObserver dob;
  VecJ jm(1);
  jm << J;
  dob.reset(jm, f_hz, T);
  double q = 0.0, v = 0.0;
  VecJ u_prev = VecJ::Zero(1), qv(1);
  double max_dev = 0.0;
  for (int k = 0; k < 1500; ++k) {
    qv << q;
    const double est = dob.update(qv, u_prev)[0];
    // Closed form: d (1 - exp(-w (t - t_s - T/2))). The second difference centres the step
    // 1.5 periods back, and the exactly discretized filter responds within its tick (its
    // step response is (1 - a)^(n+1) = exp(-w (n + 1) T)): net delay T/2.
    const double tau = (k - ks - 0.5) * T;
    const double expected = tau > 0 ? d * (1.0 - std::exp(-2.0 * kPi * f_hz * tau)) : 0.0;
    if (k > 3) max_dev = std::max(max_dev, std::abs(est - expected));
    if (k > 1000) {
      EXPECT_TRUE(test::near(est, d, 1e-9 * d));
    }
    const double u = 0.8 * std::sin(3.0 * k * T) + 0.3;  // any input cancels exactly
    const double a = (u + (k >= ks ? d : 0.0)) / J;
    q += v * T + 0.5 * a * T * T;
    v += a * T;
    u_prev << u;
  }
  // Only the half-weighted first sample departs from the closed form (a d / 2 at most).
  EXPECT_LT(max_dev, 0.07 * d);
}

namespace {
model::Device tti() {
  return model::load_device("tti-exo");
}
}  // namespace

TEST(DynamicsCompensation, FullCompensationOfTheModelPlantLeavesJmQddEqualsTinp) {
  const auto dev = tti();
  const auto& cfg = dev.config;
  // The plant is the controller's own model (same mass scale, MuJoCo forward dynamics).
  auto m = model::build_device_model(cfg, cfg.model_mass_scale);
  model::MjDataPtr d(mj_makeData(m.get()));
  model::RobotModel rm(cfg);
  control::DynamicsCompensation comp(rm, cfg.reflected_inertia);
  const double qs[3][4] = {{0.3, 0.9, 0.5, -0.7}, {1.2, 0.2, -1.0, 2.0}, {-0.1, 1.8, 0.0, 0.3}};
  for (const auto& c : qs) {
    VecJ q(2), qd(2), tinp(2);
    q << c[0], c[1];
    qd << c[2], c[3];
    tinp << 1.3, -0.6;
    // Eq. (5): J_m q'' = T_inp; the compensation is evaluated at that acceleration.
    const VecJ a = tinp.cwiseQuotient(cfg.reflected_inertia);
    comp.compute(q, qd, a);
    const VecJ tcmd = tinp + comp.inertia() + comp.coriolis() + comp.gravity();
    for (int j = 0; j < 2; ++j) {
      d->qpos[j] = q[j];
      d->qvel[j] = qd[j];
      d->qfrc_applied[j] = tcmd[j];
      d->ctrl[j] = 0.0;
    }
    mj_forward(m.get(), d.get());
    for (int j = 0; j < 2; ++j)
      EXPECT_TRUE(test::near(cfg.reflected_inertia[j] * d->qacc[j], tinp[j], 1e-9)) << j;
  }
}

TEST(Wearer, ClosedFormArmDynamicsMatchMuJoCoWithTheSegmentsStrapped) {
  auto dev = tti();
  auto cfg = dev.config;
  // The arm alone: exoskeleton masses negligible, no rotor inertia, no friction.
  auto unit = sim::nominal_unit(dev);
  unit.mass_scale = 1e-9;
  cfg.rotor_inertia.setZero();
  cfg.reflected_inertia.setZero();
  unit.friction.coulomb.setZero();
  unit.friction.viscous.setZero();
  cfg.current_loop_bandwidth_hz.setConstant(2, 1e6);
  sim::SimulatedRobot plant(cfg, unit, 1);
  human::Wearer w(human::WearerParams::from_params(dev.params, cfg), 3);
  w.attach(plant);
  human::TwoLinkArm arm = w.arm();
  arm.add_point_mass_lower(2.0, 0.275);  // and a 2 kg dumbbell at the hand
  plant.add_body_mass(1, 2.0, plant.ee_site_local(), Eigen::Vector3d::Zero());
  VecJ q(2), tau(2);
  q << 0.7, 1.1;
  plant.reset(q);
  tau << 4.0, -1.5;
  plant.set_external_joint_effort(tau);
  plant.step();  // from rest: qacc of this step solves M qdd + G = tau
  const VecJ lhs = arm.inverse_dynamics(q, VecJ::Zero(2), plant.truth().qdd);
  EXPECT_TRUE(test::all_near(lhs, tau, 1e-6));
}

TEST(RampFriction, FitRecoversSyntheticStictionViscousStribeckAndGravityError) {
  std::vector<identification::RampSample> s;
  const double kappa = -0.04;
  for (double v : {0.02, 0.04, 0.07, 0.1, 0.2, 0.4, 0.7, 1.0, 1.5, 2.0}) {
    for (double dir : {1.0, -1.0}) {
      for (int i = 0; i < 20; ++i) {
        const double g = 3.0 * std::sin(0.1 + 0.05 * i + (dir > 0 ? 0 : 0.3));
        const double vv = dir * v;
        const double fr = dir > 0 ? 0.368 + 0.2 * std::exp(-std::pow(v / 0.05, 2)) + 0.067 * v
                                  : -(0.236 + 0.1 * std::exp(-std::pow(v / 0.05, 2))) + 0.056 * vv;
        s.push_back({vv, fr + kappa * g, g});
      }
    }
  }
  const auto f = identification::fit_ramp_friction(s);
  EXPECT_TRUE(test::near(f.stiction_pos, 0.368, 1e-6));
  EXPECT_TRUE(test::near(f.viscous_pos, 0.067, 1e-6));
  EXPECT_TRUE(test::near(f.stiction_neg, 0.236, 1e-6));
  EXPECT_TRUE(test::near(f.viscous_neg, 0.056, 1e-6));
  EXPECT_TRUE(test::near(f.gravity_error, kappa, 1e-6));
}

TEST(IdentifiedFriction, SignLogicOfEq11And12AndZeroVelocity) {
  auto f = identification::IdentifiedFriction::zero(1);
  f.stiction_pos << 0.368;
  f.viscous_pos << 0.067;
  f.stiction_neg << 0.236;
  f.viscous_neg << 0.056;
  EXPECT_DOUBLE_EQ(f.torque(0, 2.0, 0.01), 0.368 + 0.067 * 2.0);      // mu1 = 1
  EXPECT_DOUBLE_EQ(f.torque(0, -2.0, 0.01), -(0.236 + 0.056 * 2.0));  // mu2 = 1
  EXPECT_DOUBLE_EQ(f.torque(0, 0.0, 0.01), 0.0);                      // lambda = 0
  EXPECT_DOUBLE_EQ(f.torque(0, 0.005, 0.01), 0.0);                    // inside the dead band
  EXPECT_DOUBLE_EQ(f.torque(0, std::nan(""), 0.01), 0.0);
  EXPECT_NEAR(f.torque(0, 0.015, 0.01), 0.5 * (0.368 + 0.067 * 0.015), 1e-12);  // ramp
}

/// What a joint controller's update reads: both joints at q moving at qd (measured), a
/// joint-space reference to q_ref at rest. Built in place (the state points at the measurement).
struct JointTick {
  Measurements meas;
  control::RobotState s;
  control::Reference r;
  JointTick(double q, double qd, double q_ref) {
    meas.q.setConstant(2, q);
    s.q = meas.q;
    s.qd.setConstant(2, qd);
    s.meas = &meas;
    r.joint_space = true;
    r.q.setConstant(2, q_ref);
    r.qd.setZero(2);
    r.qdd.setZero(2);
    r.x.setZero(2);
    r.xd.setZero(2);
    r.xdd.setZero(2);
  }
  JointTick(const JointTick&) = delete;
};

TEST(JointController, UpdateDoesNotAllocate) {
  const auto dev = tti();
  model::RobotModel rm(dev.config);
  auto o = control::JointControlOptions::from_params(dev.params, 2);
  o.dob_feedback = true;
  human::TwoLinkArm arm = human::WearerParams::from_params(dev.params, dev.config).nominal_arm();
  control::JointController ctl(rm, dev.config.reflected_inertia,
                               identification::IdentifiedFriction::zero(2), o);
  ctl.compensation().set_segments(&arm, false);
  ctl.compensation().set_tip_load(2.0);
  ctl.reserve(100);
  ctl.reset();
  JointTick tick(0.5, 0.1, 0.6);
  auto& [meas, s, r] = tick;
  const long n = test::count_allocations([&] {
    for (int k = 0; k < 50; ++k) {
      s.t = k * 1e-3;
      ctl.update(s, r);
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(ActuatorMap, CalibratedGainDividesTheCommandAndTheLimitStaysTheDatasheets) {
  const auto dev = tti();
  control::ActuatorMap map(dev.config);
  const VecJ limit = map.effort_limit();
  VecJ gain(2);
  gain << 0.9, 1.1;
  map.set_torque_gain(gain);
  Command cmd;
  VecJ effort(2);
  effort << 10.0, -10.0;
  map.to_command(effort, cmd);
  // The drive delivers gain x the datasheet torque of the command: command = effort / gain.
  EXPECT_DOUBLE_EQ(cmd.value[0], 10.0 / 0.9);
  EXPECT_DOUBLE_EQ(cmd.value[1], -10.0 / 1.1);
  // Saturation is on the command the supervisor judges (datasheet torque), not on the effort.
  // (The slew limit restarted at the effort asked for, so that only the effort limit acts.)
  effort << 0.99 * limit[0], -10.0 * limit[1];
  map.reset_rate_limit(effort);
  map.to_command(effort, cmd);
  EXPECT_DOUBLE_EQ(cmd.value[0], limit[0]);
  EXPECT_DOUBLE_EQ(cmd.value[1], -limit[1]);
  effort << std::nan(""), 0.0;
  map.to_command(effort, cmd);
  EXPECT_TRUE(std::isnan(cmd.value[0]));  // left for the supervisor to trip on
  for (double bad : {std::nan(""), 0.0, -1.0, 2.5}) {
    gain << 1.0, bad;
    EXPECT_THROW(map.set_torque_gain(gain), std::invalid_argument) << bad;
  }
  EXPECT_THROW(map.set_torque_gain(VecJ::Ones(3)), std::invalid_argument);
}

TEST(JointController, PidIntegralDoesNotWindUpWhileTheCommandIsSaturated) {
  // PID alone (no model terms, no DOB) against a 1.9 N m command limit (trip level 2 N m x 0.95):
  // a 0.5 rad error saturates the command; while it does the integral must not grow, so that
  // once the error is gone the command is zero at once (k_i x the wound-up integral otherwise:
  // 5400 N m/(rad s) x 0.5 rad x 0.1 s = 270 N m, the wrong way after an overshoot).
  const auto dev = model::load_device("tti-exo", {"safety.max_torque_nm=2"});
  model::RobotModel rm(dev.config);
  auto o = control::JointControlOptions::from_params(dev.params, 2);
  o.input = control::JointControlOptions::Input::kPid;
  o.inertia = o.coriolis = o.gravity = o.friction = false;
  o.dob_feedback = false;
  control::JointController ctl(rm, dev.config.reflected_inertia,
                               identification::IdentifiedFriction::zero(2), o);
  ctl.reset();
  const double limit = control::ActuatorMap(dev.config).effort_limit()[0];
  ASSERT_NEAR(limit, 1.9, 1e-12);
  JointTick tick(0.5, 0.0, 1.0);
  auto& [meas, s, r] = tick;
  for (int k = 0; k < 100; ++k) {
    s.t = k * 1e-3;
    const auto& cmd = ctl.update(s, r);
    EXPECT_DOUBLE_EQ(cmd.value[0], limit);
  }
  r.q = s.q;
  s.t = 0.1;
  const auto& cmd = ctl.update(s, r);
  EXPECT_NEAR(cmd.value[0], 0.0, 1e-9);
  EXPECT_NEAR(cmd.value[1], 0.0, 1e-9);
}
