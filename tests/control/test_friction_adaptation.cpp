// The online friction adaptation (control/friction_compensation.hpp) against its closed form:
// a steady correcting effort moves the level of the direction of motion at gamma x effort, no
// faster than the slew limit, never past the projection bounds, and nothing moves at rest, on
// the other direction's level or on a NaN.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/control/friction_compensation.hpp"

using namespace rehab;

namespace {

control::FrictionAdaptation adaptation() {
  control::FrictionAdaptation a;
  a.enabled = true;
  a.coulomb_per_s = 2.0;
  a.viscous_per_m2 = 100.0;
  a.coulomb_slew = 1.0;
  a.viscous_slew = 10.0;
  a.min_factor = 0.5;
  a.max_factor = 2.0;
  return a;
}

VecJ one(double v) {
  VecJ x(1);
  x << v;
  return x;
}

model::FrictionModel levels() {
  auto f = model::FrictionModel::symmetric(one(2.0), one(4.0));
  f.coulomb_neg = one(2.4);
  f.viscous_neg = one(4.6);
  return f;
}

}  // namespace

TEST(FrictionAdaptation, SteadyEffortMovesTheLevelOfTheDirectionAtGammaTimesEffort) {
  control::FrictionCompensation fc(levels(), 0.002, 0.005, adaptation());
  const double dt = 0.01, v = 0.1, f = 0.2;  // 0.2 N: gamma_c f = 0.4 N/s < the 1 N/s slew
  for (int k = 0; k < 50; ++k) {
    fc.compute(one(v), one(v));
    fc.adapt(one(f), dt);
  }
  EXPECT_NEAR(fc.model().coulomb_pos[0], 2.0 + 2.0 * f * 0.5, 1e-12);
  EXPECT_NEAR(fc.model().viscous_pos[0], 4.0 + 100.0 * f * v * 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(fc.model().coulomb_neg[0], 2.4);  // the other direction is untouched
  EXPECT_DOUBLE_EQ(fc.model().viscous_neg[0], 4.6);
  // Moving the other way with the axis lagging that way (negative effort) raises the - levels.
  for (int k = 0; k < 50; ++k) {
    fc.compute(one(-v), one(-v));
    fc.adapt(one(-f), dt);
  }
  EXPECT_NEAR(fc.model().coulomb_neg[0], 2.4 + 2.0 * f * 0.5, 1e-12);
  EXPECT_NEAR(fc.model().viscous_neg[0], 4.6 + 100.0 * f * v * 0.5, 1e-12);
  fc.reset();
  EXPECT_DOUBLE_EQ(fc.model().coulomb_pos[0], 2.0);
}

TEST(FrictionAdaptation, SlewLimitProjectionRestAndNanHoldTheLevels) {
  control::FrictionCompensation fc(levels(), 0.002, 0.005, adaptation());
  const double dt = 0.01;
  // A 5 N push (gamma_c f = 10 N/s) moves the Coulomb level at the 1 N/s slew only ...
  fc.compute(one(0.1), one(0.1));
  fc.adapt(one(5.0), dt);
  EXPECT_NEAR(fc.model().coulomb_pos[0], 2.0 + 1.0 * dt, 1e-12);
  // ... and for ever stops at 2 x the calibration.
  for (int k = 0; k < 2000; ++k) {
    fc.compute(one(0.1), one(0.1));
    fc.adapt(one(5.0), dt);
  }
  EXPECT_DOUBLE_EQ(fc.model().coulomb_pos[0], 4.0);
  EXPECT_DOUBLE_EQ(fc.model().viscous_pos[0], 8.0);
  // Reference at rest (inside the sign band): the direction is unknown, nothing adapts.
  fc.reset();
  fc.compute(one(0.001), one(0.05));
  fc.adapt(one(5.0), dt);
  EXPECT_DOUBLE_EQ(fc.model().coulomb_pos[0], 2.0);
  // A NaN effort leaves the levels as they were.
  fc.compute(one(0.1), one(0.1));
  fc.adapt(one(std::nan("")), dt);
  EXPECT_DOUBLE_EQ(fc.model().coulomb_pos[0], 2.0);
  EXPECT_DOUBLE_EQ(fc.model().viscous_pos[0], 4.0);
}

TEST(FrictionAdaptation, OffByDefault) {
  control::FrictionCompensation fc(levels(), 0.002, 0.005);
  fc.compute(one(0.1), one(0.1));
  fc.adapt(one(5.0), 0.01);
  EXPECT_DOUBLE_EQ(fc.model().coulomb_pos[0], 2.0);
}

TEST(FrictionCompensation, MeasuredVelocityModeTakesTheSignFromTheEstimateAsEq18) {
  // Zollo eq. (18) writes f_s(q, q'): the measured velocity, whatever the reference does.
  control::FrictionCompensation measured(levels(), 0.002, 0.002, {},
                                         control::FrictionVelocity::kMeasured);
  control::FrictionCompensation reference(levels(), 0.002, 0.002);
  // Reference moving, axis still at rest: the feed-forward pushes, eq. (18) does not yet.
  EXPECT_NEAR(reference.compute(one(0.1), one(0.0))[0], 2.0 + 4.0 * 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(measured.compute(one(0.1), one(0.0))[0], 0.0);
  // 3 mm/s measured against a 2 mm/s dead band: half the Coulomb level, plus the viscous term.
  EXPECT_NEAR(measured.compute(one(0.1), one(0.003))[0], 0.5 * 2.0 + 4.0 * 0.003, 1e-12);
  // Moving the other way: the - levels.
  EXPECT_NEAR(measured.compute(one(0.0), one(-0.01))[0], -2.4 + 4.6 * -0.01, 1e-12);
}
