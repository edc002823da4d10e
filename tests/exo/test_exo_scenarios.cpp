// TTI-Exo experiments end to end on the simulated plant (Ugurlu 2015): ramp identification
// recovers the plant's friction (also after --set), the proposed position controller beats the
// PID, the DOB estimates the wearer's torque, full compensation lowers the wearer's effort, and
// an unknown load is weighed. Ground truth comes from the plant and the simulated wearer.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/model/device.hpp"
#include "rehab/sim/friction.hpp"
#include "rehab/sim/plant_truth.hpp"

using namespace rehab;

namespace {

/// The ramp identification of unit `seed` (each seed a drawn unit: a task runs on the unit it
/// identified), made once per seed.
const experiments::ExoFrictionResult& identified(uint64_t seed = 1) {
  static std::map<uint64_t, experiments::ExoFrictionResult> cache;
  auto it = cache.find(seed);
  if (it == cache.end())
    it =
        cache.emplace(seed, experiments::identify_exo_friction(model::load_device("tti-exo"), seed))
            .first;
  return it->second;
}

/// The drive gains within 1 % and the friction within 5 % of the drawn unit's truth [N m] (the
/// ramps run through the calibrated drives), viscous within 5 % + `viscous_floor` [N m s/rad].
void expect_within_5pct(const experiments::ExoFrictionResult& r, double viscous_floor = 0.0) {
  sim::LuGreFriction truth(r.unit.friction);
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE(test::near(r.drive.gain[j], r.unit.torque_constant_factor[j], 0, 0.01)) << j;
    EXPECT_TRUE(test::near(r.fits[j].stiction_pos, truth.coulomb(j, 1), 0, 0.05)) << j;
    EXPECT_TRUE(test::near(r.fits[j].stiction_neg, truth.coulomb(j, -1), 0, 0.05)) << j;
    EXPECT_TRUE(test::near(r.fits[j].viscous_pos, truth.viscous(j, 1), viscous_floor, 0.05)) << j;
    EXPECT_TRUE(test::near(r.fits[j].viscous_neg, truth.viscous(j, -1), viscous_floor, 0.05)) << j;
  }
}

}  // namespace

TEST(ExoFriction, RampIdentificationRecoversEq9And10) {
  expect_within_5pct(identified());
}

TEST(ExoFriction, RampIdentificationFollowsAChangedTruth) {
  const auto dev = model::load_device(
      "tti-exo", {"plant.friction.coulomb=[0.6,0.45]", "plant.friction.viscous=[0.12,0.03]",
                  "plant.friction.direction_asymmetry=[-0.2,0.1]", "plant.mass_scale=1.07"});
  // The elbow's viscous level is here a fifteenth of its Coulomb level (a fifth by default): the
  // Coulomb level's warm-up drift over the 30 s of ramps (0.4 %, about 0.002 N m, while the speeds
  // rise) then shows as 0.001 N m s/rad of viscous slope, 3 % of this truth. Over 40 units the
  // elbow's viscous error is 0.0015 N m s/rad at the median whatever the level, so the bound is
  // 5 % plus that floor (docs/TTI_EXO.md).
  expect_within_5pct(experiments::identify_exo_friction(dev, 4), 0.002);
}

TEST(ExoPassive, ProposedKeepsErrorBelowQuarterDegreeAndCutsPeakToPeakBy85Percent) {
  const auto dev = model::load_device("tti-exo");
  const auto pid = experiments::run_passive(dev, 2, false, identified(2).calibration());
  const auto prop = experiments::run_passive(dev, 2, true, identified(2).calibration());
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(prop.max_error_deg[j], 0.25);
    EXPECT_LE(prop.peak_to_peak_error_deg[j], 0.15 * pid.peak_to_peak_error_deg[j]) << j;
  }
}

TEST(ExoActive, DobEstimatesWearerTorqueWithin5PercentAndSoftNeedsLess) {
  const auto dev = model::load_device("tti-exo");
  const auto calibration = identified(3).calibration();
  const auto stiff = experiments::run_active(dev, 3, true, calibration);
  const auto soft = experiments::run_active(dev, 3, false, calibration);
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(stiff.error_pct[j], 5.0) << j;
    EXPECT_LE(soft.error_pct[j], 5.0) << j;
    EXPECT_LT(soft.p2p_est[j], stiff.p2p_est[j]);
    EXPECT_LT(soft.rms_est[j], stiff.rms_est[j]);
    EXPECT_LT(soft.effort_rms[j], stiff.effort_rms[j]) << j;  // Fig. 10: less muscle activity
  }
}

TEST(ExoAssist, FullCompensationLowersEffortBelowGravityAndNoExo) {
  // The paper's cases (Case 2 and 3 compensate the robot and the tip weight, the wearer lifts
  // their own arm) with its 5 kg dumbbell: zeta >= 70 % and phi >= 15 % (paper 72-85 % and
  // 17-25 %), for the stated and a heavier person; with 3 kg the wearer's own arm is a larger
  // share of the load and the ordering still holds. Our full mode (default) also carries the
  // arm's weight: most of the effort goes, at either load.
  using M = experiments::AssistMode;
  const std::string paper = "exercise.assist.full_carries_arm_weight=false";
  struct Case {
    std::vector<std::string> sets;
    double load, zeta_at_least, phi_at_least;
  };
  const std::vector<Case> cases = {
      {{paper}, 5.0, 0.70, 0.15}, {{paper, "subject.body_mass_kg=95"}, 5.0, 0.70, 0.15},
      {{paper}, 3.0, 0.0, 0.0},   {{}, 5.0, 0.85, 0.60},
      {{}, 3.0, 0.85, 0.60},      {{"subject.body_mass_kg=95"}, 3.0, 0.85, 0.60}};
  for (const auto& c : cases) {
    const auto dev = model::load_device("tti-exo", c.sets);
    const auto cal = identified(5).calibration();
    const auto none = experiments::run_assist(dev, 5, M::kNoExo, c.load, false, cal);
    const auto grav = experiments::run_assist(dev, 5, M::kGravity, c.load, false, cal);
    const auto full = experiments::run_assist(dev, 5, M::kFull, c.load, false, cal);
    const std::string what = ::testing::PrintToString(c.sets) + " " + std::to_string(c.load);
    EXPECT_LT(full.effort_rms, grav.effort_rms) << what;
    EXPECT_LT(grav.effort_rms, none.effort_rms) << what;
    EXPECT_LE(full.effort_rms, (1.0 - c.zeta_at_least) * none.effort_rms) << what;
    EXPECT_LE(full.effort_rms, (1.0 - c.phi_at_least) * grav.effort_rms) << what;
  }
}

TEST(ExoAssist, WeighedLoadIsWithin10PercentAndGivesTheSameEffort) {
  const auto dev = model::load_device("tti-exo");
  for (double load : {1.0, 5.0}) {
    using M = experiments::AssistMode;
    const auto known =
        experiments::run_assist(dev, 6, M::kFull, load, false, identified(6).calibration());
    const auto est =
        experiments::run_assist(dev, 6, M::kFull, load, true, identified(6).calibration());
    EXPECT_TRUE(test::near(est.load_estimate_kg, load, 0, 0.10));
    EXPECT_TRUE(test::near(est.effort_rms, known.effort_rms, 0, 0.05));
  }
}

TEST(ExoCli, IdentifyFrictionJsonHasTheContractKeys) {
  std::string out;
  ASSERT_EQ(test::run_cli("identify friction --device tti-exo --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j["joints"].size(), 2u);
  EXPECT_EQ(j["joints"][0]["name"], "shoulder");
  EXPECT_EQ(j["joints"][1]["name"], "elbow");
  for (const char* d : {"pos", "neg"}) {
    EXPECT_TRUE(j["joints"][1][d].contains("stiction_nm"));
    EXPECT_TRUE(j["truth"]["joints"][0][d].contains("viscous_nms_per_rad"));
  }
}

TEST(ExoCalibration, DriveGainPostureWithoutLeverOrAMassTooHeavyIsRefused) {
  // Arm hanging straight down: the hand is on both joints' vertical, no lever on either.
  EXPECT_THROW(experiments::calibrate_drive_gain(
                   model::load_device("tti-exo", {"identification.drive_gain.hold_deg=[0,0]"}), 1),
               ConfigError);
  EXPECT_THROW(experiments::calibrate_drive_gain(
                   model::load_device("tti-exo", {"identification.drive_gain.mass_kg=40"}), 1),
               ConfigError);
}

TEST(ExoCalibration, DriveGainsFollowAChangedTorqueConstantSpread) {
  // With the spread doubled (+-6 %) the calibration follows each unit's gains to 1 %; over five
  // units some gain lies well away from the datasheet's 1, so following it is not a no-op.
  const auto dev = model::load_device("tti-exo", {"plant.variation.torque_constant=0.06"});
  double farthest = 0.0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const auto r = experiments::calibrate_drive_gain(dev, seed);
    const auto unit = sim::draw_unit(dev, seed);
    for (int j = 0; j < 2; ++j) {
      EXPECT_TRUE(test::near(r.gain[j], unit.torque_constant_factor[j], 0, 0.01)) << seed << j;
      farthest = std::max(farthest, std::abs(unit.torque_constant_factor[j] - 1.0));
    }
  }
  EXPECT_GT(farthest, 0.02);
}

TEST(ExoCli, AssistRejectsAnUnknownMode) {
  std::string out, err;
  EXPECT_EQ(test::run_cli("assist --device tti-exo --mode levitate --json", &out, &err), 2);
}

TEST(ExoCli, AssistRefusesALoadTheDrivesCannotCarry) {
  // With the supervisor's torque limit at 30 N m the largest load is below 5 kg: refused before
  // the run (exit 2, the largest load stated), not met by a trip mid-lift.
  std::string out, err;
  EXPECT_EQ(
      test::run_cli("assist --device tti-exo --load-kg 5 --set safety.max_torque_nm=30 --json",
                    &out, &err),
      2);
  EXPECT_NE(err.find("the largest load is"), std::string::npos) << err;
  EXPECT_TRUE(out.empty());
  const auto dev = model::load_device("tti-exo", {"safety.max_torque_nm=30"});
  const double max_load = experiments::max_assist_load_kg(dev);
  EXPECT_GT(max_load, 1.0);
  EXPECT_LT(max_load, 5.0);
  EXPECT_LT(max_load, experiments::max_assist_load_kg(model::load_device("tti-exo")));
}
