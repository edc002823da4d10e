// Issue 9: current-based impedance control with h(I) in the loop (Zollo 2011 eq. 18-22). The mass
// the hand feels is identified from the hand's true force and the handle's true motion and
// scored against M_d (force fed back) or the unit's own Lambda (no force fed back).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../test_util.hpp"

using nlohmann::json;
using rehab::test::cli_json;
using rehab::test::run_cli;

namespace {

double mean(const json& a) {
  double s = 0.0;
  for (const auto& v : a) s += double(v);
  return s / a.size();
}

}  // namespace

TEST(ApparentMass, CurrentFeedbackRendersTheDesiredMass) {
  const auto j =
      cli_json("apparent-mass --device cbm-motus --desired-mass 1.0 --force-source current");
  ASSERT_TRUE(j.contains("desired_mass_kg") && j.contains("apparent_mass_kg") &&
              j.contains("stable") && j.contains("force_source"));
  EXPECT_EQ(j["force_source"], "current");
  EXPECT_EQ(double(j["desired_mass_kg"]), 1.0);
  EXPECT_TRUE(bool(j["stable"]));
  EXPECT_NEAR(double(j["apparent_mass_kg"]), 1.0, 0.25);
  // Far from the robot's own 2 kg: the h(I) terms did not cancel.
  EXPECT_LT(double(j["apparent_mass_kg"]), 0.7 * mean(j["lambda_true_kg"]));
  // The rendered spring is K_P (eq. 21): 100 N/m within 15 %.
  for (const auto& k : j["apparent_stiffness_n_per_m"]) EXPECT_NEAR(double(k), 100.0, 15.0);
}

TEST(ApparentMass, WithoutForceFeedbackTheHandFeelsTheRobot) {
  const auto j = cli_json("apparent-mass --desired-mass 1.0 --force-source none");
  EXPECT_EQ(j["force_source"], "none");
  EXPECT_TRUE(bool(j["stable"]));
  const double lambda = mean(j["lambda_true_kg"]);
  EXPECT_NEAR(double(j["apparent_mass_kg"]), lambda, 0.10 * lambda);
  // With h = 0, eq. (18)-(20) scale K_P by Lambda_model / M_d (~2.1): the spring says so too.
  const double scale = mean(j["lambda_model_kg"]) / 1.0;
  for (const auto& k : j["apparent_stiffness_n_per_m"])
    EXPECT_NEAR(double(k), 100.0 * scale, 0.15 * 100.0 * scale);
}

TEST(ApparentMass, IdealSensorRendersTheDesiredMass) {
  const auto j = cli_json("apparent-mass --desired-mass 1.0 --force-source sensor --seed 4");
  EXPECT_TRUE(bool(j["stable"]));
  EXPECT_NEAR(double(j["apparent_mass_kg"]), 1.0, 0.15);
  EXPECT_EQ(double(j["force_rms_error_n"]), 0.0);  // the sensor is the hand's true force
}

TEST(ApparentMass, ScanFindsTheStabilityLimit) {
  const auto j =
      cli_json("apparent-mass --scan --force-source current --set sensing.latency_s=0.01");
  ASSERT_TRUE(j.contains("smallest_stable_mass_kg") && j.contains("runs"));
  const double lo = j["smallest_stable_mass_kg"], hi = j["first_unstable_mass_kg"];
  EXPECT_GT(lo, hi);  // the limit is bracketed
  EXPECT_LT(lo, 1.0);
  EXPECT_GT(lo, 0.05);
  EXPECT_EQ(double(j["latency_s"]), 0.01);
  // Every run at or above the limit was stable, every run at or below the bracket's low end not.
  for (const auto& r : j["runs"]) {
    const double md = r["desired_mass_kg"];
    if (md >= lo) {
      EXPECT_TRUE(bool(r["stable"])) << md;
    }
    if (md <= hi) {
      EXPECT_FALSE(bool(r["stable"])) << md;
    }
  }
}

TEST(ApparentMass, BelowTheLimitTheLoopIsReportedUnstable) {
  // A fifth of the stability limit of h(I) (RESULTS.md: ~0.55 kg): chatter or a safety stop,
  // either way a result (exit 0, stable false), not a failed run.
  const auto j = cli_json("apparent-mass --desired-mass 0.1 --force-source current");
  ASSERT_TRUE(j.contains("stable"));
  EXPECT_FALSE(bool(j["stable"]));
  if (!bool(j["completed"])) {
    EXPECT_TRUE(j.contains("safety_stop"));
    EXPECT_TRUE(j["apparent_mass_kg"].is_null());
  }
}

TEST(ApparentMass, BadInputIsAConfigError) {
  std::string out, err;
  EXPECT_EQ(run_cli("apparent-mass --desired-mass -1 --json", &out, &err), 2);
  EXPECT_NE(err.find("--desired-mass"), std::string::npos) << err;
  EXPECT_EQ(run_cli("apparent-mass --force-source strain-gauge --json", &out, &err), 2);
  EXPECT_NE(err.find("--force-source"), std::string::npos) << err;
  EXPECT_EQ(run_cli("apparent-mass --scan --desired-mass 1 --json", &out, &err), 2);
  EXPECT_NE(err.find("--scan"), std::string::npos) << err;
  EXPECT_EQ(run_cli("apparent-mass --device tti-exo --json", &out, &err), 2);
}
