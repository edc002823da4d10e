// Issue-level scenarios of the foundation: the clock exercise on CBM-Motus with and without
// friction compensation (Zollo 2011 Table 1), --set reaching the plant, safety stops via the CLI,
// determinism.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../test_util.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"

using namespace rehab;

namespace {
double clock_mean(const std::vector<std::string>& sets, uint64_t seed) {
  return experiments::run_clock(model::load_device("cbm-motus", sets), seed).report.mean;
}
// Mean absolute tracking error of each axis over the whole clock exercise [m].
std::pair<double, double> clock_axes(const std::vector<std::string>& sets) {
  const auto run = experiments::run_clock(model::load_device("cbm-motus", sets), 1);
  const auto& log = run.episode.log;
  double ex = 0, ey = 0;
  for (size_t r = 0; r < log.rows(); ++r) {
    ex += std::abs(log.at(r, log.find("x_des_x")) - log.at(r, log.find("x_x")));
    ey += std::abs(log.at(r, log.find("x_des_y")) - log.at(r, log.find("x_y")));
  }
  return {ex / log.rows(), ey / log.rows()};
}
}  // namespace

TEST(Foundation, ClockWithCompensationMeetsZolloTable1WorstTarget) {
  // Each seed a drawn unit, calibrated at power-on as `rehab clock` does (Zollo sec. 4).
  const auto dev = model::load_device("cbm-motus");
  for (uint64_t seed : {1u, 2u, 3u}) {
    const auto friction = experiments::run_calibration(dev, seed, false).friction_model();
    const auto run = experiments::run_clock(dev, seed, &friction);
    ASSERT_TRUE(run.episode.completed);
    EXPECT_LE(run.report.mean, 0.0022) << "seed " << seed;
    ASSERT_EQ(run.report.segments.size(), 8u);
  }
}

TEST(Foundation, ClockWithoutCompensationIsAtLeastFiveTimesWorse) {
  const double comp = clock_mean({}, 1);
  const double nocomp = clock_mean({"controller.friction_compensation=false"}, 1);
  EXPECT_GE(nocomp, 5.0 * comp);
}

TEST(Foundation, FrictionOverridesChangeThePlant) {
  // The two overrides keep the sum over the axes about the same, so look per axis: more friction
  // on an axis, more error on that axis.
  const std::string off = "controller.friction_compensation=false";
  const auto [base_x, base_y] = clock_axes({off});
  const auto [coul_x, coul_y] = clock_axes({off, "plant.friction.coulomb=[3.0,1.5]"});
  const auto [visc_x, visc_y] = clock_axes({off, "plant.friction.viscous=[2.0,6.0]"});
  EXPECT_GT(coul_x, base_x + 0.005);  // +1 N Coulomb on x at K_P = 100 N/m: up to +1 cm
  EXPECT_LT(coul_y, base_y - 0.005);
  EXPECT_LT(visc_x, base_x - 1e-4);
  EXPECT_GT(visc_y, base_y + 1e-4);
}

TEST(Foundation, SameSeedSameNumbersBitForBit) {
  const auto dev = model::load_device("cbm-motus");
  const auto a = experiments::run_clock(dev, 5);
  const auto b = experiments::run_clock(dev, 5);
  const auto c = experiments::run_clock(dev, 6);
  ASSERT_EQ(a.episode.log.rows(), b.episode.log.rows());
  bool all_equal = true, any_diff_c = false;
  for (size_t r = 0; r < a.episode.log.rows(); ++r)
    for (int k = 0; k < a.episode.log.cols(); ++k) {
      all_equal &= a.episode.log.at(r, k) == b.episode.log.at(r, k);
      any_diff_c |= a.episode.log.at(r, k) != c.episode.log.at(r, k);
    }
  EXPECT_TRUE(all_equal);
  EXPECT_TRUE(any_diff_c);
}

TEST(FoundationCli, SafetyForceLimitStopsTheClockWithExitOne) {
  std::string out, err;
  const int rc =
      test::run_cli("clock --device cbm-motus --set safety.max_force_n=0.5 --json", &out, &err);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(err.find("safety stop"), std::string::npos) << err;
  EXPECT_NE(err.find("max_force_n"), std::string::npos) << err;
}

TEST(FoundationCli, BadConfigurationExitsTwoNamingTheKey) {
  std::string err;
  EXPECT_EQ(test::run_cli("clock --set plant.friction.nonsense=1", nullptr, &err), 2);
  EXPECT_NE(err.find("plant.friction.nonsense"), std::string::npos) << err;
  EXPECT_EQ(test::run_cli("clock --set plant.friction.coulomb=[1,2,3]", nullptr, &err), 2);
  EXPECT_NE(err.find("plant.friction.coulomb"), std::string::npos) << err;
  EXPECT_EQ(test::run_cli("clock --device /nonexistent/dev", nullptr, &err), 2);
  EXPECT_EQ(test::run_cli("clock --kp notanumber", nullptr, &err), 2);
}

TEST(FoundationCli, EllipsesJsonHasNinePointsWithTheContractKeys) {
  std::string out;
  ASSERT_EQ(test::run_cli("ellipses --device cbm-motus --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j["points"].size(), 9u);
  for (const auto& p : j["points"]) {
    for (const char* k : {"name", "x", "y", "inertia_norm_kg", "inertia_condition", "accel_norm_s2",
                          "accel_condition", "max_accel_mps2"})
      EXPECT_TRUE(p.contains(k)) << k;
    EXPECT_TRUE(test::near(p["inertia_norm_kg"].get<double>(), 2.026, 0.0, 0.01));
    EXPECT_LE(p["inertia_condition"].get<double>(), 1.001);
  }
  EXPECT_EQ(j["points"][0]["name"], "P1");
}

TEST(FoundationCli, ClockJsonAndOutFolder) {
  const std::string dir = "/tmp/rehab_test_clock_out_" + std::to_string(::getpid());
  std::string out;
  ASSERT_EQ(test::run_cli("clock --device cbm-motus --json --seed 2 --out " + dir, &out), 0);
  const auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j["targets"].size(), 8u);
  EXPECT_EQ(j["targets"][0]["name"], "P2");
  EXPECT_TRUE(j.contains("mean_error_m"));
  EXPECT_TRUE(j.contains("max_error_m"));
  for (const char* f : {"/clock.csv", "/metadata.json", "/clock.png"})
    EXPECT_TRUE(std::ifstream(dir + f).good()) << f;
  std::ifstream csv(dir + "/clock.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t [s],", 0), 0u) << header;
  const auto meta = nlohmann::json::parse(std::ifstream(dir + "/metadata.json"));
  EXPECT_EQ(meta["seed"], 2);
  EXPECT_EQ(meta["device"], "cbm-motus");
  EXPECT_TRUE(meta["parameters"].contains("plant"));
  std::system(("rm -rf " + dir).c_str());
}

TEST(FoundationCli, EllipsesWorkForAnySerialPlanarDevice) {
  // A 2R arm given by path: its inertia is anisotropic and changes over the clock points.
  std::string out;
  ASSERT_EQ(test::run_cli("ellipses --device " + test::data_path("two-link") + " --json", &out), 0);
  const auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j["points"].size(), 9u);
  double kmin = 1e9, kmax = 0;
  for (const auto& p : j["points"]) {
    kmin = std::min(kmin, p["inertia_condition"].get<double>());
    kmax = std::max(kmax, p["inertia_condition"].get<double>());
  }
  EXPECT_GT(kmin, 1.5);
  EXPECT_GT(kmax - kmin, 0.5);
}

// Issue 7, item 8: a run stopped by the safety supervisor leaves a complete --out folder whose
// metadata.json says "completed": false (exit 1), on the planar robot and on the exoskeleton.
TEST(FoundationCli, SafetyStopLeavesACompleteFolderMarkedIncomplete) {
  const std::string base = "/tmp/rehab_stop_" + std::to_string(::getpid());
  const std::vector<std::vector<std::string>> runs = {
      {"clock", "--device", "cbm-motus", "--set", "safety.max_force_n=0.5", "--out",
       base + "/clock"},
      // (a torque limit too low for the calibration mass is refused before the run, exit 2)
      {"passive", "--device", "tti-exo", "--set", "safety.max_joint_velocity=[0.5,0.5]", "--out",
       base + "/passive"}};
  for (const auto& args : runs) {
    std::string err;
    EXPECT_EQ(test::run_cli(args, nullptr, &err), 1) << err;
    EXPECT_NE(err.find("safety"), std::string::npos) << err;
    std::ifstream f(args.back() + "/metadata.json");
    ASSERT_TRUE(f.good()) << args[0];
    const auto meta = nlohmann::json::parse(f);
    EXPECT_FALSE(meta["completed"].get<bool>()) << args[0];
  }
  std::filesystem::remove_all(base);
}
