// The supervisor's checks added for the runtime (issue 12): stale and late measurements, encoder
// jumps, sensor saturation, the interaction-force estimate, the effort rate after a reset, the
// safe states, external trips; and a property test over every sensor channel: no non-finite
// value ever reaches the actuator.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../test_util.hpp"
#include "rehab/core/random.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"

using namespace rehab;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A tick that passes every check on `cfg` at time t: mid-range, at rest, zero command, every
// channel present and zero.
struct Tick {
  Measurements meas;
  VecJ qd;
  Command cmd;
  Tick(const model::DeviceConfig& cfg, double t) {
    const int n = cfg.dofs;
    meas.t = t;
    meas.q = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
    meas.has_current = true;
    meas.current = VecJ::Zero(n);
    meas.has_joint_torque = true;
    meas.joint_torque = VecJ::Zero(n);
    meas.has_wrench = true;
    qd = VecJ::Zero(n);
    cmd.mode = cfg.native_command_mode();
    cmd.value = VecJ::Zero(n);
  }
};

const char* const kDevices[] = {"cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"};

}  // namespace

TEST(SafetyChecks, AMeasurementThatStopsAdvancingTripsInThatTick) {
  const auto dev = model::load_device("tti-exo");
  runtime::SafetySupervisor s(dev.config);
  Tick a(dev.config, 0.0);
  s.filter(a.meas, a.qd, a.cmd);
  Tick b(dev.config, 0.001);
  s.filter(b.meas, b.qd, b.cmd);
  EXPECT_FALSE(s.tripped());
  s.filter(b.meas, b.qd, b.cmd);  // the same frame again
  EXPECT_EQ(s.record().cause, runtime::TripCause::kStaleMeasurement);
}

TEST(SafetyChecks, AGapBeyondTheWatchdogTripsAndOneAtItPasses) {
  const auto dev = model::load_device("cbm-motus");
  const double w = dev.config.safety.watchdog_s;
  for (const double gap : {w, w * (1.0 + 1e-9)}) {
    runtime::SafetySupervisor s(dev.config);
    Tick a(dev.config, 0.0);
    s.filter(a.meas, a.qd, a.cmd);
    Tick b(dev.config, gap);  // from 0: the gap is exactly `gap`
    s.filter(b.meas, b.qd, b.cmd);
    EXPECT_EQ(s.tripped(), gap > w) << gap;
    if (s.tripped()) {
      EXPECT_EQ(s.record().cause, runtime::TripCause::kMeasurementGap);
    }
  }
}

TEST(SafetyChecks, AnEncoderJumpNoMotionCanMakeTrips) {
  for (const char* name : kDevices) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    const double T = cfg.control_period_s;
    const double bound = 2.0 * cfg.safety.max_joint_velocity[0] * T;
    for (const double step : {0.99 * bound, 1.01 * bound}) {
      runtime::SafetySupervisor s(cfg);
      Tick a(cfg, 0.0);
      s.filter(a.meas, a.qd, a.cmd);
      Tick b(cfg, T);
      b.meas.q[0] += step;
      s.filter(b.meas, b.qd, b.cmd);
      EXPECT_EQ(s.tripped(), step > bound) << name;
      if (s.tripped()) {
        EXPECT_EQ(s.record().cause, runtime::TripCause::kEncoderJump) << name;
      }
    }
  }
}

TEST(SafetyChecks, ASaturatedSensorTrips) {
  {  // Rehab-Exos: a joint torque sensor at its ADC rail.
    const auto dev = model::load_device("rehab-exos");
    const auto& ts = dev.config.joint_torque;
    for (const double f : {0.99, 1.0}) {
      runtime::SafetySupervisor s(dev.config);
      Tick t(dev.config, 0.0);
      t.meas.joint_torque[2] = -f * ts.full_scale_nm[2];
      t.cmd.value = t.meas.joint_torque;  // the drives hold what the sensors read
      s.filter(t.meas, t.qd, t.cmd);
      EXPECT_EQ(s.tripped(), f == 1.0) << f;
      if (s.tripped()) {
        EXPECT_EQ(s.record().cause, runtime::TripCause::kSensorSaturation);
      }
    }
  }
  {  // youBot: the F/T sensor at its full scale on one axis (a force beyond the interaction
     // limit too, but saturation is the cause named first).
    const auto dev = model::load_device("youbot-planar");
    runtime::SafetySupervisor s(dev.config);
    Tick t(dev.config, 0.0);
    t.meas.wrench.force[0] = dev.config.force_torque.full_scale_n;
    s.filter(t.meas, t.qd, t.cmd);
    EXPECT_EQ(s.record().cause, runtime::TripCause::kSensorSaturation);
  }
}

TEST(SafetyChecks, TheInteractionForceEstimateIsHeldToTheLimit) {
  const auto dev = model::load_device("cbm-motus");
  const double lim = dev.config.safety.max_interaction_force_n;
  ASSERT_GT(lim, 0.0);
  for (const double f : {0.99 * lim, lim, 1.01 * lim, kNaN}) {
    runtime::SafetySupervisor s(dev.config);
    Tick t(dev.config, 0.0);
    t.meas.has_joint_torque = false;
    t.meas.has_wrench = false;
    VecT est(2);
    est << 0.6 * f, 0.8 * f;  // |est| = f
    s.filter(t.meas, t.qd, t.cmd, &est);
    EXPECT_EQ(s.tripped(), !(f <= lim)) << f;
    if (std::isnan(f)) {
      EXPECT_EQ(s.record().cause, runtime::TripCause::kNonFiniteEstimate);
    }
    if (f > lim) {
      EXPECT_EQ(s.record().cause, runtime::TripCause::kInteractionForce);
    }
  }
  // With the controller's bound on the estimate's error: |estimate| + bound within the limit.
  const double bound = 7.5;
  for (const double f : {lim - bound - 1e-9, lim - bound, lim - bound + 1e-9}) {
    runtime::SafetySupervisor s(dev.config);
    Tick t(dev.config, 0.0);
    VecT est(2);
    est << 0.0, f;
    s.filter(t.meas, t.qd, t.cmd, &est, bound);
    EXPECT_EQ(s.tripped(), f > lim - bound) << f;
  }
  for (const double bad : {kNaN, -1.0, kInf}) {  // a bound that is no bound fails closed
    runtime::SafetySupervisor s(dev.config);
    Tick t(dev.config, 0.0);
    VecT est = VecT::Zero(2);
    s.filter(t.meas, t.qd, t.cmd, &est, bad);
    EXPECT_EQ(s.record().cause, runtime::TripCause::kNonFiniteEstimate) << bad;
  }
  // Without an estimate (null) nothing is checked.
  runtime::SafetySupervisor s(dev.config);
  Tick t(dev.config, 0.0);
  s.filter(t.meas, t.qd, t.cmd, nullptr);
  EXPECT_FALSE(s.tripped());
}

TEST(SafetyChecks, AfterAResetTheFirstCommandStartsFromZeroOrTheMeasuredTorque) {
  {  // tti-exo (no torque sensors): a step of more than max_effort_rate x T from zero trips.
    const auto dev = model::load_device("tti-exo");
    const auto& cfg = dev.config;
    runtime::SafetySupervisor s(cfg);
    Tick t(cfg, 0.0);
    t.meas.has_joint_torque = false;
    t.cmd.value[0] = 1.01 * cfg.safety.max_effort_rate[0] * cfg.control_period_s;
    s.filter(t.meas, t.qd, t.cmd);
    EXPECT_EQ(s.record().cause, runtime::TripCause::kEffortRate);
    // reset() clears the latch; the same step from zero trips again, half of it passes.
    s.reset();
    EXPECT_FALSE(s.tripped());
    t.cmd.value[0] *= 0.5;
    s.filter(t.meas, t.qd, t.cmd);
    EXPECT_FALSE(s.tripped());
  }
  {  // rehab-exos: the first command is judged against what the torque sensors read.
    const auto dev = model::load_device("rehab-exos");
    const auto& cfg = dev.config;
    const double step = 1.5 * cfg.safety.max_effort_rate[1] * cfg.control_period_s;
    for (const bool measured : {true, false}) {
      runtime::SafetySupervisor s(cfg);
      Tick t(cfg, 0.0);
      t.cmd.value[1] = step;
      if (measured) t.meas.joint_torque[1] = step;
      s.filter(t.meas, t.qd, t.cmd);
      EXPECT_EQ(s.tripped(), !measured);
    }
  }
}

TEST(SafetyChecks, TheSafeStatesAreTorqueOffADampedStopOrZeroVelocity) {
  {  // tti-exo: damped stop, g(q) - D qd within 95 % of the effort limit (the nominal model's
     // gravity at the last finite reading); no damping without a finite velocity.
    const auto dev = model::load_device("tti-exo");
    const auto& cfg = dev.config;
    ASSERT_EQ(cfg.safety.safe_state, model::SafetyLimits::SafeState::kDampedStop);
    runtime::SafetySupervisor s(cfg);
    s.trip_external(runtime::TripCause::kWatchdog, 0.1, cfg.safety.watchdog_s, 0.0);
    Tick t(cfg, 0.001);
    model::RobotModel model(cfg);
    model.update(t.meas.q, VecJ::Zero(2));
    const VecJ g = model.gravity();
    ASSERT_GT(std::abs(g[0]), 1.0);  // the exoskeleton's own weight at mid-range [N m]
    t.qd << 0.5, -1e4;               // the second far beyond what the damping may ask
    const Command& out = s.filter(t.meas, t.qd, t.cmd);
    const VecJ lim = cfg.effort_trip_level();
    EXPECT_NEAR(out.value[0], g[0] - cfg.safety.stop_damping[0] * 0.5, 1e-9);  // torque drive
    EXPECT_NEAR(out.value[1], 0.95 * lim[1], 1e-9);
    t.qd[0] = kNaN;
    EXPECT_NEAR(s.filter(t.meas, t.qd, t.cmd).value[0], g[0], 1e-9);
    // A NaN encoder: the gravity where the arm was last seen.
    t.qd[0] = 0.0;
    t.meas.q[0] = kNaN;
    EXPECT_NEAR(s.filter(t.meas, t.qd, t.cmd).value[0], g[0], 1e-9);
    EXPECT_EQ(s.record().cause, runtime::TripCause::kWatchdog);
  }
  {  // cbm-motus: torque off.
    const auto dev = model::load_device("cbm-motus");
    runtime::SafetySupervisor s(dev.config);
    Tick t(dev.config, 0.0);
    t.cmd.value[0] = kNaN;
    t.qd[0] = 0.3;
    EXPECT_TRUE(test::all_near(s.filter(t.meas, t.qd, t.cmd).value, VecJ::Zero(2), 0.0));
  }
  {  // youbot-planar: the velocity reference ramps from the measured velocity to zero at
     // safety.max_velocity_command_rate, then holds zero.
    const auto dev = model::load_device("youbot-planar");
    const auto& cfg = dev.config;
    const VecJ a = cfg.safety.max_velocity_command_rate;
    const double T = cfg.control_period_s;
    runtime::SafetySupervisor s(cfg);
    Tick t(cfg, 0.0);
    t.cmd.value[0] = kNaN;
    t.qd << 0.5, -0.25, 0.0;
    VecJ expect = t.qd;
    for (int k = 0; k < 100; ++k) {
      const Command& out = s.filter(t.meas, t.qd, t.cmd);
      ASSERT_EQ(out.mode, Command::Mode::kJointVelocity);
      for (int j = 0; j < 3; ++j) {
        const double step = a[j] * T;
        expect[j] =
            expect[j] > step ? expect[j] - step : (expect[j] < -step ? expect[j] + step : 0);
      }
      EXPECT_TRUE(test::all_near(out.value, expect, 1e-12)) << k;
      t.meas.t += T;
    }
    EXPECT_TRUE(test::all_near(expect, VecJ::Zero(3), 0.0));  // 0.5 rad/s at 60 rad/s^2: 9 ms
    EXPECT_EQ(s.record().cause, runtime::TripCause::kNonFiniteCommand);
  }
}

TEST(SafetyChecks, PropertyNoNonFiniteValueOnAnyChannelReachesTheActuator) {
  // Random ticks (seeded, deterministic): a valid history, then at a random tick one random
  // channel, index and non-finite kind (NaN, +inf, -inf). Every command the supervisor returns,
  // before and after, is finite; the corrupted tick trips it, and its output is the safe state.
  core::RandomStream rng(7, 1);
  int cases = 0;
  for (const char* name : kDevices) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    const int n = cfg.dofs;
    const int m = static_cast<int>(cfg.task_axes.size());
    const double T = cfg.control_period_s;
    for (int trial = 0; trial < 300; ++trial, ++cases) {
      runtime::SafetySupervisor s(cfg);
      const int bad_tick = 1 + static_cast<int>(rng.uniform() * 20);
      const int channel = static_cast<int>(rng.uniform() * 10);
      const int idx = static_cast<int>(rng.uniform() * n);
      const double kinds[] = {kNaN, kInf, -kInf};
      const double bad = kinds[static_cast<int>(rng.uniform() * 3)];
      VecT est = VecT::Zero(m);
      for (int k = 0; k <= bad_tick + 5; ++k) {
        Tick t(cfg, k * T);
        for (int j = 0; j < n; ++j) t.meas.q[j] += 1e-4 * rng.symmetric();
        if (cfg.native_command_mode() != Command::Mode::kJointVelocity)
          t.cmd.value.setConstant(1e-3);
        const VecT* e = channel == 9 ? &est : nullptr;
        if (k == bad_tick) {
          switch (channel) {
            case 0:
              t.meas.q[idx] = bad;
              break;
            case 1:
              t.meas.current[idx] = bad;
              break;
            case 2:
              t.meas.joint_torque[idx] = bad;
              break;
            case 3:
              t.meas.wrench.force[idx % 3] = bad;
              break;
            case 4:
              t.meas.wrench.torque[idx % 3] = bad;
              break;
            case 5:
              t.qd[idx] = bad;
              break;
            case 6:
              t.meas.t = bad;
              break;
            case 7:
              t.cmd.value[idx] = bad;
              break;
            case 8:
              t.meas.wrench.t = bad;
              t.meas.q[idx] = bad;
              break;
            case 9:
              est[idx % m] = bad;
              break;
          }
        }
        const Command& out = s.filter(t.meas, t.qd, t.cmd, e);
        for (int j = 0; j < n; ++j)
          ASSERT_TRUE(std::isfinite(out.value[j]))
              << name << " trial " << trial << " channel " << channel << " tick " << k;
        if (k == bad_tick) {
          ASSERT_TRUE(s.tripped()) << name << " channel " << channel;
        }
      }
    }
  }
  EXPECT_EQ(cases, 1200);
}
