// TTI-Exo experiments end to end on the simulated plant (Ugurlu 2015): ramp identification
// recovers the plant's friction (also after --set), the proposed position controller beats the
// PID, the DOB estimates the wearer's torque, full compensation lowers the wearer's effort, and
// an unknown load is weighed. Ground truth comes from the plant and the simulated wearer.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../test_util.hpp"
#include "rehab/experiments/exo.hpp"
#include "rehab/model/device.hpp"
#include "rehab/sim/friction.hpp"

using namespace rehab;

namespace {

const experiments::ExoFrictionResult& identified() {
  static const auto r = experiments::identify_exo_friction(model::load_device("tti-exo"), 1);
  return r;
}

void expect_within_10pct(const experiments::ExoFrictionResult& r, const model::Device& dev) {
  sim::LuGreFriction truth(sim::nominal_unit(dev).friction);
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE(test::near(r.fits[j].stiction_pos, truth.coulomb(j, 1), 0, 0.10)) << j;
    EXPECT_TRUE(test::near(r.fits[j].stiction_neg, truth.coulomb(j, -1), 0, 0.10)) << j;
    EXPECT_TRUE(test::near(r.fits[j].viscous_pos, truth.viscous(j, 1), 0, 0.10)) << j;
    EXPECT_TRUE(test::near(r.fits[j].viscous_neg, truth.viscous(j, -1), 0, 0.10)) << j;
  }
}

}  // namespace

TEST(ExoFriction, RampIdentificationRecoversEq9And10) {
  expect_within_10pct(identified(), model::load_device("tti-exo"));
}

TEST(ExoFriction, RampIdentificationFollowsAChangedTruth) {
  const auto dev = model::load_device(
      "tti-exo", {"plant.friction.coulomb=[0.6,0.45]", "plant.friction.viscous=[0.12,0.03]",
                  "plant.friction.direction_asymmetry=[-0.2,0.1]", "plant.mass_scale=1.07"});
  expect_within_10pct(experiments::identify_exo_friction(dev, 4), dev);
}

TEST(ExoPassive, ProposedKeepsErrorBelowQuarterDegreeAndCutsPeakToPeakBy85Percent) {
  const auto dev = model::load_device("tti-exo");
  const auto pid = experiments::run_passive(dev, 2, false, identified().friction);
  const auto prop = experiments::run_passive(dev, 2, true, identified().friction);
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(prop.max_error_deg[j], 0.25);
    EXPECT_LE(prop.peak_to_peak_error_deg[j], 0.15 * pid.peak_to_peak_error_deg[j]) << j;
  }
}

TEST(ExoActive, DobEstimatesWearerTorqueWithin5PercentAndSoftNeedsLess) {
  const auto dev = model::load_device("tti-exo");
  const auto stiff = experiments::run_active(dev, 3, true, identified().friction);
  const auto soft = experiments::run_active(dev, 3, false, identified().friction);
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(stiff.error_pct[j], 5.0) << j;
    EXPECT_LE(soft.error_pct[j], 5.0) << j;
    EXPECT_LT(soft.p2p_est[j], stiff.p2p_est[j]);
    EXPECT_LT(soft.rms_est[j], stiff.rms_est[j]);
  }
}

TEST(ExoAssist, FullCompensationLowersEffortBelowGravityAndNoExo) {
  for (const auto& sets :
       {std::vector<std::string>{}, std::vector<std::string>{"subject.body_mass_kg=95"}}) {
    const auto dev = model::load_device("tti-exo", sets);
    for (double load : {5.0, 3.0}) {
      using M = experiments::AssistMode;
      const auto none =
          experiments::run_assist(dev, 5, M::kNoExo, load, false, identified().friction);
      const auto grav =
          experiments::run_assist(dev, 5, M::kGravity, load, false, identified().friction);
      const auto full =
          experiments::run_assist(dev, 5, M::kFull, load, false, identified().friction);
      EXPECT_LE(full.effort_rms, 0.3 * none.effort_rms) << load;
      EXPECT_LE(full.effort_rms, 0.85 * grav.effort_rms) << load;
    }
  }
}

TEST(ExoAssist, WeighedLoadIsWithin10PercentAndGivesTheSameEffort) {
  const auto dev = model::load_device("tti-exo");
  for (double load : {1.0, 5.0}) {
    using M = experiments::AssistMode;
    const auto known =
        experiments::run_assist(dev, 6, M::kFull, load, false, identified().friction);
    const auto est = experiments::run_assist(dev, 6, M::kFull, load, true, identified().friction);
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

TEST(ExoCli, AssistRejectsAnUnknownMode) {
  std::string out, err;
  EXPECT_EQ(test::run_cli("assist --device tti-exo --mode levitate --json", &out, &err), 2);
}
