// The real-time path allocates nothing: controller updates, the model terms, the plant step, the
// safety filter, the velocity estimate and the shared control tick (counted with a global
// operator new).
#include <gtest/gtest.h>

#include "../alloc_counter.hpp"
#include "rehab/control/admittance.hpp"
#include "rehab/control/impedance.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/human/rhythmic_subject.hpp"
#include "rehab/runtime/control_tick.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/motion_capture.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;

namespace {
struct TickSetup {
  model::Device dev = model::load_device("cbm-motus");
  model::RobotModel model{dev.config};
  control::TaskGains gains = control::TaskGains::from_params(dev.params, 2);
  control::NoForce none{2};
  Measurements meas;
  control::RobotState state;
  control::Reference ref;
  TickSetup() {
    meas.q = VecJ::Constant(2, 0.01);
    meas.current = VecJ::Zero(2);
    state = {0.0, meas.q, VecJ::Constant(2, 0.03), &meas};
    ref.x = VecT::Constant(2, 0.02);
    ref.xd = VecT::Constant(2, 0.1);
    ref.xdd = VecT::Constant(2, 0.5);
  }
};
}  // namespace

TEST(RealTime, ImpedanceUpdateAllocatesNothing) {
  TickSetup s;
  // Lambda(q) and a given desired mass; the measured-velocity compensation with the online
  // friction adaptation on.
  const auto adapted = control::TaskGains::from_params(
      model::load_device("cbm-motus", {"controller.friction_adaptation=true",
                                       "controller.friction_velocity=measured"})
          .params,
      2);
  ASSERT_TRUE(adapted.friction_adaptation.enabled);
  for (int variant = 0; variant < 3; ++variant) {
    s.gains = variant == 2 ? adapted : control::TaskGains::from_params(s.dev.params, 2);
    s.gains.desired_mass = variant == 1 ? 2.5 : 0.0;
    control::ImpedanceController c(s.model, s.gains, s.dev.config.model_friction, s.none);
    c.update(s.state, s.ref);  // warm-up
    const long n = test::count_allocations([&] {
      for (int k = 0; k < 100; ++k) c.update(s.state, s.ref);
    });
    EXPECT_EQ(n, 0);
    EXPECT_TRUE(c.update(s.state, s.ref).value.allFinite());
  }
}

TEST(RealTime, ComplianceUpdateAllocatesNothing) {
  TickSetup s;
  control::ComplianceController c(s.model, s.gains, s.dev.config.model_friction);
  c.update(s.state, s.ref);
  EXPECT_EQ(test::count_allocations([&] {
              for (int k = 0; k < 100; ++k) c.update(s.state, s.ref);
            }),
            0);
}

TEST(RealTime, PlantStepSafetyAndEstimatorAllocateNothing) {
  TickSetup s;
  sim::SimulatedRobot plant(s.dev.config, sim::draw_unit(s.dev, 1), 1);
  runtime::SafetySupervisor safety(s.dev.config);
  estimation::VelocityEstimator vel;
  vel.reset(2, 20.0, 0.01);
  Command cmd;
  cmd.value = VecJ::Constant(2, 0.4);
  plant.write(cmd);
  plant.step();
  VecT f(2);
  f << 1.0, -0.5;
  const long n = test::count_allocations([&] {
    for (int k = 0; k < 100; ++k) {
      const Measurements& m = plant.read();
      const VecJ& qd = vel.update(m.q);
      plant.write(safety.filter(m, qd, cmd));
      plant.set_ee_force(f);
      plant.step();
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(RealTime, AdmittanceVelocityDriveSubjectAndMocapAllocateNothing) {
  // The youbot-planar tick: F/T reading, admittance update (debias, filter, null space, a
  // perturbation), supervisor, velocity-drive plant step, the bouncing person, motion capture.
  const auto dev = model::load_device("youbot-planar");
  const auto& cfg = dev.config;
  sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, 1), 1);
  model::RobotModel model(cfg);
  const auto p = control::AdmittanceParams::from_params(dev.params, 3);
  control::AdmittanceController ctl(cfg, model, p);
  plant.reset(p.posture);
  ctl.reset();
  model.update_kinematics(p.posture);
  const VecT x0 = model.ee_position();
  human::RhythmicSubject person(human::RhythmicSubjectParams::from_params(dev.params, 2), x0);
  sim::MotionCapture mocap(cfg, 1, 2.0);
  runtime::SafetySupervisor safety(cfg);
  control::Reference ref;
  ref.x = x0;
  control::RobotState st;
  person.grasp(0.0);
  human::GameView view;
  view.impact = true;
  view.ball_velocity = 4.0;
  view.apex = 0.8;
  view.target = 0.9;
  const long n = test::count_allocations([&] {
    for (int k = 0; k < 1500; ++k) {
      const Measurements& m = plant.read();
      st.t = m.t;
      st.q = m.q;
      st.qd = plant.truth().qd;
      st.meas = &m;
      if (k == 1000) ctl.perturb(4.0, 0.04);
      plant.write(safety.filter(m, st.qd, ctl.update(st, ref)));
      view.impact = k % 800 == 0;  // an impact now and then
      person.observe(view);
      person.act(plant.time(), plant);
      plant.step();
      mocap.poll(plant);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_FALSE(safety.tripped());
  EXPECT_TRUE(ctl.debiased());
}

TEST(RealTime, TheControlTickAllocatesNothing) {
  // The shared tick (runtime::ControlTick) as run_episode drives it: read, an altered
  // measurement, the observer, an impedance update, the supervisor with a force estimate, the
  // write; then the stop from outside.
  TickSetup s;
  const auto& cfg = s.dev.config;
  sim::SimulatedRobot plant(cfg, sim::draw_unit(s.dev, 1), 1);
  plant.reset(0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max));
  runtime::SafetySupervisor safety(cfg);
  estimation::VelocityEstimator vel;
  vel.reset(2, 20.0, cfg.control_period_s);
  control::ImpedanceController c(s.model, s.gains, cfg.model_friction, s.none);
  runtime::ControlTick tick(plant, vel, c, safety);
  long observed = 0;
  const std::function<void(const control::RobotState&)> observer = [&](const control::RobotState&) {
    ++observed;
  };
  tick.set_observer(&observer);
  s.model.ee_position_at(plant.read().q, s.ref.x);
  s.ref.xd.setZero(2);
  s.ref.xdd.setZero(2);
  auto one = [&] {
    Measurements& m = tick.read();
    m.q[0] += 0.0;  // the runner's fault hook writes here
    const auto& out = tick.step(m.t, s.ref);
    for (int k = 0; k < plant.substeps(); ++k) plant.step();
    return out.tripped;
  };
  ASSERT_FALSE(one());  // warm-up
  const long n = test::count_allocations([&] {
    for (int k = 0; k < 200; ++k)
      if (one()) break;
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(observed, 201);
  EXPECT_FALSE(safety.tripped()) << safety.record().describe(cfg);
  EXPECT_EQ(test::count_allocations([&] { tick.stop(runtime::TripCause::kDeadlineMiss, 1, 1); }),
            0);
  EXPECT_TRUE(safety.tripped());
}
