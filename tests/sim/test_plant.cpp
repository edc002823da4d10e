// The simulated plant against closed forms: LuGre steady state and sticking, a first-order
// current loop, saturation, encoder quantization, current noise, and the mass-friction response.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/model/device.hpp"
#include "rehab/sim/friction.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

namespace {
/// The nominal unit without the realism the closed forms below leave out: no friction ripple
/// along the travel, no warm-up drift, no cogging.
sim::PlantTruth ideal_unit(const model::Device& dev) {
  auto u = sim::nominal_unit(dev);
  u.friction_variation.ripple_amplitude.setZero();
  u.friction_variation.coulomb_warmup_drop = 0.0;
  u.friction_variation.viscous_warmup_drop = 0.0;
  u.cogging.amplitude_nm.setZero();
  return u;
}
}  // namespace

TEST(LuGre, SteadySlidingIsCoulombPlusViscousByDirection) {
  const auto dev = model::load_device("cbm-motus");
  sim::LuGreFriction f(sim::nominal_unit(dev).friction);
  const auto& p = sim::nominal_unit(dev).friction;
  for (double v : {0.05, -0.05, 0.3, -0.2}) {
    VecJ vel = VecJ::Constant(2, v);
    for (int k = 0; k < 20000; ++k) f.step(vel, 1e-3);
    for (int j = 0; j < 2; ++j) {
      const double ac = v > 0 ? 1 + p.direction_asymmetry[j] : 1 - p.direction_asymmetry[j];
      const double av =
          v > 0 ? 1 + p.viscous_direction_asymmetry[j] : 1 - p.viscous_direction_asymmetry[j];
      const double expected = ac * p.coulomb[j] * (v > 0 ? 1 : -1) + av * p.viscous[j] * v;
      EXPECT_TRUE(test::near(f.effort()[j], expected, 1e-9)) << "v = " << v << " joint " << j;
      EXPECT_TRUE(test::near(f.steady_state(j, v), expected, 1e-12));
    }
  }
}

TEST(LuGre, StribeckCurveShowsTheBreakawayPeak) {
  auto dev =
      model::load_device("cbm-motus", {"plant.friction.stribeck_ratio=[1.5,1.5]",
                                       "plant.friction.direction_asymmetry=[0.0,0.0]",
                                       "plant.friction.viscous_direction_asymmetry=[0.0,0.0]"});
  sim::LuGreFriction f(sim::nominal_unit(dev).friction);
  const double fc = sim::nominal_unit(dev).friction.coulomb[0];
  EXPECT_TRUE(test::near(f.steady_state(0, 1e-9), 1.5 * fc, 1e-6));
  EXPECT_TRUE(
      test::near(f.steady_state(0, 1.0), fc + sim::nominal_unit(dev).friction.viscous[0], 1e-9));
}

namespace {
sim::Truth push_and_wait(sim::SimulatedRobot& plant, double force_x, double seconds) {
  VecT f(2);
  f << force_x, 0.0;
  VecJ q0(2);
  q0 << -0.24, 0.0;
  plant.reset(q0);
  plant.set_ee_force(f);
  const int steps = static_cast<int>(std::lround(seconds / plant.config().physics_timestep_s));
  for (int k = 0; k < steps; ++k) plant.step();
  return plant.truth();
}
}  // namespace

TEST(SimulatedRobot, SticksBelowBreakawayWithoutCreep) {
  // Quasi-static loading of LuGre: with v > 0, dz = dx (1 - sigma0 z / g), so reaching
  // sigma0 z = F takes x = -(g / sigma0) ln(1 - F / g), and at constant F the joint stays put.
  const auto dev = model::load_device("cbm-motus");
  sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 1);
  const double g = plant.friction().breakaway(0, +1.0);
  const double F = 0.9 * g, sigma0 = sim::nominal_unit(dev).friction.bristle_stiffness[0];
  VecJ q0(2);
  q0 << -0.1, 0.0;
  plant.reset(q0);
  VecT f(2);
  const int ramp = 3000, hold = 4000;
  double d_hold = 0.0;
  for (int k = 0; k < ramp + hold; ++k) {
    f << F * std::min(1.0, (k + 1.0) / ramp), 0.0;
    plant.set_ee_force(f);
    plant.step();
    if (k == ramp + 1000) d_hold = plant.truth().q[0] - q0[0];
  }
  const double d_end = plant.truth().q[0] - q0[0];
  EXPECT_TRUE(test::near(d_hold, -(g / sigma0) * std::log(1.0 - F / g), 0.0, 0.05));
  EXPECT_TRUE(test::near(d_end, d_hold, 1e-8)) << "creep under a constant sub-breakaway force";
  // And 5 % above breakaway it slides away.
  for (int k = 0; k < 1000; ++k) {
    f << 1.05 * g, 0.0;
    plant.set_ee_force(f);
    plant.step();
  }
  EXPECT_GT(plant.truth().q[0] - q0[0], 1e-3);
}

TEST(SimulatedRobot, SlidingMassFollowsTheFirstOrderClosedForm) {
  // Above breakaway: M v' = F - Fc - Fv v, so v(t) = v_inf (1 - exp(-t Fv / M)).
  const auto dev = model::load_device("cbm-motus");
  sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 1);
  const double F = 2.6, M = 2.026;
  const double fc = plant.friction().coulomb(0, +1), fv = plant.friction().viscous(0, +1);
  const double v_inf = (F - fc) / fv;
  for (double t : {0.8, 1.6, 2.4}) {
    const auto tr = push_and_wait(plant, F, t);
    const double v = v_inf * (1.0 - std::exp(-t * fv / M));
    // Small lag from the pre-sliding phase and the Euler step.
    EXPECT_TRUE(test::near(tr.qd[0], v, 0.0, 0.02)) << "t = " << t;
  }
}

TEST(SimulatedRobot, CurrentLoopIsFirstOrderAndSaturates) {
  const auto dev = model::load_device("cbm-motus");
  sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 1);
  const double alpha = 1.0 - std::exp(-2 * kPi * dev.config.current_loop_bandwidth_hz[0] * 1e-3);
  Command cmd;
  cmd.mode = Command::Mode::kCurrent;
  cmd.value = VecJ::Constant(2, 0.1);  // below breakaway current: the robot stays put
  plant.write(cmd);
  for (int k = 1; k <= 5; ++k) {
    plant.step();
    EXPECT_TRUE(
        test::near(plant.truth().motor_current[0], 0.1 * (1 - std::pow(1 - alpha, k)), 1e-12));
  }
  cmd.value = VecJ::Constant(2, 100.0);
  plant.write(cmd);
  for (int k = 0; k < 50; ++k) plant.step();
  EXPECT_TRUE(test::near(plant.truth().motor_current[0], 5.0 / 0.19, 1e-9));  // peak torque / Kt
}

TEST(SimulatedRobot, EncoderQuantizationAndCurrentNoise) {
  const auto dev = model::load_device("cbm-motus");
  sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 7);
  VecJ q0(2);
  q0 << 0.012345678, -0.0987654;
  plant.reset(q0);
  const double res = dev.config.encoder_resolution[0];
  double sum = 0, sum2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const auto& m = plant.read();
    sum += m.current[0];
    sum2 += m.current[0] * m.current[0];
    if (k == 0) {
      for (int j = 0; j < 2; ++j) {
        EXPECT_TRUE(
            test::near(std::remainder(m.q[j], dev.config.encoder_resolution[j]), 0.0, 1e-12));
        EXPECT_LE(q0[j] - m.q[j], res);
        EXPECT_GE(q0[j] - m.q[j], 0.0);
      }
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_TRUE(test::near(mean, 0.0, 5e-4));
  // Noise 0.01 A (1 sigma) plus uniform quantization of 0.002 A: sqrt(0.01^2 + 0.002^2 / 12).
  EXPECT_TRUE(test::near(sd, std::sqrt(1e-4 + 4e-6 / 12), 0.0, 0.03));
}

TEST(SimulatedRobot, SameSeedSameNoiseOtherSeedOtherNoise) {
  const auto dev = model::load_device("cbm-motus");
  sim::SimulatedRobot a(dev.config, sim::draw_unit(dev, 3), 3),
      b(dev.config, sim::draw_unit(dev, 3), 3), c(dev.config, sim::draw_unit(dev, 4), 4);
  double diff_ab = 0, diff_ac = 0;
  for (int k = 0; k < 100; ++k) {
    const double ia = a.read().current[0], ib = b.read().current[0], ic = c.read().current[0];
    diff_ab += std::abs(ia - ib);
    diff_ac += std::abs(ia - ic);
  }
  EXPECT_EQ(diff_ab, 0.0);
  EXPECT_GT(diff_ac, 0.0);
}

TEST(SimulatedRobot, HangingMassAddsWeightAndInertiaAlongTheString) {
  const auto dev = model::load_device(
      "cbm-motus", {"plant.friction.coulomb=[0.0,0.0]", "plant.friction.viscous=[0.0,0.0]"});
  sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 1);
  VecT dir(2);
  dir << 1.0, 0.0;
  plant.attach_hanging_mass(1.0, dir);
  // Free fall of the handle + mass along x: a = m g / (M + m).
  for (int k = 0; k < 100; ++k) plant.step();
  EXPECT_TRUE(test::near(plant.truth().qdd[0], 1.0 * kGravity / (2.026 + 1.0), 0.0, 1e-6));
  EXPECT_TRUE(test::near(plant.truth().qdd[1], 0.0, 1e-12));
  VecT diag(2);
  diag << 1.0, 1.0;
  EXPECT_THROW(plant.attach_hanging_mass(1.0, diag), ConfigError);
}

// sensing.latency_s: a command step reaches the current loop exactly latency_s after it is
// written, not one physics step earlier or later.
TEST(SimulatedRobot, CommandStepActsExactlyLatencyLater) {
  for (const double latency : {0.0, 0.003, 0.01}) {
    const auto dev = model::load_device(
        "cbm-motus", {"sensing.latency_s=" + std::to_string(latency),
                      "plant.friction.coulomb=[0.0,0.0]", "plant.friction.viscous=[0.0,0.0]"});
    sim::SimulatedRobot plant(dev.config, ideal_unit(dev), 1);
    plant.reset(VecJ::Zero(2));
    Command cmd;
    cmd.mode = Command::Mode::kCurrent;
    cmd.value = VecJ::Constant(2, 1.0);
    plant.write(cmd);
    const int steps = static_cast<int>(std::lround(latency / dev.config.physics_timestep_s));
    for (int k = 0; k < steps; ++k) {
      plant.step();
      EXPECT_EQ(plant.truth().motor_current[0], 0.0) << "latency " << latency << ", step " << k;
    }
    plant.step();
    // First step of the first-order loop: i = alpha * 1 A.
    const double alpha = 1.0 - std::exp(-2.0 * kPi * dev.config.current_loop_bandwidth_hz[0] *
                                        dev.config.physics_timestep_s);
    EXPECT_NEAR(plant.truth().motor_current[0], alpha, 1e-12) << "latency " << latency;
  }
}

TEST(SimulatedRobot, LatencyMustBeWholePhysicsSteps) {
  EXPECT_THROW(model::load_device("cbm-motus", {"sensing.latency_s=0.0015"}), ConfigError);
}

// Unit-to-unit variation (plant.variation): each seed one unit of the design.
TEST(PlantUnit, TwoSeedsGiveTwoUnitsAndOneSeedTheSameUnit) {
  const auto dev = model::load_device("cbm-motus");
  const auto a = sim::draw_unit(dev, 3), b = sim::draw_unit(dev, 3), c = sim::draw_unit(dev, 4);
  EXPECT_EQ(a.body_mass, b.body_mass);
  EXPECT_EQ(a.friction.coulomb, b.friction.coulomb);
  EXPECT_EQ(a.torque_constant_factor, b.torque_constant_factor);
  EXPECT_NE(a.body_mass, c.body_mass);
  EXPECT_NE(a.friction.coulomb, c.friction.coulomb);
  EXPECT_NE(a.friction.direction_asymmetry, c.friction.direction_asymmetry);
  EXPECT_NE(a.torque_constant_factor, c.torque_constant_factor);
  EXPECT_NE(a.current_offset_a, c.current_offset_a);
  // Every draw stays inside its tolerance band (the file's half-widths).
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(std::abs(a.torque_constant_factor[j] - 1.0), 0.05);
    EXPECT_LE(std::abs(a.current_offset_a[j]), 0.01);
  }
  for (double f : a.body_mass) EXPECT_LE(std::abs(f - 1.0), 0.05);
  // The same unit runs the same physics: two robots of unit 3 with one noise seed agree bit for
  // bit; unit 4 with the same noise seed does not.
  sim::SimulatedRobot ra(dev.config, a, 9), rb(dev.config, b, 9), rc(dev.config, c, 9);
  Command cmd;
  cmd.mode = Command::Mode::kCurrent;
  cmd.value = VecJ::Constant(2, 0.8);
  for (auto* r : {&ra, &rb, &rc}) {
    r->write(cmd);
    for (int k = 0; k < 500; ++k) r->step();
  }
  EXPECT_EQ(ra.truth().q, rb.truth().q);
  EXPECT_NE(ra.truth().q, rc.truth().q);
}

TEST(PlantUnit, VariationScaleZeroIsTheNominalUnitBitForBit) {
  const auto dev = model::load_device("cbm-motus", {"plant.variation.scale=0"});
  const auto nominal = sim::nominal_unit(dev);
  for (uint64_t seed : {1u, 2u, 77u}) {
    const auto u = sim::draw_unit(dev, seed);
    EXPECT_EQ(u.body_mass, nominal.body_mass);
    EXPECT_EQ(u.body_com, nominal.body_com);
    EXPECT_EQ(u.body_inertia, nominal.body_inertia);
    EXPECT_EQ(u.rotor_inertia_factor, nominal.rotor_inertia_factor);
    EXPECT_EQ(u.torque_constant_factor, nominal.torque_constant_factor);
    EXPECT_EQ(u.current_offset_a, nominal.current_offset_a);
    EXPECT_EQ(u.friction.coulomb, nominal.friction.coulomb);
    EXPECT_EQ(u.friction.direction_asymmetry, nominal.friction.direction_asymmetry);
    EXPECT_EQ(u.friction.viscous, nominal.friction.viscous);
    EXPECT_EQ(u.friction_variation.ripple_phase, nominal.friction_variation.ripple_phase);
    EXPECT_EQ(u.cogging.phase, nominal.cogging.phase);
    // The file's values, exactly.
    EXPECT_EQ(u.friction.coulomb[0], 2.02);
    EXPECT_EQ(u.torque_constant_factor[1], 1.0);
  }
  // And the physics: a drawn unit at scale 0 and the nominal unit step identically.
  sim::SimulatedRobot a(dev.config, sim::draw_unit(dev, 5), 2), b(dev.config, nominal, 2);
  Command cmd;
  cmd.mode = Command::Mode::kCurrent;
  cmd.value = VecJ::Constant(2, -0.7);
  a.write(cmd);
  b.write(cmd);
  for (int k = 0; k < 800; ++k) {
    a.step();
    b.step();
  }
  EXPECT_EQ(a.truth().q, b.truth().q);
  EXPECT_EQ(a.read().current, b.read().current);
}

TEST(PlantUnit, KtFactorScalesTheForceAndTheOffsetShiftsTheCurrentReading) {
  // Against the ideal nominal unit: a unit with Kt x 1.04 makes 4 % more force from the same
  // current, and its current sensor reads the offset at zero current.
  const auto dev = model::load_device("cbm-motus");
  auto u = ideal_unit(dev);
  auto v = u;
  v.torque_constant_factor[0] = 1.04;
  v.current_offset_a[1] = 0.007;
  sim::SimulatedRobot a(dev.config, u, 1), b(dev.config, v, 1);
  Command cmd;
  cmd.mode = Command::Mode::kCurrent;
  cmd.value = VecJ::Zero(2);
  cmd.value[0] = 1.0;
  a.write(cmd);
  b.write(cmd);
  for (int k = 0; k < 50; ++k) {  // the 400 Hz loop settles (e^-(2 pi 400 0.05) ~ 0)
    a.step();
    b.step();
  }
  EXPECT_TRUE(test::near(b.truth().actuator_effort[0], 1.04 * a.truth().actuator_effort[0], 1e-9));
  // Zero current on axis 1: the reading is noise plus the offset, quantized to 2 mA.
  double sum_a = 0, sum_b = 0;
  for (int k = 0; k < 2000; ++k) {
    a.step();
    b.step();
    sum_a += a.read().current[1];
    sum_b += b.read().current[1];
  }
  EXPECT_NEAR((sum_b - sum_a) / 2000, 0.007, 0.002);
}
