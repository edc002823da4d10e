// The console session stepped by hand (console/session.hpp): the emergency stop trips the
// supervisor in the first tick after it was submitted, torque off; reset clears it only at rest;
// a latched fault refuses a start; the clock exercise runs and is stored as a trial; the
// simulated person pulls the handle; the supervisor holds the hand-force estimate to the limit
// through the shared tick; and the tick allocates nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "console_fixture.hpp"
#include "rehab/console/session.hpp"

namespace rehab::console {
namespace {

using Kind = ConsoleSession::RequestKind;

using test_fixture::calibration;
using test_fixture::motus;

StartCommand clock_start() {
  StartCommand c;
  c.exercise = ExerciseKind::kClock;
  c.controller = ControllerKind::kImpedance;
  c.kp_n_per_m = 100.0;
  c.kd_ns_per_m = 10.0;
  return c;
}

void steps(ConsoleSession& s, int n) {
  for (int i = 0; i < n; ++i) s.step();
}

TEST(ConsoleSession, TheEmergencyStopIsTakenWithTheCommandRingFull) {
  // estop() has its own lock-free path: a ring full of other requests cannot refuse it (the
  // ring's 503), and the tick applies it before them.
  ConsoleSession s(motus(), calibration(), {});
  int pushed = 0;
  while (s.submit(Kind::kStop) != 0) ++pushed;
  ASSERT_GT(pushed, 8);  // the ring is full: the next command is refused
  Outcome o{-1, ""};
  std::thread http([&] { o = s.estop(); });
  for (int i = 0; i < 2000 && !s.snapshot().tripped; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    s.step();
  }
  http.join();
  EXPECT_EQ(o.status, 200) << o.error;
  const auto snap = s.snapshot();
  ASSERT_TRUE(snap.tripped);
  EXPECT_EQ(snap.trip.cause, runtime::TripCause::kEmergencyStop);
  EXPECT_GE(snap.estop_latency_s, 0.0);
  EXPECT_LT(snap.estop_latency_s, 2.0);
}

TEST(ConsoleSession, TheEmergencyStopTripsTheSupervisorInTheNextTickWithTorqueOff) {
  ConsoleSession s(motus(), calibration(), {});
  const uint64_t start = s.submit_start(clock_start());
  steps(s, 150);
  ASSERT_EQ(s.outcome(start)->status, 200);
  ASSERT_TRUE(s.snapshot().running);
  EXPECT_FALSE(s.snapshot().torque_off);
  EXPECT_NE(s.snapshot().command[1], 0.0);  // the controller drives the handle out to P2
  const uint64_t tick_before = s.snapshot().tick;
  const uint64_t e = s.submit(Kind::kEstop);
  EXPECT_FALSE(s.outcome(e));  // not applied before a tick ran
  s.step();
  const auto snap = s.snapshot();
  EXPECT_EQ(snap.tick, tick_before + 1);
  ASSERT_EQ(s.outcome(e)->status, 200);
  EXPECT_TRUE(snap.tripped);
  EXPECT_EQ(snap.trip.cause, runtime::TripCause::kEmergencyStop);
  EXPECT_TRUE(snap.torque_off);
  for (int j = 0; j < snap.dofs; ++j) EXPECT_EQ(snap.command[j], 0.0);
  EXPECT_FALSE(snap.running);  // the trial ended with the fault
  EXPECT_GE(snap.estop_latency_s, 0.0);
  EXPECT_EQ(snap.estop_ticks, 1);  // submitted between ticks: the next one applied it
  const auto j = s.state_json(snap);
  ASSERT_TRUE(j["fault"].is_object());
  EXPECT_NE(j["fault"]["cause"].get<std::string>().find("emergency stop pressed by the operator"),
            std::string::npos);
  EXPECT_TRUE(j["torque_off"].get<bool>());
}

TEST(ConsoleSession, AFaultRefusesAStartAndResetClearsItOnlyAtRest) {
  ConsoleSession s(motus(), calibration(), {});
  const uint64_t start = s.submit_start(clock_start());
  steps(s, 150);  // the approach done (0.5 s), half way out to P2 at full speed
  ASSERT_EQ(s.outcome(start)->status, 200);
  s.submit(Kind::kEstop);
  s.step();
  ASSERT_TRUE(s.snapshot().tripped);
  const uint64_t refused = s.submit_start(clock_start());
  s.step();
  EXPECT_EQ(s.outcome(refused)->status, 409);
  EXPECT_FALSE(s.snapshot().running);
  // Torque off while the handle still coasts: the reset is refused, the fault stays.
  const uint64_t early = s.submit(Kind::kReset);
  s.step();
  EXPECT_EQ(s.outcome(early)->status, 409);
  EXPECT_TRUE(s.snapshot().tripped);
  steps(s, 300);  // friction stops the free handle
  const uint64_t reset = s.submit(Kind::kReset);
  s.step();
  ASSERT_EQ(s.outcome(reset)->status, 200) << s.outcome(reset)->error;
  steps(s, 20);
  EXPECT_FALSE(s.snapshot().tripped);
  const uint64_t again = s.submit_start(clock_start());
  steps(s, 20);
  EXPECT_EQ(s.outcome(again)->status, 200);
  EXPECT_TRUE(s.snapshot().running);
}

TEST(ConsoleSession, TheClockRunsTheHandleAlongThePath) {
  ConsoleSession s(motus(), calibration(), {});
  const auto x0 = s.snapshot();
  EXPECT_FALSE(s.state_json(x0)["running"].get<bool>());
  const uint64_t go = s.submit_start(clock_start());
  double max_err = 0.0, travelled = 0.0;
  auto prev = x0;
  for (int k = 0; k < 400; ++k) {
    s.step();
    const auto sn = s.snapshot();
    if (sn.exercise_t > 0.0) max_err = std::max(max_err, sn.error_m);
    travelled += std::hypot(sn.x[0] - prev.x[0], sn.x[1] - prev.x[1]);
    prev = sn;
  }
  ASSERT_EQ(s.outcome(go)->status, 200);
  const auto sn = s.snapshot();
  EXPECT_TRUE(sn.running);
  EXPECT_GT(sn.exercise_t, 1.0);
  // Out towards P2 (+y of the centre) along the path: the handle moved and stayed close to the
  // reference (Zollo Table 1: a few mm at K_P = 100 N/m with friction compensation).
  EXPECT_GT(sn.x[1], x0.x[1] + 0.03);
  EXPECT_GT(travelled, 0.03);
  EXPECT_LT(max_err, 0.01);
  const uint64_t stop = s.submit(Kind::kStop);
  s.step();
  EXPECT_EQ(s.outcome(stop)->status, 200);
  EXPECT_FALSE(s.snapshot().running);
  s.store_finished_trials();
  EXPECT_EQ(s.trials_saved(), 1u);
}

TEST(ConsoleSession, ATrialStartedThroughTheRouteIsStoredWithItsSeriesAndMetrics) {
  test::TempDir dir("rehab_console_");
  SessionOptions opt;
  opt.db_path = (dir.path / "sessions.db").string();
  // Normal scheduling: this test is about the records, and a SCHED_FIFO thread here would take
  // time from the real-time loop's timing tests that CTest runs beside it.
  opt.realtime = false;
  ConsoleSession s(motus(), calibration(), opt);
  s.start_threads();
  const auto o = s.start(clock_start());
  ASSERT_EQ(o.status, 200) << o.error;
  EXPECT_TRUE(s.snapshot().running);
  const auto refused = s.start(clock_start());  // already running: refused, no trial row
  EXPECT_EQ(refused.status, 409);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (s.snapshot().exercise_t < 0.5 && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GE(s.snapshot().exercise_t, 0.5);
  ASSERT_EQ(s.stop().status, 200);
  s.stop_threads();
  ASSERT_EQ(s.trials_saved(), 1u);
  const auto list = s.sessions_json();
  ASSERT_EQ(list["sessions"].size(), 1u);
  ASSERT_EQ(list["sessions"][0]["trials"].size(), 1u);
  const auto& t = list["sessions"][0]["trials"][0];
  EXPECT_EQ(t["experiment"], "serve clock");
  EXPECT_EQ(t["status"], "complete");
  EXPECT_EQ(t["metrics"]["ended"], "stopped");
  const auto full = s.trial_json(t["id"].get<int64_t>());
  ASSERT_TRUE(full);
  const auto& series = (*full)["series"];
  ASSERT_FALSE(series["names"].empty());
  EXPECT_EQ(series["names"][0], "t");
  EXPECT_GT(series["columns"][0].size(), 10u);
  EXPECT_FALSE(s.trial_json(t["id"].get<int64_t>() + 100));
}

TEST(ConsoleSession, ThePatientPullsTheHandleTowardsTheIntendedPosition) {
  ConsoleSession s(motus(), calibration(), {});
  steps(s, 10);
  const auto before = s.snapshot();
  PatientCommand p;
  p.x = VecT::Zero(2);
  p.x[0] = before.x[0] + 0.04;
  p.x[1] = before.x[1];
  s.submit_patient(p);
  double max_force = 0.0;
  for (int k = 0; k < 150; ++k) {
    if (k % 50 == 49) s.submit_patient(p);  // the page repeats it while the button is down
    s.step();
    max_force = std::max(max_force, std::abs(s.snapshot().force_true[0]));
  }
  const auto after = s.snapshot();
  EXPECT_TRUE(after.patient_active);
  // The hand's spring (150 N/m) against the controller's (100 N/m): the handle settles 40 %
  // of the way, minus friction; the true hand force is about K_C x.
  EXPECT_GT(after.x[0] - before.x[0], 0.008);
  EXPECT_LT(after.x[0] - before.x[0], 0.03);
  EXPECT_GT(max_force, 1.0);
  EXPECT_FALSE(after.tripped);
  // Let go: the hand rests on the handle, no force.
  PatientCommand release;
  release.release = true;
  s.submit_patient(release);
  steps(s, 100);
  EXPECT_FALSE(s.snapshot().patient_active);
  EXPECT_LT(std::abs(s.snapshot().force_true[0]), 0.5);
}

TEST(ConsoleSession, TheTickAllocatesNothing) {
  ConsoleSession s(motus(), calibration(), {});
  steps(s, 5);
  s.submit_start(clock_start());
  PatientCommand p;
  p.x = VecT::Zero(2);
  p.x[0] = 0.02;
  s.submit_patient(p);
  long allocations = test::count_allocations([&] { steps(s, 300); });
  EXPECT_EQ(allocations, 0);
  s.submit(Kind::kEstop);
  s.submit(Kind::kReset);
  allocations = test::count_allocations([&] { steps(s, 300); });
  EXPECT_EQ(allocations, 0);
}

TEST(ConsoleSession, TheSupervisorHoldsTheHandForceEstimateToTheLimitAsEveryLoopDoes) {
  // The console's supervisor judges the current-based hand-force estimate through the shared
  // tick (runtime::ControlTick) with that estimate's error bound (0: no error model yet, as for
  // every controller that feeds the same estimate back in run_episode). With a limit of 2 N
  // (cbm-motus's own is 50 N) the patient's pull takes the estimate across it: the trip is in the
  // tick whose published estimate is beyond the limit, and none before.
  constexpr double kLimit = 2.0;
  const auto dev = model::load_device("cbm-motus", {"safety.max_interaction_force_n=2"});
  ConsoleSession s(dev, calibration(), {});
  steps(s, 10);
  const auto before = s.snapshot();
  ASSERT_FALSE(before.tripped);  // at rest, no hand on it
  PatientCommand p;
  p.x = VecT::Zero(2);
  p.x[0] = before.x[0] + 0.06;
  p.x[1] = before.x[1];
  s.submit_patient(p);
  bool tripped = false;
  for (int k = 0; k < 300 && !tripped; ++k) {
    if (k % 50 == 49) s.submit_patient(p);
    s.step();
    const auto sn = s.snapshot();
    const double f = std::hypot(sn.force_est[0], sn.force_est[1]);
    tripped = sn.tripped;
    if (!tripped) {
      EXPECT_LE(f, kLimit) << "tick " << k;
      continue;
    }
    EXPECT_EQ(sn.trip.cause, runtime::TripCause::kInteractionForce);
    EXPECT_GT(f, kLimit);
    EXPECT_NEAR(sn.trip.value, f, 1e-9);
    EXPECT_EQ(sn.trip.limit, kLimit);  // the limit less the estimate's bound, 0
  }
  EXPECT_TRUE(tripped);
}

}  // namespace
}  // namespace rehab::console
