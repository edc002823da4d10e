// The real-time loop (runtime/rt_loop.hpp): its statistics on hand-computed cases, the
// deadline-miss policy under an injected overrun (stops after exactly N consecutive misses),
// re-synchronisation after a miss (no burst), the real-time setup's fallback, no allocation in
// the steady state, and the simulated devices' tick. No assertion bounds the machine's speed:
// timing only enters as lower bounds that a slower machine meets as well.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/runtime/rt_loop.hpp"
#include "rehab/task/hold_tick.hpp"

using namespace rehab;
using runtime::RtLoopOptions;

namespace {

RtLoopOptions options(double period_s, long slots, int max_misses) {
  RtLoopOptions o;
  o.period_s = period_s;
  o.slots = slots;
  o.max_consecutive_misses = max_misses;
  o.realtime = false;  // the scheduling class is tested on its own (RealtimeSetupNeverFails)
  return o;
}

}  // namespace

TEST(RtLoop, PercentileIsTheNearestRank) {
  // Nearest rank: sorted[ceil(p/100 n) - 1]. n = 5: p30 -> ceil(1.5) = 2nd, p40 -> ceil(2) = 2nd,
  // p50 -> ceil(2.5) = 3rd, p99 -> ceil(4.95) = 5th, p100 -> 5th, p0 -> the minimum.
  const std::vector<double> v = {15, 20, 35, 40, 50};
  EXPECT_EQ(runtime::percentile(v, 30), 20);
  EXPECT_EQ(runtime::percentile(v, 40), 20);
  EXPECT_EQ(runtime::percentile(v, 50), 35);
  EXPECT_EQ(runtime::percentile(v, 80), 40);
  EXPECT_EQ(runtime::percentile(v, 81), 50);
  EXPECT_EQ(runtime::percentile(v, 99), 50);
  EXPECT_EQ(runtime::percentile(v, 100), 50);
  EXPECT_EQ(runtime::percentile(v, 0), 15);
  EXPECT_EQ(runtime::percentile({}, 50), 0);
  EXPECT_EQ(runtime::percentile({7}, 99), 7);

  // 1..200 shuffled: p50 = 100th = 100, p99 = 198th = 198, max 200.
  std::vector<double> w(200);
  std::iota(w.begin(), w.end(), 1.0);
  std::shuffle(w.begin(), w.end(), std::mt19937(3));
  const auto s = runtime::timing_stats(w);
  EXPECT_EQ(s.p50, 100);
  EXPECT_EQ(s.p99, 198);
  EXPECT_EQ(s.max, 200);
  const auto none = runtime::timing_stats({});
  EXPECT_EQ(none.p50, 0);
  EXPECT_EQ(none.max, 0);
}

TEST(RtLoop, StatisticsOfAKnownRecord) {
  // Five ticks [ns]: starts 0, 1000 us, 2000 us, 6000 us (a skip), 7000 us; work 100, 300, 200,
  // 500, 400 us. Periods [us]: 1000, 1000, 4000, 1000 -> p50 = 2nd of 4 = 1000, p99 = max = 4000.
  // Compute [us] sorted: 100, 200, 300, 400, 500 -> p50 = 300, p99 = max = 500.
  runtime::detail::LoopRecord rec(8);
  const int64_t start[] = {0, 1'000'000, 2'000'000, 6'000'000, 7'000'000};
  const int64_t work[] = {100'000, 300'000, 200'000, 500'000, 400'000};
  for (int i = 0; i < 5; ++i) {
    rec.start[i] = start[i] + 123'456'789;
    rec.end[i] = rec.start[i] + work[i];
  }
  runtime::RtLoopResult res;
  res.ticks_run = 5;  // the record's remaining slots (never run) are ignored
  runtime::detail::summarize(rec, res);
  EXPECT_DOUBLE_EQ(res.period_us.p50, 1000.0);
  EXPECT_DOUBLE_EQ(res.period_us.p99, 4000.0);
  EXPECT_DOUBLE_EQ(res.period_us.max, 4000.0);
  EXPECT_DOUBLE_EQ(res.compute_us.p50, 300.0);
  EXPECT_DOUBLE_EQ(res.compute_us.p99, 500.0);
  EXPECT_DOUBLE_EQ(res.compute_us.max, 500.0);
}

TEST(RtLoop, BadOptionsAreRefusedBeforeAnyTick) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  long ticks = 0;
  const auto tick = [&] { ++ticks; };
  for (const auto& o :
       {options(0.0, 10, 5), options(nan, 10, 5), options(2.0, 10, 5), options(1e-3, 0, 5),
        options(1e-3, runtime::kMaxRtLoopSlots + 1, 5), options(1e-3, 10, 0)})
    EXPECT_THROW(runtime::run_rt_loop(o, tick), ConfigError);
  auto o = options(1e-3, 10, 5);
  o.priority = 100;
  EXPECT_THROW(runtime::run_rt_loop(o, tick), ConfigError);
  EXPECT_EQ(ticks, 0);
}

class RtLoopPolicy : public ::testing::TestWithParam<int> {};

TEST_P(RtLoopPolicy, StopsAfterExactlyNConsecutiveMisses) {
  // 200 ticks at 1 kHz; from tick 50 on every tick busy-waits 3 periods, so each of them ends
  // after its deadline and the policy stops the loop at the N-th: ticks 0..49+N run.
  // SCHED_FIFO where permitted: a stray miss of a light tick (a busy machine) right before
  // tick 50 would start the streak early.
  const int n = GetParam();
  auto o = options(1e-3, 200, n);
  o.realtime = true;
  o.priority = 10;
  const auto res = runtime::run_rt_loop(o, [](long k) {
    if (k >= 50) runtime::spin_for(3e-3);
  });
  EXPECT_TRUE(res.stopped_by_deadline_policy);
  EXPECT_FALSE(res.stopped_by_tick);
  EXPECT_EQ(res.ticks_run, 50 + n);
  EXPECT_EQ(res.stop_tick, 49 + n);
  EXPECT_EQ(res.max_consecutive_misses, n);
  EXPECT_GE(res.deadline_misses, n);
  // Each overrun but the last skips the 3 slots it ran into (re-synchronisation), and the stop
  // comes no earlier than tick 50's release + (N - 1) x 4 periods + its 3-period overrun.
  EXPECT_GE(res.skipped_slots, 3L * (n - 1));
  EXPECT_GE(res.stop_time_s, 0.050 + 0.004 * (n - 1) + 0.003);
  EXPECT_GE(res.compute_us.max, 3000.0);
}

INSTANTIATE_TEST_SUITE_P(Misses, RtLoopPolicy, ::testing::Values(1, 3, 5, 20));

TEST(RtLoop, AShortOverrunResynchronisesWithoutABurst) {
  // 10 ms period; ticks 5..7 overrun by 3 periods (3 misses in a row, below the policy's 5).
  // After each the next tick waits for the first release still ahead: it starts about one
  // period after the overrun ended, never right away.
  // SCHED_FIFO where permitted: the gap measured below is the release time minus the end of
  // an overrun, and a wake-up late by most of a period on a busy machine would close it.
  constexpr double kP = 0.01;
  constexpr long kSlots = 40;
  std::vector<int64_t> begin(kSlots), end(kSlots);
  auto o = options(kP, kSlots, 5);
  o.realtime = true;
  o.priority = 10;
  const auto res = runtime::run_rt_loop(o, [&](long k) {
    begin[k] = runtime::detail::now_ns();
    if (k >= 5 && k <= 7) runtime::spin_for(3 * kP);
    end[k] = runtime::detail::now_ns();
  });
  EXPECT_FALSE(res.stopped_by_deadline_policy);
  EXPECT_EQ(res.stop_tick, -1);
  EXPECT_GE(res.deadline_misses, 3);
  EXPECT_GE(res.max_consecutive_misses, 3);
  EXPECT_LT(res.max_consecutive_misses, 5);
  EXPECT_GE(res.skipped_slots, 9);
  EXPECT_EQ(res.ticks_run + res.skipped_slots, kSlots);
  for (long k = 5; k <= 7; ++k)
    EXPECT_GT(begin[k + 1] - end[k], static_cast<int64_t>(0.2 * kP * 1e9)) << "tick " << k;
  // The period statistic shows the skip: 4 periods between the starts around an overrun.
  EXPECT_GE(res.period_us.max, 3.9 * kP * 1e6);
}

TEST(RtLoop, ALightTickRunsEverySlot) {
  long calls = 0;
  const auto res = runtime::run_rt_loop(options(1e-3, 200, 20), [&] { ++calls; });
  EXPECT_FALSE(res.stopped_by_deadline_policy);
  EXPECT_FALSE(res.stopped_by_tick);
  EXPECT_EQ(res.stop_tick, -1);
  EXPECT_EQ(res.ticks_run, calls);
  EXPECT_EQ(res.ticks_run + res.skipped_slots, 200);
  EXPECT_GT(res.period_us.p50, 0.0);
  EXPECT_LE(res.period_us.p50, res.period_us.p99);
  EXPECT_LE(res.period_us.p99, res.period_us.max);
  EXPECT_LE(res.compute_us.p50, res.compute_us.p99);
  EXPECT_LE(res.compute_us.p99, res.compute_us.max);
  // The whole run spans the schedule: 199 periods from the first release at least.
  EXPECT_GE(res.elapsed_s, 0.199);
  EXPECT_TRUE(res.realtime.warning.empty());  // not asked for
}

TEST(RtLoop, ATickReturningFalseStopsTheLoop) {
  const auto res = runtime::run_rt_loop(options(1e-3, 100, 20), [](long k) { return k < 10; });
  EXPECT_TRUE(res.stopped_by_tick);
  EXPECT_FALSE(res.stopped_by_deadline_policy);
  EXPECT_EQ(res.ticks_run, 11);
  EXPECT_EQ(res.stop_tick, 10);
}

TEST(RtLoop, RealtimeSetupNeverFailsAndIsUndoneAfterTheRun) {
  // Whether SCHED_FIFO and mlockall are permitted depends on the machine: either they are
  // obtained, or the run goes on with exactly one warning naming what was refused.
  int policy_before = 0;
  sched_param param_before{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy_before, &param_before), 0);
  auto o = options(1e-3, 50, 20);
  o.realtime = true;
  o.priority = 10;
  const auto res = runtime::run_rt_loop(o, [] {});
  EXPECT_EQ(res.ticks_run + res.skipped_slots, 50);
  if (res.realtime.sched_fifo && res.realtime.mlockall) {
    EXPECT_TRUE(res.realtime.warning.empty());
    EXPECT_EQ(res.realtime.priority, 10);
  } else {
    EXPECT_NE(res.realtime.warning.find("real-time setup refused"), std::string::npos);
    EXPECT_NE(res.realtime.warning.find(res.realtime.sched_fifo ? "mlockall" : "SCHED_FIFO"),
              std::string::npos);
  }
  int policy_after = 0;
  sched_param param_after{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy_after, &param_after), 0);
  EXPECT_EQ(policy_after, policy_before);
  EXPECT_EQ(param_after.sched_priority, param_before.sched_priority);
}

TEST(RtLoop, TheLoopAllocatesNothingBetweenTicks) {
  // Allocations counted from the start of tick 1 to the start of the last tick: the loop's own
  // bookkeeping between ticks (time stamps, deadline accounting, sleeps) and a misses' resync.
  constexpr long kSlots = 300;
  long at_first = -1, at_last = -1;
  const auto res = runtime::run_rt_loop(options(1e-3, kSlots, 50), [&](long k) {
    if (k == 1) at_first = test::g_allocations.load();
    if (k == 100) runtime::spin_for(2.5e-3);  // one miss and a re-synchronisation
    at_last = test::g_allocations.load();
  });
  ASSERT_GE(res.ticks_run, 100);
  EXPECT_EQ(at_last - at_first, 0);
}

class SimulatedTick : public ::testing::TestWithParam<const char*> {};

TEST_P(SimulatedTick, HoldsTheStartPostureWithoutATripOrAnAllocation) {
  const auto dev = model::load_device(GetParam());
  const auto& cfg = dev.config;
  task::SimulatedHoldTick tick(dev, 1);
  const VecJ range = cfg.safety.joint_position_max - cfg.safety.joint_position_min;
  EXPECT_TRUE(test::all_near(tick.start_configuration(),
                             0.5 * (cfg.safety.joint_position_max + cfg.safety.joint_position_min),
                             1e-12));
  ASSERT_TRUE(tick());  // warm-up
  // Two seconds of simulated time.
  const long ticks = std::lround(2.0 / cfg.control_period_s);
  const long n = test::count_allocations([&] {
    for (long k = 1; k < ticks; ++k)
      if (!tick()) break;
  });
  EXPECT_EQ(n, 0);
  ASSERT_FALSE(tick.tripped()) << tick.trip().describe(cfg);
  EXPECT_NEAR(tick.simulated_time(), ticks * cfg.control_period_s, 1e-9);
  // Held: within 5 % of the smallest joint range (the hold's own sag under gravity and friction).
  EXPECT_LT(tick.max_deviation(), 0.05 * range.minCoeff());

  tick.deadline_stop(cfg.safety.max_deadline_misses, cfg.safety.max_deadline_misses);
  EXPECT_TRUE(tick.tripped());
  EXPECT_EQ(tick.trip().cause, runtime::TripCause::kDeadlineMiss);
  EXPECT_FALSE(tick());
}

TEST_P(SimulatedTick, RunsInTheLoop) {
  const auto dev = model::load_device(GetParam());
  task::SimulatedHoldTick tick(dev, 2);
  const auto res = runtime::run_rt_loop(options(dev.config.control_period_s, 100, 1000), tick);
  EXPECT_FALSE(tick.tripped());
  EXPECT_FALSE(res.stopped_by_tick);
  EXPECT_EQ(res.ticks_run + res.skipped_slots, 100);
  EXPECT_GT(res.compute_us.max, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Devices, SimulatedTick,
                         ::testing::Values("cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"),
                         [](const auto& info) {
                           std::string s = info.param;
                           std::replace(s.begin(), s.end(), '-', '_');
                           return s;
                         });
