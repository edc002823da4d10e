// The shared actuator path's slew limit (control::ActuatorMap, issue 34): every controller's
// command changes by at most kRateMargin x safety.max_effort_rate x the control period per
// tick, so a start, a step of the reference or of the gains ramps instead of tripping the
// supervisor, which stays the last line. Checked on the map alone (the exact ramp), on a
// controller's closed loop against the supervisor, and on the CLI case that used to trip.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "rehab/control/controller.hpp"
#include "rehab/control/joint_control.hpp"
#include "rehab/io/process.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"

using namespace rehab;

namespace {

/// The largest datasheet effort change per tick the map lets through on joint j [N m].
double effort_step(const model::DeviceConfig& cfg, int j) {
  return control::ActuatorMap::kRateMargin * cfg.safety.max_effort_rate[j] * cfg.control_period_s;
}

}  // namespace

TEST(ActuatorMapSlew, AStepRampsAtTheRateLimitAndArrivesExactly) {
  const auto dev = model::load_device("tti-exo");
  const auto& cfg = dev.config;
  control::ActuatorMap map(cfg);
  const VecJ per_command = cfg.effort_per_command();
  const double step0 = effort_step(cfg, 0);
  ASSERT_NEAR(step0, 18.0, 1e-9);  // 0.9 x 20 000 N m/s x 1 ms (tti-exo/device.yaml)
  // A step of 2.5 steps on joint 0 (within the effort limit), a small one on joint 1.
  const double target = 2.5 * step0;
  ASSERT_LT(target, map.effort_limit()[0]);
  VecJ effort(2), applied(2);
  effort << target, 1.0;
  Command cmd;
  const double expected[] = {step0, 2.0 * step0, target, target};
  for (int k = 0; k < 4; ++k) {
    map.to_command(effort, cmd);
    EXPECT_NEAR(cmd.value[0] * per_command[0], expected[k], 1e-9) << "tick " << k;
    EXPECT_DOUBLE_EQ(cmd.value[1], 1.0 / per_command[1]) << "tick " << k;  // never cut
    map.applied_effort(effort, applied);
    // What the drives were asked for: the ramp where it cut, the effort itself (bit for bit)
    // where it did not.
    EXPECT_NEAR(applied[0], expected[k], 1e-9) << "tick " << k;
    EXPECT_EQ(applied[1], effort[1]) << "tick " << k;
    EXPECT_EQ(map.cut_joints(), k < 2 ? 1 : 0) << "tick " << k;
  }
  // Down again, the same way: the step is symmetric.
  effort << -target, 1.0;
  map.to_command(effort, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], target - step0, 1e-9);
}

TEST(ActuatorMapSlew, ResetStartsFromTheGivenEffortAndNaNPassesThrough) {
  const auto dev = model::load_device("tti-exo");
  const auto& cfg = dev.config;
  control::ActuatorMap map(cfg);
  const VecJ per_command = cfg.effort_per_command();
  const double step0 = effort_step(cfg, 0);
  VecJ from(2), effort(2);
  from << 5.0, -5.0;
  map.reset_rate_limit(from);
  effort << 5.0 + 2.5 * step0, -5.0;
  ASSERT_LT(effort[0], map.effort_limit()[0]);
  Command cmd;
  map.to_command(effort, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], 5.0 + step0, 1e-9);
  EXPECT_NEAR(cmd.value[1] * per_command[1], -5.0, 1e-12);
  // NaN is left for the supervisor to trip on; the memory keeps the last finite command.
  const VecJ target = effort;
  effort << std::nan(""), -5.0;
  map.to_command(effort, cmd);
  EXPECT_TRUE(std::isnan(cmd.value[0]));
  map.to_command(target, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], 5.0 + 2.0 * step0, 1e-9);
  // A start beyond the command limit is taken at the limit (no such command was sent).
  from << 10.0 * map.effort_limit()[0], -5.0;
  map.reset_rate_limit(from);
  map.to_command(VecJ::Zero(2), cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], map.effort_limit()[0] - step0, 1e-9);
  effort << 5.0 + 2.5 * step0, -5.0;
  // reset_rate_limit() starts from zero effort.
  map.reset_rate_limit();
  map.to_command(effort, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], step0, 1e-9);
  // After a command of another kind (a velocity reference) an effort is no step: the
  // supervisor does not judge it as one, so the map lets it through once, then limits again.
  map.rate_limit_from_none();
  effort << 3.0 * step0, -5.0;
  map.to_command(effort, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], 3.0 * step0, 1e-9);
  effort << -3.0 * step0, -5.0;
  map.to_command(effort, cmd);
  EXPECT_NEAR(cmd.value[0] * per_command[0], 2.0 * step0, 1e-9);
}

TEST(ActuatorMapSlew, AReferenceStepAndAGainStepDoNotTripTheSupervisor) {
  // A joint PID (no model terms) whose reference jumps by 0.3 rad asks kp x 0.3 at once, many
  // times the rate limit's step; through the map the command ramps and the supervisor, fed the
  // same commands, never trips. The same law with the slew limit defeated (each tick restarted
  // at the command asked for) trips it: the check can fail.
  const auto dev = model::load_device("tti-exo");
  const auto& cfg = dev.config;
  for (const bool defeated : {false, true}) {
    model::RobotModel rm(cfg);
    auto o = control::JointControlOptions::from_params(dev.params, 2);
    o.input = control::JointControlOptions::Input::kPid;
    o.inertia = o.coriolis = o.gravity = o.friction = false;
    o.dob_feedback = false;
    control::JointController ctl(rm, cfg.reflected_inertia,
                                 identification::IdentifiedFriction::zero(2), o);
    ctl.reset();
    runtime::SafetySupervisor safety(cfg);
    safety.reset();
    Measurements meas;
    meas.q = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
    meas.current.setZero(2);
    meas.has_current = cfg.command == model::CommandInterface::kCurrent;
    VecJ qd = VecJ::Zero(2);
    control::RobotState s;
    s.q = meas.q;
    s.qd = qd;
    s.meas = &meas;
    control::Reference r;
    r.joint_space = true;
    r.q = meas.q;
    r.q[0] += 0.3;
    r.qd.setZero(2);
    r.qdd.setZero(2);
    ASSERT_GT(o.kp[0] * 0.3, 3.0 * effort_step(cfg, 0));  // the step is a real one
    bool tripped = false;
    for (int k = 0; k < 50 && !tripped; ++k) {
      s.t = meas.t = k * cfg.control_period_s;
      Command cmd = ctl.update(s, r);
      if (defeated) {  // what the command would be without the slew limit
        control::ActuatorMap raw(cfg);
        raw.rate_limit_from_none();
        raw.to_command(ctl.effort(), cmd);
      }
      safety.filter(meas, qd, cmd);
      tripped = safety.tripped();
    }
    EXPECT_EQ(tripped, defeated) << (defeated ? "without" : "with") << " the slew limit";
  }
}

TEST(ActuatorMapSlew, AssistWithTheLargestDocumentedLoadRuns) {
  // Issue 34: `assist --mode full --load-kg 9.5` (inside the documented [0, 10]) stopped at
  // t = 0 on the effort rate: the command jumped from zero to the load's torque in one tick.
  const std::vector<std::string> argv = {REHAB_CLI_PATH, "assist", "--device",
                                         "tti-exo",      "--mode", "full",
                                         "--load-kg",    "9.5",    "--json"};
  io::ProcessOptions opt;
  opt.timeout_s = 300.0;
  const auto r = io::run_process(argv, opt);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Exit 0 is the run completed without a safety stop (a stop exits 1); the wearer's effort
  // with full assistance is a small fraction of what lifting 9.5 kg alone would take.
  const auto j = nlohmann::json::parse(r.out);
  const double effort = j.at("effort_rms").get<double>();
  EXPECT_GT(effort, 0.0);
  EXPECT_LT(effort, 0.5);
}
