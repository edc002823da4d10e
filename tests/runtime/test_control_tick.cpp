// The shared control tick (runtime/control_tick.hpp): the supervisor sees the controller's
// interaction-force estimate with the controller's own error bound, the same through the tick
// driven by hand, through run_episode and through the current-based estimate's wrapper (the
// console's); a stop from outside sends the safe state's command; the tick allocates nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../alloc_counter.hpp"
#include "rehab/control/impedance.hpp"
#include "rehab/estimation/current_force_monitor.hpp"
#include "rehab/estimation/force_from_current.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/control_tick.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/runner.hpp"

using namespace rehab;

namespace {

// Zero effort, reporting a fixed interaction-force estimate `f` [N] with error bound `bound` [N].
class ReportsForce final : public control::Controller {
 public:
  ReportsForce(int dofs, double f, double bound) : f_(2), bound_(bound) {
    f_ << 0.6 * f, 0.8 * f;  // |f_| = f
    cmd_.value.setZero(dofs);
    effort_.setZero(dofs);
  }
  void reset() override {}
  const Command& update(const control::RobotState&, const control::Reference&) override {
    return cmd_;
  }
  const VecJ& effort() const override { return effort_; }
  const VecT* interaction_force_estimate() const override { return &f_; }
  double interaction_force_error_bound() const override { return bound_; }

 private:
  VecT f_;
  double bound_;
  Command cmd_;
  VecJ effort_;
};

struct Rig {
  model::Device dev = model::load_device("cbm-motus");
  const model::DeviceConfig& cfg = dev.config;
  sim::SimulatedRobot plant{cfg, sim::draw_unit(dev, 1), 1};
  model::RobotModel model{cfg};
  runtime::SafetySupervisor safety{cfg};
  estimation::VelocityEstimator velocity;
  control::Reference ref;
  VecJ q0 = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
  Rig() {
    plant.reset(q0);
    velocity.reset(cfg.dofs, 20.0, cfg.control_period_s);
    ref.x.setZero(2);
    ref.xd.setZero(2);
    ref.xdd.setZero(2);
  }
  // `ticks` ticks of `c` through the shared tick, physics in between; the trip record.
  runtime::TripRecord run(control::Controller& c, int ticks) {
    runtime::ControlTick tick(plant, velocity, c, safety);
    for (int k = 0; k < ticks; ++k) {
      const Measurements& meas = tick.read();
      if (tick.step(meas.t, ref).tripped) break;
      for (int s = 0; s < plant.substeps(); ++s) plant.step();
    }
    return safety.record();
  }
  // The same controller through the episode runner (10 ticks of holding q0).
  task::EpisodeResult episode(control::Controller& c) {
    task::FunctionExercise hold(q0, VecT::Zero(2), 9 * cfg.control_period_s,
                                [](double, control::Reference& r) {
                                  r.joint_space = false;
                                  r.x.setZero(2);
                                });
    task::EpisodeOptions opt;
    return task::run_episode(plant, model, c, hold, safety, nullptr, opt);
  }
};

}  // namespace

TEST(ControlTick, TheControllersForceBoundReachesTheSupervisorAsInRunEpisode) {
  const double lim = Rig().cfg.safety.max_interaction_force_n;
  ASSERT_GT(lim, 0.0);
  const double f = 0.6 * lim;
  // |estimate| + bound just inside the limit, just beyond it, and a bound that is no bound.
  struct Case {
    double bound;
    bool trips;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Case k :
       {Case{0.999 * lim - f, false}, Case{1.001 * lim - f, true}, Case{nan, true}}) {
    SCOPED_TRACE(k.bound);
    Rig by_hand, runner;
    const int n = by_hand.cfg.dofs;
    ReportsForce c1(n, f, k.bound), c2(n, f, k.bound);
    const auto trip = by_hand.run(c1, 10);
    const auto res = runner.episode(c2);
    EXPECT_EQ(by_hand.safety.tripped(), k.trips);
    EXPECT_EQ(res.completed, !k.trips);
    EXPECT_EQ(res.log.rows(), k.trips ? 1u : 10u);  // a trip ends the episode at its tick
    EXPECT_EQ(trip.cause, res.trip.cause);
    if (!k.trips) continue;
    const auto want = std::isnan(k.bound) ? runtime::TripCause::kNonFiniteEstimate
                                          : runtime::TripCause::kInteractionForce;
    EXPECT_EQ(trip.cause, want);
    EXPECT_EQ(trip.t, res.trip.t);
    if (want == runtime::TripCause::kInteractionForce) {
      // The estimate against the limit less the controller's bound.
      EXPECT_NEAR(trip.value, f, 1e-12);
      EXPECT_NEAR(trip.limit, lim - k.bound, 1e-12);
      EXPECT_EQ(trip.value, res.trip.value);
      EXPECT_EQ(trip.limit, res.trip.limit);
    }
  }
}

TEST(ControlTick, TheCurrentForceWrapperHandsTheEstimateAndItsBoundToTheSupervisor) {
  // The console's estimate: the inner controller (no estimate of its own) updated first, the
  // current-based estimator after it at the same state; the supervisor gets that estimate with
  // the wrapper's bound, not the inner controller's null.
  const double lim = Rig().cfg.safety.max_interaction_force_n;
  for (const double bound : {0.0, lim + 1.0}) {
    SCOPED_TRACE(bound);
    Rig rig;
    const auto& cfg = rig.cfg;
    const int n = cfg.dofs;
    estimation::CurrentForceModel fm;
    fm.slope_pos = fm.slope_neg = VecJ::Constant(n, 10.0);
    fm.intercept_pos = fm.intercept_neg = VecJ::Zero(n);
    fm.threshold_a = VecJ::Constant(n, 0.5);
    fm.free_lo_pos = fm.free_lo_neg = VecJ::Constant(n, -0.5);
    fm.free_hi_pos = fm.free_hi_neg = VecJ::Constant(n, 0.5);
    fm.viscous = VecJ::Zero(n);
    control::NoForce none(2);
    const auto gains = control::TaskGains::from_params(rig.dev.params, 2);
    control::ImpedanceController inner(rig.model, gains, cfg.model_friction, none);
    estimation::CurrentForceEstimator est(rig.model, fm, cfg.control_period_s, 20.0);
    estimation::CurrentForceMonitor checked(inner, est, bound);
    checked.reset();
    EXPECT_EQ(inner.interaction_force_estimate(), nullptr);
    EXPECT_EQ(checked.interaction_force_estimate(), &est.force());
    EXPECT_EQ(checked.interaction_force_error_bound(), bound);
    rig.model.ee_position_at(rig.q0, rig.ref.x);  // hold the start: at rest, no force
    rig.run(checked, 20);
    if (bound == 0.0) {
      EXPECT_FALSE(rig.safety.tripped()) << rig.safety.record().describe(cfg);
      EXPECT_LT(est.force().norm(), lim);
    } else {
      // A bound beyond the limit leaves no room for any estimate: the first tick trips, judged
      // against the limit less the wrapper's bound.
      ASSERT_TRUE(rig.safety.tripped());
      EXPECT_EQ(rig.safety.record().cause, runtime::TripCause::kInteractionForce);
      EXPECT_EQ(rig.safety.record().t, 0.0);
      EXPECT_NEAR(rig.safety.record().limit, lim - bound, 1e-12);
    }
  }
}

TEST(ControlTick, AStopFromOutsideSendsTheSafeStateNow) {
  Rig rig;
  ReportsForce c(rig.cfg.dofs, 0.0, 0.0);
  runtime::ControlTick tick(rig.plant, rig.velocity, c, rig.safety);
  for (int k = 0; k < 5; ++k) {
    tick.step(tick.read().t, rig.ref);
    rig.plant.step();
  }
  ASSERT_FALSE(rig.safety.tripped());
  tick.stop(runtime::TripCause::kDeadlineMiss, 7.0, 5.0);
  EXPECT_TRUE(tick.last().tripped);
  EXPECT_EQ(rig.safety.record().cause, runtime::TripCause::kDeadlineMiss);
  EXPECT_EQ(rig.safety.record().value, 7.0);
  EXPECT_EQ(rig.safety.record().limit, 5.0);
  // cbm-motus's safe state is torque off.
  EXPECT_TRUE(tick.last().safe->value.isZero());
}
