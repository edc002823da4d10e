// The safety supervisor fails closed and latches (Zollo 2011 sec. 6.2).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../test_util.hpp"
#include "rehab/control/impedance.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/task/runner.hpp"

using namespace rehab;

namespace {

struct Fixture {
  model::Device dev = model::load_device("cbm-motus");
  runtime::SafetySupervisor safety{dev.config};
  Measurements meas;
  VecJ qd = VecJ::Zero(2);
  Command cmd;
  Fixture() {
    meas.q = VecJ::Zero(2);
    meas.current = VecJ::Zero(2);
    meas.has_current = true;
    cmd.mode = Command::Mode::kCurrent;
    cmd.value = VecJ::Constant(2, 0.5);
  }
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// `cfg` with its rate-of-change limit far above any step: judges the effort limit alone.
model::DeviceConfig without_rate_limit(model::DeviceConfig cfg) {
  cfg.safety.max_effort_rate.setConstant(1e12);
  return cfg;
}

}  // namespace

TEST(Safety, PassesAValidCommandUnchanged) {
  Fixture f;
  const Command& out = f.safety.filter(f.meas, f.qd, f.cmd);
  EXPECT_FALSE(f.safety.tripped());
  EXPECT_TRUE(test::all_near(out.value, f.cmd.value, 0.0));
}

TEST(Safety, NaNAnywhereTripsInTheSameTick) {
  for (int which = 0; which < 4; ++which) {
    Fixture f;
    if (which == 0) f.meas.q[1] = kNaN;
    if (which == 1) f.meas.current[0] = kNaN;
    if (which == 2) f.qd[0] = kNaN;
    if (which == 3) f.cmd.value[1] = kNaN;
    const Command& out = f.safety.filter(f.meas, f.qd, f.cmd);
    EXPECT_TRUE(f.safety.tripped()) << which;
    EXPECT_TRUE(test::all_near(out.value, VecJ::Zero(2), 0.0));
  }
}

TEST(Safety, NonFiniteJointTorqueReadingOrTimeTrips) {
  // The elastic-joint arm's torque sensors are measurements like the encoders: a NaN reading
  // or a NaN time stamp stops it in that tick, a finite one passes.
  const auto dev = model::load_device("rehab-exos");
  for (int which = 0; which < 4; ++which) {
    runtime::SafetySupervisor safety(dev.config);
    Measurements meas;
    meas.q = VecJ::Constant(4, 0.5);  // within every joint's range
    meas.has_joint_torque = true;
    meas.joint_torque = VecJ::Constant(4, 2.0);
    Command cmd;
    cmd.mode = Command::Mode::kJointTorque;
    cmd.value = VecJ::Constant(4, 1.0);
    if (which == 1) meas.joint_torque[3] = kNaN;
    if (which == 2) meas.joint_torque[0] = -std::numeric_limits<double>::infinity();
    if (which == 3) meas.t = kNaN;
    const Command& out = safety.filter(meas, VecJ::Zero(4), cmd);
    EXPECT_EQ(safety.tripped(), which != 0) << which;
    if (which != 0) {
      EXPECT_EQ(safety.record().cause, runtime::TripCause::kNonFiniteMeasurement) << which;
      // The damped stop at rest: the arm's weight held (the nominal model's g(q)).
      model::RobotModel model(dev.config);
      model.update(meas.q, VecJ::Zero(4));
      EXPECT_TRUE(test::all_near(out.value, model.gravity(), 1e-9)) << which;
      EXPECT_GT(model.gravity().cwiseAbs().maxCoeff(), 1.0);
    }
  }
  // A reading of the wrong length is refused as well.
  runtime::SafetySupervisor safety(dev.config);
  Measurements meas;
  meas.q = VecJ::Constant(4, 0.5);
  meas.has_joint_torque = true;
  meas.joint_torque = VecJ::Zero(3);
  Command cmd;
  cmd.mode = Command::Mode::kJointTorque;
  cmd.value = VecJ::Zero(4);
  safety.filter(meas, VecJ::Zero(4), cmd);
  EXPECT_EQ(safety.record().cause, runtime::TripCause::kBadCommand);
}

TEST(Safety, InfinityAndLimitsTrip) {
  Fixture a;
  a.meas.q[0] = std::numeric_limits<double>::infinity();
  a.safety.filter(a.meas, a.qd, a.cmd);
  EXPECT_EQ(a.safety.record().cause, runtime::TripCause::kNonFiniteMeasurement);

  Fixture b;
  b.meas.q[1] = 0.26;  // workspace is +-0.25 m
  b.safety.filter(b.meas, b.qd, b.cmd);
  EXPECT_EQ(b.safety.record().cause, runtime::TripCause::kJointPosition);
  EXPECT_EQ(b.safety.record().joint, 1);

  Fixture c;
  c.qd[0] = -1.01;  // 1 m/s limit
  c.safety.filter(c.meas, c.qd, c.cmd);
  EXPECT_EQ(c.safety.record().cause, runtime::TripCause::kJointVelocity);

  // Effort: 50 N = Kt I / R -> I = 50 * 0.025 / 0.19 = 6.58 A (each a first command: its step
  // from zero, 49 N in one 10 ms tick, is within safety.max_effort_rate).
  Fixture d;
  runtime::SafetySupervisor effort_only(without_rate_limit(d.dev.config));
  d.cmd.value[0] = 6.5;
  effort_only.filter(d.meas, d.qd, d.cmd);
  EXPECT_FALSE(effort_only.tripped());
  d.cmd.value[0] = -6.7;
  d.meas.t += d.dev.config.control_period_s;
  effort_only.filter(d.meas, d.qd, d.cmd);
  EXPECT_EQ(effort_only.record().cause, runtime::TripCause::kEffort);
  EXPECT_NE(effort_only.record().describe(d.dev.config).find("safety.max_force_n"),
            std::string::npos);
}

TEST(Safety, TripLatchesUntilReset) {
  Fixture f;
  f.cmd.value[0] = kNaN;
  f.safety.filter(f.meas, f.qd, f.cmd);
  f.cmd.value[0] = 0.5;
  for (int k = 0; k < 10; ++k) {
    const Command& out = f.safety.filter(f.meas, f.qd, f.cmd);
    EXPECT_TRUE(test::all_near(out.value, VecJ::Zero(2), 0.0));
  }
  EXPECT_EQ(f.safety.record().cause, runtime::TripCause::kNonFiniteCommand);  // first cause kept
  f.safety.reset();
  EXPECT_TRUE(test::all_near(f.safety.filter(f.meas, f.qd, f.cmd).value, f.cmd.value, 0.0));
}

TEST(Safety, NaNInjectedIntoAMeasurementStopsTheEpisodeInThatTick) {
  const auto dev = model::load_device("cbm-motus");
  model::RobotModel model(dev.config);
  model::RobotModel log_model(dev.config);
  const auto gains = control::TaskGains::from_params(dev.params, 2);
  control::NoForce none(2);
  control::ImpedanceController ctrl(model, gains, dev.config.model_friction, none);
  task::ClockExercise clock(task::ClockParams::from_params(dev.params, 2));
  sim::SimulatedRobot plant(dev.config, sim::draw_unit(dev, 1), 1);
  runtime::SafetySupervisor safety(dev.config);
  task::EpisodeOptions opt;
  opt.corrupt_measurement = [](Measurements& m) {
    if (std::abs(m.t - 1.0) < 1e-9) m.q[0] = kNaN;
  };
  const auto res = task::run_episode(plant, log_model, ctrl, clock, safety, nullptr, opt);
  EXPECT_FALSE(res.completed);
  EXPECT_EQ(res.trip.cause, runtime::TripCause::kNonFiniteMeasurement);
  EXPECT_TRUE(test::near(res.trip.t, 1.0, 1e-9));
  // The tick that saw the NaN is the last logged one, and its command is zero.
  const size_t last = res.log.rows() - 1;
  EXPECT_TRUE(test::near(res.log.at(last, res.col_t), 1.0, 1e-9));
  EXPECT_EQ(res.log.at(last, res.log.find("i_cmd_x")), 0.0);
  EXPECT_EQ(res.log.at(last, res.log.find("i_cmd_y")), 0.0);
  EXPECT_EQ(res.log.at(last, res.log.find("safety_ok")), 0.0);
  EXPECT_EQ(res.log.at(last - 1, res.log.find("safety_ok")), 1.0);
}

namespace {

/// A tick that passes every check on `cfg`: mid-range positions, at rest, zero command.
struct Tick {
  Measurements meas;
  VecJ qd;
  Command cmd;
  explicit Tick(const model::DeviceConfig& cfg) {
    const int n = cfg.dofs;
    meas.q = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
    meas.has_current = true;
    meas.current = VecJ::Zero(n);
    meas.has_joint_torque = true;
    meas.joint_torque = VecJ::Zero(n);
    meas.has_wrench = true;
    meas.wrench.force.setZero();
    meas.wrench.torque.setZero();
    qd = VecJ::Zero(n);
    cmd.mode = cfg.native_command_mode();
    cmd.value = VecJ::Zero(n);
  }
};

/// Whether one tick with `edit` applied trips a fresh supervisor of `cfg`.
template <typename Edit>
bool trips(const model::DeviceConfig& cfg, Edit&& edit) {
  runtime::SafetySupervisor safety(cfg);
  Tick t(cfg);
  edit(t);
  safety.filter(t.meas, t.qd, t.cmd);
  return safety.tripped();
}

}  // namespace

TEST(Safety, EveryLimitTripsJustAboveItAndNotAtIt) {
  // Each limit of each built-in device at limit - e, limit and limit + e (e relative, 1e-9): the
  // supervisor passes the first two and trips on the third, in that tick.
  for (const char* name : {"cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"}) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    const auto& lim = cfg.safety;
    auto at = [](double limit, int side) {  // side -1, 0, +1
      return limit + side * 1e-9 * std::max(1.0, std::abs(limit));
    };
    for (int side : {-1, 0, 1}) {
      const bool expect = side > 0;
      for (int j = 0; j < cfg.dofs; ++j) {
        EXPECT_EQ(trips(cfg, [&](Tick& t) { t.meas.q[j] = at(lim.joint_position_max[j], side); }),
                  expect)
            << name << " q_max joint " << j << " side " << side;
        EXPECT_EQ(trips(cfg, [&](Tick& t) { t.meas.q[j] = -at(-lim.joint_position_min[j], side); }),
                  expect)
            << name << " q_min joint " << j << " side " << side;
        // (A velocity drive's reference follows the measured velocity: no step to judge.)
        const bool velocity_drive = cfg.native_command_mode() == Command::Mode::kJointVelocity;
        EXPECT_EQ(trips(cfg,
                        [&](Tick& t) {
                          t.qd[j] = -at(lim.max_joint_velocity[j], side);
                          if (velocity_drive && side <= 0) t.cmd.value[j] = t.qd[j];
                        }),
                  expect)
            << name << " velocity joint " << j << " side " << side;
        if (cfg.native_command_mode() == Command::Mode::kJointVelocity) {
          // The speed limit on the reference, reached from a measured velocity just below it
          // (the rate check out of the way: no step).
          EXPECT_EQ(trips(cfg,
                          [&](Tick& t) {
                            t.cmd.value[j] = at(lim.max_joint_velocity[j], side);
                            t.qd[j] = lim.max_joint_velocity[j] * (1.0 - 1e-6);
                          }),
                    expect)
              << name << " velocity command joint " << j << " side " << side;
          // The reference's rate: a first step of exactly max_velocity_command_rate x T from
          // the measured zero velocity.
          const double step = lim.max_velocity_command_rate[j] * cfg.control_period_s;
          EXPECT_EQ(trips(cfg, [&](Tick& t) { t.cmd.value[j] = -at(step, side); }), expect)
              << name << " velocity command rate joint " << j << " side " << side;
          // The drive's measured current: its effort at the effort limit.
          const double per = cfg.torque_constant[j] * cfg.transmission_ratio[j];
          double limit = cfg.effort_trip_level()[j] / per;
          while (limit * per > cfg.effort_trip_level()[j]) limit = std::nextafter(limit, 0.0);
          EXPECT_EQ(trips(cfg,
                          [&](Tick& t) {
                            t.meas.has_current = true;
                            t.meas.current = VecJ::Zero(cfg.dofs);
                            t.meas.current[j] = at(limit, side);
                          }),
                    expect)
              << name << " measured effort joint " << j << " side " << side;
        } else {
          // The command that asks for exactly the effort limit: a current for current drives.
          const double per = cfg.native_command_mode() == Command::Mode::kJointTorque
                                 ? 1.0
                                 : cfg.torque_constant[j] * cfg.transmission_ratio[j];
          double limit = cfg.effort_trip_level()[j] / per;
          // "At the limit" within rounding: the largest command whose effort is not above it.
          while (limit * per > cfg.effort_trip_level()[j]) limit = std::nextafter(limit, 0.0);
          // The effort limit alone (the rate check out of the way).
          EXPECT_EQ(
              trips(without_rate_limit(cfg), [&](Tick& t) { t.cmd.value[j] = at(limit, side); }),
              expect)
              << name << " effort joint " << j << " side " << side;
          // The rate of change: a first step of exactly max_effort_rate x T from the measured
          // zero (judged by the datasheet effort of the command).
          double step = lim.max_effort_rate[j] * cfg.control_period_s / per;
          while (step * per > lim.max_effort_rate[j] * cfg.control_period_s)
            step = std::nextafter(step, 0.0);
          EXPECT_EQ(trips(cfg, [&](Tick& t) { t.cmd.value[j] = -at(step, side); }), expect)
              << name << " effort rate joint " << j << " side " << side;
        }
      }
      if (lim.max_interaction_force_n > 0.0) {
        EXPECT_EQ(trips(cfg,
                        [&](Tick& t) {
                          t.meas.wrench.force << 0.0, 0.0, at(lim.max_interaction_force_n, side);
                        }),
                  expect)
            << name << " interaction force side " << side;
      }
    }
  }
}
