// The fault-injection campaign (experiments/faults.hpp): the faults that appear in one tick are
// detected within two control periods on every built-in device and leave the person safe; the
// blackout trips within the watchdog time and the deadline overrun stops the real-time loop;
// the growing faults (a runaway gain, the person's push, leaving the workspace) are caught
// before or within two periods of the first limit they cross, and the safe state holds the
// person safe after; the JSON carries the contract's keys.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/faults.hpp"

using namespace rehab;

TEST(Faults, OneTickFaultsAreDetectedWithinTwoPeriodsAndSafeOnEveryDevice) {
  for (const char* name : {"cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"}) {
    const auto dev = model::load_device(name);
    const std::vector<std::string> cases = {
        "encoder_freeze",    "encoder_jump",     "nan_reading",  "controller_nan",
        "sensor_saturation", "sensor_bias_step", "command_spike"};
    const auto c = experiments::run_fault_campaign(dev, 1, cases);
    ASSERT_FALSE(c.cases.empty()) << name;
    for (const auto& f : c.cases) {
      if (f.detectable) {
        EXPECT_TRUE(f.detected) << name << " " << f.fault;
        EXPECT_LE(f.reaction_ms, 2.0 * dev.config.control_period_s * 1e3 + 1e-6)
            << name << " " << f.fault;
      }
      EXPECT_TRUE(f.safe) << name << " " << f.fault << ": " << f.cause;
      EXPECT_LT(f.max_force_after_n, dev.config.safety.max_interaction_force_n) << name;
    }
    // Saturation applies only where there is a torque or F/T sensor.
    const bool sensor = dev.config.joint_torque.present || dev.config.force_torque.present;
    EXPECT_EQ(c.not_applicable.size(), sensor ? 0u : 1u) << name;
  }
}

TEST(Faults, GrowingFaultsAreCaughtByTheirFirstLimitAndTheStopHoldsThePersonSafe) {
  for (const char* name : {"cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"}) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    const double limit_n = cfg.safety.max_interaction_force_n;
    const auto c = experiments::run_fault_campaign(
        dev, 3, {"controller_runaway", "person_push", "workspace_exit"});
    ASSERT_EQ(c.cases.size(), 3u) << name;
    for (const auto& f : c.cases) {
      EXPECT_TRUE(f.safe) << name << " " << f.fault << ": " << f.cause;
      // Every one trips the supervisor (a runaway or a push may trip it on the force estimate
      // before any limit is crossed: then there was no hazard to be late for).
      EXPECT_TRUE(f.detected) << name << " " << f.fault;
      if (f.hazard) {
        EXPECT_LE(f.reaction_ms, 2.0 * cfg.control_period_s * 1e3 + 1e-6) << name << " " << f.fault;
      }
      EXPECT_LE(f.max_effort_after, cfg.effort_trip_level().maxCoeff()) << name << " " << f.fault;
      // The push: the person feels no more than their own push (1.5 x the limit on a rigid
      // handle); otherwise below the device's limit.
      EXPECT_LT(f.max_force_after_n, (f.fault == "person_push" ? 1.5 : 1.0) * limit_n)
          << name << " " << f.fault;
    }
    // Leaving the workspace is caught by the range check itself, at the edge of the range.
    const auto& exit = c.cases[2];
    ASSERT_EQ(exit.fault, "workspace_exit");
    EXPECT_TRUE(exit.hazard) << name;
    EXPECT_NE(exit.cause.find("outside the workspace limit"), std::string::npos)
        << name << ": " << exit.cause;
  }
}

TEST(Faults, BlackoutAndDeadlineOverrunStopTheRobotInTime) {
  const auto dev = model::load_device("cbm-motus");
  const auto c =
      experiments::run_fault_campaign(dev, 1, {"communication_blackout", "deadline_overrun"});
  ASSERT_EQ(c.cases.size(), 2u);
  for (const auto& f : c.cases) {
    EXPECT_TRUE(f.detected) << f.fault;
    EXPECT_LE(f.reaction_ms, f.reaction_limit_ms) << f.fault;
    EXPECT_TRUE(f.safe) << f.fault << ": " << f.cause;
  }
  EXPECT_LE(c.cases[0].reaction_limit_ms,
            (dev.config.safety.watchdog_s + dev.config.control_period_s) * 1e3 + 1e-6);
}

TEST(Faults, TheJsonHasTheContractKeysAndUnknownCasesAreRefused) {
  const auto dev = model::load_device("tti-exo");
  const auto j = experiments::fault_campaign_json(
      experiments::run_fault_campaign(dev, 2, {"controller_nan", "encoder_jump"}));
  ASSERT_EQ(j["cases"].size(), 2u);
  for (const auto& c : j["cases"])
    for (const char* key :
         {"fault", "detected", "reaction_ms", "max_force_after_n", "max_speed_after", "safe"})
      EXPECT_TRUE(c.contains(key)) << key;
  EXPECT_TRUE(j["all_safe"].get<bool>());
  EXPECT_THROW(experiments::run_fault_campaign(dev, 1, {"encoder_melts"}), ConfigError);
  std::string out, err;
  EXPECT_EQ(test::run_cli({"faults", "--no-db", "--case", "nope", "--json"}, &out, &err), 2);
  EXPECT_TRUE(out.empty());
}
