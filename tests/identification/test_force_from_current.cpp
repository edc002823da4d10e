// The current-based force estimate (Zollo 2011 eq. 22 and the threshold logic of sec. 6.2).
#include <gtest/gtest.h>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/estimation/force_from_current.hpp"
#include "rehab/model/robot_model.hpp"

using rehab::VecJ;
using rehab::test::near;

namespace {

rehab::estimation::CurrentForceModel line_model() {
  rehab::estimation::CurrentForceModel m;
  m.slope_pos = m.slope_neg = VecJ::Constant(2, -7.6);
  m.intercept_pos = VecJ::Constant(2, 2.0);   // Coulomb friction towards +
  m.intercept_neg = VecJ::Constant(2, -2.0);  // and towards -
  m.threshold_a = VecJ::Constant(2, 0.4);
  m.free_lo_pos = VecJ::Constant(2, 0.2);
  m.free_hi_pos = VecJ::Constant(2, 0.4);
  m.free_lo_neg = VecJ::Constant(2, -0.4);
  m.free_hi_neg = VecJ::Constant(2, -0.2);
  m.viscous = VecJ::Zero(2);
  m.current_filter_hz = 10.0;
  m.motion_band = 0.005;
  return m;
}

}  // namespace

TEST(CurrentForce, LinesThresholdsAndHold) {
  const auto dev = rehab::model::load_device("cbm-motus");
  rehab::model::RobotModel model(dev.config);
  rehab::estimation::CurrentForceEstimator est(model, line_model(), 0.01, 20.0);
  VecJ q = VecJ::Zero(2), qd = VecJ::Zero(2), i = VecJ::Zero(2);
  auto run = [&](int ticks) {
    for (int k = 0; k < ticks; ++k) est.update(q, qd, i);
  };
  // At rest with a current inside the free-motion maximum: no interaction.
  i << 0.3, -0.3;
  run(50);
  EXPECT_EQ(est.force()[0], 0.0);
  // Sliding towards +x at constant speed with the free-motion current: h = 0.
  qd << 0.05, 0.0;
  i << 0.26, 0.0;
  run(50);
  EXPECT_EQ(est.force()[0], 0.0);
  // Sliding towards +x against a 9.81 N load: I = (9.81 + 2) / 7.6; eq. (22) gives -9.81 N.
  i[0] = (9.81 + 2.0) / 7.6;
  run(100);
  EXPECT_TRUE(near(est.force()[0], -9.81, 1e-6));
  EXPECT_EQ(est.force()[1], 0.0);
  // The load holds the handle at rest, the current falls below the threshold: h is maintained.
  qd << 0.0, 0.0;
  i << 0.1, 0.0;
  run(100);
  EXPECT_TRUE(near(est.force()[0], -9.81, 1e-6));
  // Moving freely again (towards -x, free-motion current): the force is dropped.
  qd << -0.05, 0.0;
  i << -0.3, 0.0;
  run(100);
  EXPECT_EQ(est.force()[0], 0.0);
  // An assisting load (pulls towards -x while moving -x): current below the free band.
  i[0] = (-2.0 + 4.9) / 7.6;
  run(100);
  EXPECT_TRUE(near(est.force()[0], -4.9, 1e-6));
}

TEST(CurrentForce, UpdateDoesNotAllocate) {
  const auto dev = rehab::model::load_device("cbm-motus");
  rehab::model::RobotModel model(dev.config);
  rehab::estimation::CurrentForceEstimator est(model, line_model(), 0.01, 20.0);
  VecJ q = VecJ::Zero(2), qd = VecJ::Constant(2, 0.05), i = VecJ::Constant(2, 1.0);
  est.update(q, qd, i);
  const long n = rehab::test::count_allocations([&] {
    for (int k = 0; k < 100; ++k) est.update(q, qd, i);
  });
  EXPECT_EQ(n, 0);
}

// Delay matching: the estimator's acceleration is the difference of the loop's velocity estimate
// (itself a filtered encoder difference), so it lags the current by one tick plus the velocity
// filter. A joint swinging freely (current = exactly what its inertia needs, no friction, no
// load) must read as no force. The filters are linear, so the matched paths agree up to the
// central second difference's O((w T)^2) error: < 3 % of the inertial force at 2 Hz. Without
// the matching the residual is the inertial force times w x lag (14 ms: ~18 %).
TEST(CurrentForce, InertialCurrentLeavesNoPhantomForce) {
  const auto dev = rehab::model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  rehab::model::RobotModel model(cfg), inertia_model(cfg);
  auto m = line_model();
  m.intercept_pos = m.intercept_neg = VecJ::Zero(2);
  m.free_lo_pos = m.free_hi_pos = m.free_lo_neg = m.free_hi_neg = VecJ::Zero(2);  // no band
  m.threshold_a = VecJ::Zero(2);
  m.current_filter_hz = 20.0;
  const double T = 0.01, vf = 20.0, w = 2.0 * rehab::kPi * 2.0, amp = 0.05;
  rehab::estimation::CurrentForceEstimator est(model, m, T, vf);
  rehab::estimation::VelocityEstimator vel;
  vel.reset(2, vf, T);
  inertia_model.update(VecJ::Zero(2), VecJ::Zero(2));
  const double M = inertia_model.mass_matrix()(0, 0);
  const double effort_per_amp = cfg.torque_constant[0] * cfg.transmission_ratio[0];
  double max_h = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double t = k * T;
    VecJ q = VecJ::Zero(2), i = VecJ::Zero(2);
    q[0] = amp * std::sin(w * t);
    i[0] = -M * amp * w * w * std::sin(w * t) / effort_per_amp;  // M qdd / (K_t n)
    const VecJ qd = vel.update(q);
    est.update(q, qd, i);
    if (t > 1.0) max_h = std::max(max_h, std::abs(est.force()[0]));  // past the start transient
  }
  const double inertial = M * amp * w * w;  // [N], ~16 N
  EXPECT_LT(max_h, 0.03 * inertial) << "phantom force " << max_h << " N of " << inertial << " N";
}
