#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "rehab/task/exercise.hpp"
#include "rehab/task/trajectory.hpp"

using namespace rehab;

TEST(MinimumJerk, BoundaryConditionsPeakVelocityAndDerivatives) {
  VecT x0(2), x1(2);
  x0 << 0.1, -0.2;
  x1 << 0.3, 0.1;
  const double T = 2.0;
  control::Reference r, rp, rm;
  task::minimum_jerk(x0, x1, T, 0.0, r);
  EXPECT_TRUE(test::all_near(r.x, x0, 1e-15));
  EXPECT_TRUE(test::all_near(r.xd, VecT::Zero(2), 1e-15));
  EXPECT_TRUE(test::all_near(r.xdd, VecT::Zero(2), 1e-15));
  task::minimum_jerk(x0, x1, T, T, r);
  EXPECT_TRUE(test::all_near(r.x, x1, 1e-15));
  EXPECT_TRUE(test::all_near(r.xd, VecT::Zero(2), 1e-15));
  EXPECT_TRUE(test::all_near(r.xdd, VecT::Zero(2), 1e-13));
  // Peak speed of the quintic is 15/8 D/T at mid-time.
  task::minimum_jerk(x0, x1, T, T / 2, r);
  EXPECT_TRUE(test::near(r.xd.norm(), 1.875 * (x1 - x0).norm() / T, 1e-12));
  EXPECT_TRUE(test::all_near(r.x, VecT((x0 + x1) / 2), 1e-15));
  // Velocity and acceleration are the time derivatives (central differences).
  const double h = 1e-5;
  for (double t : {0.3, 0.9, 1.7}) {
    task::minimum_jerk(x0, x1, T, t, r);
    task::minimum_jerk(x0, x1, T, t + h, rp);
    task::minimum_jerk(x0, x1, T, t - h, rm);
    EXPECT_TRUE(test::all_near(r.xd, VecT((rp.x - rm.x) / (2 * h)), 1e-8));
    EXPECT_TRUE(test::all_near(r.xdd, VecT((rp.xd - rm.xd) / (2 * h)), 1e-7));
  }
}

TEST(ClockExercise, TargetsAreOnTheCircleClockwiseFromTwelve) {
  task::ClockParams p;
  p.centre = VecT::Zero(2);
  p.radius = 0.14;
  task::ClockExercise clock(p);
  EXPECT_TRUE(test::near(clock.target(0)[1], 0.14, 1e-15));  // P2 at 12 o'clock
  EXPECT_TRUE(test::near(clock.target(2)[0], 0.14, 1e-15));  // P4 at 3 o'clock
  for (int k = 0; k < 8; ++k) EXPECT_TRUE(test::near(clock.target(k).norm(), 0.14, 1e-15));
  ASSERT_EQ(clock.segments().size(), 8u);
  EXPECT_TRUE(test::near(clock.duration(), 8 * 2 * (2.0 + 0.5), 1e-12));
  control::Reference r;
  // Out to P3 and back: at the target during the hold, at the centre at the segment's end.
  const double t3 = clock.segments()[1].t_begin;
  clock.reference(t3 + 2.2, r);
  EXPECT_TRUE(test::all_near(r.x, clock.target(1), 1e-12));
  clock.reference(clock.segments()[1].t_end - 1e-9, r);
  EXPECT_TRUE(test::all_near(r.x, VecT::Zero(2), 1e-9));
}

TEST(ClockExercise, OutwardSegmentsAreTheMovesFromTheCentreToEachTarget) {
  // Zollo Table 1's span: P1 -> Pi, without the hold and the way back.
  task::ClockParams p;
  p.centre = VecT::Zero(2);
  p.radius = 0.14;
  task::ClockExercise clock(p);
  ASSERT_EQ(clock.outward_segments().size(), 8u);
  control::Reference r;
  for (int k = 0; k < 8; ++k) {
    const auto& out = clock.outward_segments()[k];
    EXPECT_EQ(out.name, clock.segments()[k].name);
    EXPECT_DOUBLE_EQ(out.t_begin, clock.segments()[k].t_begin);
    EXPECT_DOUBLE_EQ(out.t_end - out.t_begin, p.move_time);
    clock.reference(out.t_begin, r);
    EXPECT_TRUE(test::all_near(r.x, VecT::Zero(2), 1e-12));  // starts at P1
    clock.reference(out.t_end, r);
    EXPECT_TRUE(test::all_near(r.x, clock.target(k), 1e-12));  // arrives at Pi, at rest
    EXPECT_TRUE(test::all_near(r.xd, VecT::Zero(2), 1e-12));
  }
}

TEST(CircleExercise, StaysOnTheCircleStartsAndEndsAtRestAndItsDerivativesAreConsistent) {
  task::CircleParams p;
  p.centre = VecT::Zero(2);
  p.centre[1] = 0.05;
  p.radius = 0.1;
  p.period_s = 4.0;
  p.laps = 2;
  p.ramp_s = 1.0;
  task::CircleExercise c(p);
  EXPECT_DOUBLE_EQ(c.duration(), 9.0);
  control::Reference r, a, b;
  c.reference(0.0, r);
  EXPECT_TRUE(test::all_near(r.x, c.start(), 1e-12));
  EXPECT_NEAR(r.x[1], 0.15, 1e-12);  // 12 o'clock
  EXPECT_NEAR(r.xd.norm(), 0.0, 1e-12);
  c.reference(c.duration(), r);
  EXPECT_NEAR(r.xd.norm(), 0.0, 1e-12);
  // Two whole laps: back at 12 o'clock.
  EXPECT_TRUE(test::all_near(r.x, c.start(), 1e-9));
  const double h = 1e-5;
  for (double t = 0.05; t < c.duration(); t += 0.37) {
    c.reference(t, r);
    EXPECT_NEAR((r.x - p.centre).norm(), p.radius, 1e-12) << t;
    c.reference(t - h, a);
    c.reference(t + h, b);
    EXPECT_TRUE(test::all_near(r.xd, (b.x - a.x) / (2 * h), 1e-6)) << t;
    EXPECT_TRUE(test::all_near(r.xdd, (b.xd - a.xd) / (2 * h), 1e-5)) << t;
  }
  // Clockwise: just after the start it moves towards +x.
  c.reference(1.0, r);
  EXPECT_GT(r.xd[0], 0.0);
  // Full pace between the ramps: |v| = 2 pi R / period.
  c.reference(4.0, r);
  EXPECT_NEAR(r.xd.norm(), 2 * kPi * p.radius / p.period_s, 1e-12);
}
