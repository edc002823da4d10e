// Issue 9: online friction adaptation keeps the clock exercise within Zollo Table 1 on a unit
// whose friction has drifted away from its calibration (Coulomb +30 %, viscous -30 %), and costs
// nothing on a fresh calibration.
#include <gtest/gtest.h>

#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/model/device.hpp"

using namespace rehab;

namespace {

// The drifted unit: the nominal design's Coulomb levels +30 %, viscous -30 % (device file:
// Coulomb 2.02 / 2.43 N, viscous 3.42 / 4.59 N s/m).
const std::vector<std::string> kDrifted = {"plant.friction.coulomb=[2.626,3.159]",
                                           "plant.friction.viscous=[2.394,3.213]"};

double clock_mean(std::vector<std::string> sets, const model::FrictionModel& friction,
                  uint64_t seed, bool adapt) {
  sets.push_back(std::string("controller.friction_adaptation=") + (adapt ? "true" : "false"));
  const auto run = experiments::run_clock(model::load_device("cbm-motus", sets), seed, &friction);
  EXPECT_TRUE(run.episode.completed);
  return run.report.mean;
}

}  // namespace

TEST(FrictionAdaptation, StaleCalibrationIsCaughtUpOnADriftedUnit) {
  // The calibration of the nominal unit (no unit-to-unit variation), as made at the factory.
  const auto nominal = experiments::run_calibration(
                           model::load_device("cbm-motus", {"plant.variation.scale=0"}), 1, false)
                           .friction_model();
  for (uint64_t seed : {1u, 2u}) {
    const double stale = clock_mean(kDrifted, nominal, seed, false);
    const double adapted = clock_mean(kDrifted, nominal, seed, true);
    EXPECT_GT(stale, 0.005) << seed;  // the drift matters: several times Table 1's 2 mm
    EXPECT_LE(adapted, 0.0022) << seed;
  }
}

TEST(FrictionAdaptation, FreshCalibrationIsNotMadeWorse) {
  const auto dev = model::load_device("cbm-motus");
  for (uint64_t seed : {1u, 2u}) {
    const auto fresh = experiments::run_calibration(dev, seed, false).friction_model();
    const double without = clock_mean({}, fresh, seed, false);
    const double with = clock_mean({}, fresh, seed, true);
    EXPECT_LE(with, 1.05 * without) << seed;
  }
}
