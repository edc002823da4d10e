// The admittance controller (Fortineau 2020 Fig. 3) on the youbot-planar plant against its closed
// form: a constant vertical force F on the handle after the debias makes the handle rise at
// zd(t) = Kp F + Ki F (t - t0) (the PI of C_z), while x stays at x0; a perturbation commands
// currents tau_0 + J^T f_p for its duration and then hands back to the velocity loops.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/control/admittance.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

namespace {

/// A constant force on the handle from t_on.
class ConstantForce final : public human::Subject {
 public:
  ConstantForce(double fz, double t_on) : fz_(fz), t_on_(t_on) { f_.setZero(2); }
  void act(double t, sim::SimulatedRobot& plant) override {
    f_[1] = t >= t_on_ ? fz_ : 0.0;
    plant.set_ee_force(f_);
  }

 private:
  double fz_, t_on_;
  VecT f_;
};

struct Rig {
  model::Device dev = model::load_device("youbot-planar");
  sim::SimulatedRobot plant{dev.config, sim::draw_unit(dev, 2), 2};
  model::RobotModel model{dev.config};
  control::AdmittanceParams p = control::AdmittanceParams::from_params(dev.params, 3);
};

/// What the controller and the handle did under a constant force (run_constant_force).
struct ConstantForceRun {
  double z_velocity_reference = 0.0, z_velocity = 0.0, force_z_filtered = 0.0;
  double max_dx = 0.0, max_rest_speed = 0.0;
  bool tripped = true, debiased = false;
};

/// Runs the controller on the rig with a constant vertical force F from t_on until t_end, and a
/// 4 N, 45 ms perturbation at t_perturb when that is not negative.
ConstantForceRun run_constant_force(Rig& rig, double F, double t_on, double t_end,
                                    double t_perturb = -1.0) {
  control::AdmittanceController ctl(rig.dev.config, rig.model, rig.p);
  ConstantForce hand(F, t_on);
  rig.plant.reset(rig.p.posture);
  rig.model.update_kinematics(rig.p.posture);
  const VecT x0 = rig.model.ee_position();
  ctl.reset();
  control::Reference ref;
  ref.x = x0;
  ref.xd = ref.xdd = VecT::Zero(2);
  control::RobotState s;
  runtime::SafetySupervisor safety(rig.dev.config);
  const double T = rig.dev.config.control_period_s;
  ConstantForceRun out;
  const long k_perturb = t_perturb < 0.0 ? -1 : std::lround(t_perturb / T);
  for (int k = 0; k <= static_cast<int>(std::lround(t_end / T)); ++k) {
    const double t = k * T;
    if (k == k_perturb) ctl.perturb(4.0, 0.045);
    const Measurements& m = rig.plant.read();
    s.t = t;
    s.q = m.q;
    s.qd = rig.plant.truth().qd;
    s.meas = &m;
    rig.plant.write(safety.filter(m, s.qd, ctl.update(s, ref)));
    hand.act(rig.plant.time(), rig.plant);
    rig.plant.step();
    out.max_dx = std::max(out.max_dx, std::abs(rig.plant.truth().ee_position[0] - x0[0]));
    if (t < t_on)  // before the force: the debias, then at rest
      out.max_rest_speed = std::max(out.max_rest_speed, std::abs(rig.plant.truth().ee_velocity[1]));
  }
  out.tripped = safety.tripped();
  out.debiased = ctl.debiased();
  out.z_velocity_reference = ctl.z_velocity_reference();
  out.z_velocity = rig.plant.truth().ee_velocity[1];
  out.force_z_filtered = ctl.force_z_filtered();
  return out;
}

// The 4th-order Butterworth at 30 Hz delays the force by about 2.6 / (2 pi 30 Hz) = 14 ms.
constexpr double kFilterDelay = 0.014;

}  // namespace

TEST(Admittance, ConstantForceGivesTheVelocityOfItsPI) {
  Rig rig;
  const double F = 2.5, t_on = 0.6, t_end = 1.2;  // a rise within the joints' speed limits
  rig.p.debias_s = 0.5;
  rig.p.integral_leak = 0.0;
  const auto r = run_constant_force(rig, F, t_on, t_end);
  ASSERT_FALSE(r.tripped);
  EXPECT_TRUE(r.debiased);
  EXPECT_LT(r.max_rest_speed, 2e-3);
  // 0.6 s of force: the reference is the PI of the filtered force, zd = Kp F + Ki F (0.6 s -
  // the filter's delay); the handle follows it through the drives' velocity loops (within 15 %:
  // their lag on a ramp).
  const double expected = rig.p.kp * F + rig.p.ki * F * (t_end - t_on - kFilterDelay);
  EXPECT_TRUE(test::near(r.z_velocity_reference, expected, 0.0, 0.03));
  EXPECT_TRUE(test::near(r.z_velocity, expected, 0.0, 0.15)) << "expected " << expected;
  // The measured force the loop uses: F (the handle's inertia adds m_h a, small here).
  EXPECT_TRUE(test::near(r.force_z_filtered, F, 0.15));
  EXPECT_LT(r.max_dx, 2e-3);  // the Kx loop holds x0 while the handle rises 0.13 m
}

// With a leak a the integral term is Ki / (s + a): under a constant F it settles at Ki F / a
// with time constant 1/a instead of growing without bound (a virtual damper a / Ki in parallel
// with the virtual mass 1/Ki).
TEST(Admittance, LeakyIntegralSettlesAtKiFOverA) {
  Rig rig;
  const double F = 2.5, t_on = 0.6, t_end = 1.2;
  rig.p.debias_s = 0.5;
  rig.p.ki = 0.3;
  rig.p.integral_leak = 8.0;  // 1/a = 0.125 s: 4.7 time constants in the 0.6 s of force
  const auto r = run_constant_force(rig, F, t_on, t_end);
  ASSERT_FALSE(r.tripped);
  const double settle = 1.0 - std::exp(-rig.p.integral_leak * (t_end - t_on - kFilterDelay));
  const double expected = rig.p.kp * F + rig.p.ki * F / rig.p.integral_leak * settle;
  EXPECT_TRUE(test::near(r.z_velocity_reference, expected, 0.0, 0.03)) << "expected " << expected;
  // Not the unleaked ramp, which would be about 4 x higher by now (0.46 against 0.11 m/s).
  const double ramp = rig.p.kp * F + rig.p.ki * F * (t_end - t_on - kFilterDelay);
  EXPECT_LT(r.z_velocity_reference, 0.6 * ramp);
  EXPECT_TRUE(test::near(r.z_velocity, expected, 0.0, 0.15));
}

TEST(Admittance, PerturbationSendsTau0PlusJTransposeFThenReturnsToVelocity) {
  Rig rig;
  control::AdmittanceController ctl(rig.dev.config, rig.model, rig.p);
  rig.plant.reset(rig.p.posture);
  ctl.reset();
  control::Reference ref;
  rig.model.update_kinematics(rig.p.posture);
  ref.x = rig.model.ee_position();
  control::RobotState s;
  const double T = rig.dev.config.control_period_s;
  const int debias = static_cast<int>(std::lround(rig.p.debias_s / T)) + 50;
  Command last;
  VecJ recent[5];  // the measured currents of the last five ticks
  for (int k = 0; k < debias + 60; ++k) {
    if (k == debias) ctl.perturb(4.0, 0.04);
    const Measurements& m = rig.plant.read();
    recent[k % 5] = m.current;
    s.t = k * T;
    s.q = m.q;
    s.qd = rig.plant.truth().qd;
    s.meas = &m;
    last = ctl.update(s, ref);
    rig.plant.write(last);
    rig.plant.step();
    if (k >= debias && k < debias + 40) {
      ASSERT_EQ(last.mode, Command::Mode::kCurrent) << k;
      // tau - tau_0 = J^T (0, 4 N): the z-row of J times 4, through Kt N.
      const MatTJ& J = rig.model.jacobian();
      const VecJ tau = rig.dev.config.effort_from_current(last.value);
      EXPECT_TRUE(test::near((tau - ctl.effort()).norm(), 0.0, 1e-9));
      if (k == debias) {
        VecJ jt(3);
        for (int j = 0; j < 3; ++j) jt[j] = 4.0 * J(1, j);
        const VecJ tau0 = tau - jt;
        // tau_0 is what the drives gave just before: the mean of the five measured currents up
        // to this tick, through the datasheet Kt N.
        VecJ mean = VecJ::Zero(3);
        for (const auto& c : recent) mean += c / 5.0;
        EXPECT_TRUE(test::all_near(tau0, rig.dev.config.effort_from_current(mean), 1e-9));
        EXPECT_GT(tau0.cwiseAbs().maxCoeff(), 1.0);  // it carries gravity
      }
    }
    if (k >= debias + 40) {
      EXPECT_EQ(last.mode, Command::Mode::kJointVelocity) << k;
    }
  }
  EXPECT_FALSE(ctl.perturbing());
}

// The admittance's integral runs on through a perturbation (only the PI's output waits): after
// the pulse the reference is the one the force would have given without it. Held instead, the
// integral would come back Ki F T_p = 0.1 x 2.5 N x 45 ms = 11 mm/s short, and that deficit
// would push the handle the same way whatever the pulse's sign. What the pulse itself leaves is
// the handle's inertia beyond the sensor (m_h dv, about 0.3 mm/s through Ki) and its transient
// in the proportional path, small 0.3 s later.
TEST(Admittance, TheIntegralRunsOnThroughAPerturbation) {
  Rig rig;
  const double F = 2.5, t_on = 0.6, t_pulse = 0.9, t_end = 1.2;
  rig.p.debias_s = 0.5;
  rig.p.integral_leak = 0.0;
  const auto plain = run_constant_force(rig, F, t_on, t_end);
  const auto pulsed = run_constant_force(rig, F, t_on, t_end, t_pulse);
  ASSERT_FALSE(plain.tripped);
  ASSERT_FALSE(pulsed.tripped);
  const double held_deficit = rig.p.ki * F * 0.045;
  EXPECT_LT(std::abs(pulsed.z_velocity_reference - plain.z_velocity_reference), 0.25 * held_deficit)
      << "with the pulse " << pulsed.z_velocity_reference << ", without "
      << plain.z_velocity_reference;
}
