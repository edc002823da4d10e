// `rehab rt-loop`: the JSON contract, bad --rate / --duration (exit 2 naming the option), and the
// deadline-miss policy end to end (an injected overrun is a safety stop: exit 1, nothing on
// stdout with --json).
#include <gtest/gtest.h>

#include <string>

#include "../test_util.hpp"

using rehab::test::cli_json;
using rehab::test::run_cli;

TEST(RtLoopCli, JsonHasTheContractKeys) {
  // cbm-motus' control rate is 100 Hz: 50 ticks in 0.5 s.
  const auto j = cli_json("rt-loop --device cbm-motus --duration 0.5");
  for (const char* group : {"period_us", "compute_us"}) {
    ASSERT_TRUE(j.contains(group)) << j.dump();
    for (const char* k : {"p50", "p99", "max"}) {
      ASSERT_TRUE(j[group].contains(k)) << group << "." << k;
      EXPECT_TRUE(j[group][k].is_number());
      EXPECT_GE(j[group][k].get<double>(), 0.0);
    }
    EXPECT_LE(j[group]["p50"].get<double>(), j[group]["p99"].get<double>());
    EXPECT_LE(j[group]["p99"].get<double>(), j[group]["max"].get<double>());
  }
  ASSERT_TRUE(j.contains("deadline_misses"));
  EXPECT_TRUE(j["deadline_misses"].is_number_integer());
  EXPECT_EQ(j["rate_hz"], 100.0);
  EXPECT_EQ(j["ticks"].get<long>() + j["skipped_slots"].get<long>(), 50);
  EXPECT_EQ(j["max_deadline_misses"], 5);  // the device file's safety.max_deadline_misses
  EXPECT_EQ(j["stopped_by_deadline_policy"], false);
  EXPECT_EQ(j["supervisor_tripped"], false);
  EXPECT_EQ(j["device"], "cbm-motus");
}

TEST(RtLoopCli, EveryBuiltInDeviceRuns) {
  for (const char* d : {"tti-exo", "youbot-planar", "rehab-exos"}) {
    const auto j = cli_json(std::string("rt-loop --rate 1000 --duration 0.2 --device ") + d);
    EXPECT_EQ(j["device"], d);
    EXPECT_EQ(j["supervisor_tripped"], false) << d;
    EXPECT_EQ(j["ticks"].get<long>() + j["skipped_slots"].get<long>(), 200) << d;
  }
}

TEST(RtLoopCli, BadRateAndDurationExit2) {
  for (const std::string bad :
       {"--rate 0", "--rate 20000", "--rate abc", "--rate nan", "--rate -5", "--duration 0",
        "--duration -1", "--duration 601", "--duration inf", "--priority 0", "--priority 2.5"}) {
    std::string out, err;
    EXPECT_EQ(run_cli("rt-loop --device cbm-motus --json " + bad, &out, &err), 2) << bad;
    const std::string option = bad.substr(0, bad.find(' '));
    EXPECT_NE(err.find(option), std::string::npos) << bad << ": " << err;
    EXPECT_TRUE(out.empty()) << bad;
  }
}

TEST(RtLoopCli, AnInjectedOverrunIsASafetyStop) {
  // From tick 10 on each tick overruns by 3 periods; cbm-motus stops at 5 misses in a row.
  std::string out, err;
  EXPECT_EQ(run_cli("rt-loop --device cbm-motus --rate 1000 --duration 1 --overrun-from 10 --json",
                    &out, &err),
            1);
  EXPECT_TRUE(out.empty());
  EXPECT_NE(err.find("safety stop: 5 consecutive missed deadlines"), std::string::npos) << err;
  EXPECT_NE(err.find("at tick 14"), std::string::npos) << err;
}
