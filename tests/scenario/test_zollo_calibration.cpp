// Issue 3 (Zollo 2011 sec. 4-6): the power-on calibration and the experiments that use it,
// through the CLI, scored against the simulated plant's truth.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"

using nlohmann::json;
using rehab::test::cli_json;
using rehab::test::run_cli;

namespace {

/// Within `tol` (relative) of the unit's truth: 5 % is the contract at the defaults; other plants
/// get 10 %, since cogging and the travel ripple leave errors of ~0.1 N s/m whatever the level
/// (5 % of the 2 N s/m override below).
void expect_friction_within(const json& j, const std::string& what, double tol = 0.05) {
  ASSERT_TRUE(j.contains("static_n") && j.contains("static_ci_n") &&
              j.contains("viscous_ns_per_m") && j.contains("truth"))
      << what;
  for (int a = 0; a < 2; ++a) {
    // Against the drawn unit's truth as a current-based calibration sees it (true / Kt factor).
    const double fs = j["static_n"][a], fs_t = j["truth"]["static_datasheet_n"][a];
    const double fv = j["viscous_ns_per_m"][a], fv_t = j["truth"]["viscous_datasheet_ns_per_m"][a];
    EXPECT_NEAR(fs, fs_t, tol * fs_t) << what << " axis " << a;
    EXPECT_NEAR(fv, fv_t, tol * fv_t) << what << " axis " << a;
    EXPECT_NEAR(double(j["score"]["static_abs_error_pct"][a]), 100.0 * std::abs(fs - fs_t) / fs_t,
                1e-9);
    EXPECT_GT(double(j["static_ci_n"][a]), 0.0);
  }
}

std::string tmp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() /
                 ("rehab_cal_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::create_directories(d);
  return d.string();
}

/// One calibration record shared by the experiment tests (runs the procedure once).
const std::string& shared_record() {
  static const std::string path = [] {
    const std::string dir = tmp_dir("shared");
    std::string err;
    const int rc =
        run_cli("identify force-current --device cbm-motus --seed 3 --out " + dir, nullptr, &err);
    EXPECT_EQ(rc, 0) << err;
    return dir + "/calibration.json";
  }();
  return path;
}

}  // namespace

TEST(ZolloCalibration, FrictionIdentifiedWithinTolerance) {
  expect_friction_within(cli_json("identify friction --device cbm-motus"), "defaults");
  expect_friction_within(cli_json("identify friction --device cbm-motus --seed 11"), "seed 11");
  expect_friction_within(
      cli_json(
          "identify friction --device cbm-motus --seed 2 --set plant.friction.coulomb=[3.0,1.5] "
          "--set plant.friction.viscous=[2.0,6.0]"),
      "issue override", 0.10);
  // Other plausible plants: soft bristles, direction asymmetry, a Stribeck peak, heavy friction.
  expect_friction_within(
      cli_json("identify friction --seed 4 --set plant.friction.direction_asymmetry=[0.2,-0.25] "
               "--set plant.friction.bristle_stiffness=[8000,50000] "
               "--set plant.friction.stribeck_ratio=[1.3,1.0]"),
      "asymmetric, soft");
  expect_friction_within(
      cli_json("identify friction --seed 5 --set plant.friction.coulomb=[0.8,5.0] "
               "--set plant.friction.viscous=[1.0,10.0]"),
      "light and heavy");
}

TEST(ZolloCalibration, FrictionTruthIsThePlantsBreakaway) {
  // The nominal unit (no unit-to-unit variation): the truth is the device file's values.
  const auto j = cli_json(
      "identify friction --set plant.friction.stribeck_ratio=[1.5,1.0] --set "
      "plant.variation.scale=0");
  EXPECT_NEAR(double(j["truth"]["static_n"][0]), 2.02 * 1.5, 1e-12);
  EXPECT_NEAR(double(j["truth"]["viscous_ns_per_m"][1]), 4.59, 1e-12);
  EXPECT_NEAR(double(j["truth"]["static_pos_n"][0]), 2.02 * 1.5 * (1 - 0.03), 1e-12);
  // A drawn unit: its own friction, and the Kt factor relates the two truths.
  const auto d = cli_json("identify friction --seed 4");
  const double kt = d["truth"]["torque_constant_factor"][0];
  EXPECT_NE(double(d["truth"]["static_n"][0]), 2.02);
  EXPECT_NEAR(double(d["truth"]["static_datasheet_n"][0]), double(d["truth"]["static_n"][0]) / kt,
              1e-12);
}

TEST(ZolloCalibration, ForceCurrentModel) {
  std::ifstream f(shared_record());
  const json rec = json::parse(f);
  // The CLI's JSON for the same seed (a second run: the procedure is deterministic).
  const auto j = cli_json("identify force-current --device cbm-motus --seed 3");
  for (const char* line : {"x+", "x-", "y+", "y-"}) {
    ASSERT_TRUE(j["fits"].contains(line)) << line;
    const auto& fit = j["fits"][line];
    // Physics: a current corrected for the model's dynamics turns into force by K_t / R.
    EXPECT_NEAR(double(fit["slope_n_per_a"]), -0.19 / 0.025, 0.05 * 7.6) << line;
    EXPECT_LT(double(fit["r"]), -0.99) << line;
  }
  // Intercepts: the Coulomb friction of the direction (+ for x+, - for x-).
  EXPECT_GT(double(j["fits"]["x+"]["intercept_n"]), 0.0);
  EXPECT_LT(double(j["fits"]["y-"]["intercept_n"]), 0.0);
  ASSERT_EQ(j["thresholds_a"].size(), 2u);
  EXPECT_GT(double(j["thresholds_a"][0]), 0.0);
  EXPECT_LE(double(j["mean_abs_error_n"]), 1.37);
  EXPECT_EQ(double(rec["force_current"]["mean_abs_error_n"]), double(j["mean_abs_error_n"]));
  // Held-out moves (a quarter, never fitted): the estimate is as good there (issue 9: <= 0.3 N).
  EXPECT_GT(int(j["held_out_moves"]), 0.2 * int(j["moves"]));
  EXPECT_LE(double(j["held_out_mean_abs_error_n"]), 0.3);
  EXPECT_LE(double(j["held_out_mean_abs_error_truth_n"]), 0.3);
  // Eq. (22) on the measured current, as the paper regressed it: the same slope (the move means
  // average the inertia out), intercepts that also hold the viscous force at the moves' mean
  // speed, thresholds that hold the acceleration peaks, and a worse estimate on held-out moves.
  const auto& mc = j["measured_current"];
  for (const char* line : {"x+", "x-", "y+", "y-"}) {
    EXPECT_NEAR(double(mc["fits"][line]["slope_n_per_a"]), -7.6, 0.05 * 7.6) << line;
    EXPECT_GT(std::abs(double(mc["fits"][line]["intercept_n"])),
              std::abs(double(j["fits"][line]["intercept_n"])))
        << line;
  }
  for (int a = 0; a < 2; ++a)
    EXPECT_GT(double(mc["thresholds_a"][a]), double(j["thresholds_a"][a]));
  EXPECT_GT(double(mc["held_out_mean_abs_error_n"]), 2.0 * double(j["held_out_mean_abs_error_n"]));
  EXPECT_EQ(rec["device"], "cbm-motus");
  EXPECT_EQ(rec["seed"], 3);
  EXPECT_TRUE(rec.contains("date"));
}

TEST(ZolloCalibration, ClockWithIdentifiedCompensation) {
  const std::string cal = " --calibration " + shared_record();
  const double comp = cli_json("clock --seed 3" + cal)["mean_error_m"];
  const double nocomp = cli_json("clock --seed 3 --no-friction-comp" + cal)["mean_error_m"];
  EXPECT_LE(comp, 0.0022);
  EXPECT_GE(nocomp, 5.0 * comp);
  // Without --calibration the robot calibrates itself first (power-on) and does as well.
  const double self = cli_json("clock --seed 8")["mean_error_m"];
  EXPECT_LE(self, 0.0022);
}

TEST(ZolloCalibration, Backdrivability) {
  const std::string cal = " --calibration " + shared_record();
  const auto comp = cli_json("backdrive --device cbm-motus" + cal);
  const auto nocomp = cli_json("backdrive --device cbm-motus --no-friction-comp" + cal);
  ASSERT_TRUE(comp.contains("min_force_n") && comp.contains("breakaway_force_n"));
  EXPECT_LE(double(comp["min_force_n"]), 0.5);
  EXPECT_GE(double(nocomp["min_force_n"]), 2.0);
  // From rest the compensation has no sign: the breakaway is the static friction either way.
  EXPECT_NEAR(double(comp["breakaway_force_n"]), 0.5 * (2.02 + 2.43), 0.5);
}

TEST(ZolloCalibration, ConstrainedForceFromCurrentMatchesTruth) {
  const std::string cal = " --calibration " + shared_record();
  for (double mass : {0.5, 1.0})
    for (auto [kp, kd] : {std::pair{40.0, 4.0}, std::pair{100.0, 10.0}}) {
      std::ostringstream a;
      a << "constrained --device cbm-motus --seed 3 --mass " << mass << " --kp " << kp << " --kd "
        << kd << cal;
      const auto j = cli_json(a.str());
      ASSERT_TRUE(j.contains("max_error_m") && j.contains("max_force_n") &&
                  j.contains("true_max_force_n"));
      const double est = j["max_force_n"], truth = j["true_max_force_n"];
      EXPECT_NEAR(est, truth, 0.10 * truth) << a.str();
      EXPECT_NEAR(truth, mass * 9.81, 0.15 * mass * 9.81) << a.str();  // the weight, plus dynamics
      // The weight pulls the handle back by about m g / K_P.
      EXPECT_GT(double(j["max_error_m"]), 0.5 * mass * 9.81 / kp) << a.str();
    }
  // Free motion: the currents stay within the free-motion thresholds, so h(I) = 0.
  const auto free = cli_json("constrained --seed 3 --mass 0 --kp 100 --kd 10" + cal);
  EXPECT_LT(double(free["max_force_n"]), 0.5);
}

TEST(ZolloCalibration, BadCalibrationFileIsAConfigError) {
  const std::string dir = tmp_dir("bad");
  std::ifstream in(shared_record());
  json rec = json::parse(in);
  rec["friction"].erase("viscous_ns_per_m");
  const std::string bad = dir + "/bad.json";
  std::ofstream(bad) << rec.dump();
  std::string out, err;
  EXPECT_EQ(run_cli("clock --calibration " + bad, &out, &err), 2);
  EXPECT_NE(err.find(bad), std::string::npos) << err;
  EXPECT_NE(err.find("friction.viscous_ns_per_m"), std::string::npos) << err;
  EXPECT_TRUE(out.empty());
  // Wrong length, non-numbers, another device, not JSON, no file.
  json wrong = json::parse(std::ifstream(shared_record()));
  wrong["friction"]["coulomb_n"] = {1.0};
  std::ofstream(dir + "/len.json") << wrong.dump();
  EXPECT_EQ(run_cli("backdrive --calibration " + dir + "/len.json", nullptr, &err), 2);
  EXPECT_NE(err.find("friction.coulomb_n"), std::string::npos) << err;
  wrong = json::parse(std::ifstream(shared_record()));
  wrong["device"] = "tti-exo";
  std::ofstream(dir + "/dev.json") << wrong.dump();
  EXPECT_EQ(run_cli("constrained --calibration " + dir + "/dev.json", nullptr, &err), 2);
  EXPECT_NE(err.find("device"), std::string::npos) << err;
  std::ofstream(dir + "/text.json") << "not json";
  EXPECT_EQ(run_cli("clock --calibration " + dir + "/text.json", nullptr, &err), 2);
  EXPECT_EQ(run_cli("clock --calibration " + dir + "/missing.json", nullptr, &err), 2);
  // The constrained task needs the force-current part.
  wrong = json::parse(std::ifstream(shared_record()));
  wrong.erase("force_current");
  std::ofstream(dir + "/nofc.json") << wrong.dump();
  EXPECT_EQ(run_cli("constrained --calibration " + dir + "/nofc.json", nullptr, &err), 2);
  EXPECT_NE(err.find("force_current"), std::string::npos) << err;
  EXPECT_EQ(run_cli("clock --calibration " + dir + "/nofc.json --json", &out, &err), 0) << err;
}

TEST(ZolloCalibration, RecordRoundTrips) {
  const auto dev = rehab::model::load_device("cbm-motus");
  const auto a = rehab::experiments::read_calibration(shared_record(), dev);
  const std::string dir = tmp_dir("round");
  rehab::experiments::write_calibration(a, dir + "/again.json");
  const auto b = rehab::experiments::read_calibration(dir + "/again.json", dev);
  EXPECT_EQ(a.friction_model().coulomb, b.friction_model().coulomb);
  EXPECT_EQ(a.friction_model().viscous, b.friction_model().viscous);
  EXPECT_EQ(a.force_current.model.slope_pos, b.force_current.model.slope_pos);
  EXPECT_EQ(a.force_current.model.threshold_a, b.force_current.model.threshold_a);
  EXPECT_EQ(a.date, b.date);
}
