// Rehab-Exos pieces checked against something independent of the code under test:
//  - the spoke sensor's stiffness, eq. (1)-(2), by hand from Table I;
//  - the nominal unit's measured natural frequencies against the two-mass closed form with the
//    plant's own link inertia (physics), and the design's inertias against Table V (the device
//    file states it chose them to give Table V's average link inertias);
//  - the virtual wall law, eq. (29), and the controller names;
//  - the crosstalk calibration halves the residual on held-out poses (the contract), and its
//    record reads back to networks that predict bit for bit what the written ones did;
//  - the dynamics compensation lowers the sine test's torque (the contract).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/control/joint_torque.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/experiments/rehab_exos/exos_common.hpp"
#include "rehab/experiments/rehab_exos/haptic_rendering.hpp"
#include "rehab/experiments/rehab_exos/natural_frequencies.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

using namespace rehab;
using rehab::test::cli_json;

namespace {

/// A controller closing the loop on the elastic plant around a held joint-space reference:
/// tick() reads the measurements, updates the controller, writes its command and steps the
/// physics for one control period (no allocation after the first).
struct HeldLoop {
  sim::SimulatedRobot& plant;
  control::Controller& ctl;
  control::Reference ref;
  control::RobotState st;
  HeldLoop(sim::SimulatedRobot& p, control::Controller& c, const VecJ& q) : plant(p), ctl(c) {
    ref.joint_space = true;
    ref.q = q;
    ref.qd.setZero(q.size());
    ref.qdd.setZero(q.size());
  }
  void tick() {
    const auto& m = plant.read();
    st.t = m.t;
    st.q = m.q;
    st.qd.setZero(m.q.size());
    st.meas = &m;
    plant.write(ctl.update(st, ref));
    for (int k = 0; k < plant.substeps(); ++k) plant.step();
  }
};

}  // namespace

TEST(RehabExos, SpokeSensorStiffnessByHand) {
  // Table I: r = 38 mm, L = 24 mm, a = 4 mm; E = 196 GPa. Q = (3r + L)/(6r + 3L) = 138/300.
  double q = 0.0;
  const double k = experiments::spoke_sensor_stiffness(196e9, 0.004, 0.038, 0.024, &q);
  EXPECT_DOUBLE_EQ(q, 0.46);
  const double by_hand = 196e9 * 2.56e-10 * (0.038 + 0.024 * 0.54) / (3.0 * 0.024 * 0.024 * 0.04);
  EXPECT_TRUE(test::near(k, by_hand, 0.0, 1e-12));
  EXPECT_THROW(experiments::spoke_sensor_stiffness(196e9, 0.0, 0.038, 0.024),
               std::invalid_argument);
}

TEST(RehabExos, NominalUnitRingsAtTheTwoMassFrequency) {
  const auto j = cli_json("natural-frequencies --device rehab-exos --set plant.variation.scale=0");
  ASSERT_EQ(j["joints"].size(), 3u);
  const double table_v[] = {19.3930, 18.3501, 39.6797};
  for (size_t i = 0; i < 3; ++i) {
    const auto& f = j["joints"][i];
    // The measured peak against sqrt(k / I_i) from the controller's model (3 % heavier than the
    // plant: its closed form sits ~1.5 % low) within 4 %.
    EXPECT_TRUE(test::near(f["hz"].get<double>(), f["closed_form_hz"].get<double>(), 0.0, 0.04))
        << f["name"];
    // The nominal design against Table V within 5 %.
    EXPECT_TRUE(test::near(f["hz"].get<double>(), table_v[i], 0.0, 0.05)) << f["name"];
  }
  EXPECT_EQ(j["joints"][0]["name"], "J1");
  EXPECT_EQ(j["joints"][2]["name"], "J4");
}

TEST(RehabExos, VirtualWallIsEquation29) {
  VecT p(3), n(3), x(3), xd(3), h(3);
  p << 0.4, 0.0, -0.2;
  n << 0.0, 0.0, -2.0;  // normalized inside
  control::VirtualWall wall(p, n, 20000.0, 7.0);
  x = p;
  x[2] -= 0.003;  // 3 mm in
  xd << 0.1, 0.0, -0.05;
  wall.desired_force(x, xd, h);
  EXPECT_TRUE(test::near(h[2], -(20000.0 * 0.003 + 7.0 * 0.05), 1e-9));
  EXPECT_TRUE(test::near(h[0], 0.0, 1e-12));
  x[2] = p[2] + 0.001;  // outside: nothing
  wall.desired_force(x, xd, h);
  EXPECT_TRUE(test::near(h.norm(), 0.0, 1e-12));
  EXPECT_EQ(control::torque_law_from_name("jtfc3", "--controller"), control::TorqueLaw::kJtfc3);
  EXPECT_THROW(control::torque_law_from_name("jtfc4", "--controller"), ConfigError);
}

TEST(RehabExos, CrosstalkCalibrationHalvesTheHeldOutResidual) {
  for (const char* seed : {"7"}) {  // one unit here; docs/REHAB_EXOS.md has seed 1's numbers
    const auto j = cli_json(std::string("identify crosstalk --device rehab-exos --seed ") + seed);
    const double before = j["residual_rms_before_nm"], after = j["residual_rms_after_nm"];
    // The residual is the sensors' crosstalk, mounting error and offset plus the gravity
    // model's error: about 1 N m RMS on this unit design.
    EXPECT_GT(before, 0.3) << seed;
    EXPECT_LE(after, 0.5 * before) << seed;
    EXPECT_GT(j["r_test"].get<double>(), 0.9) << seed;
  }
}

namespace {
/// A calibration with random networks on J1, J2, J4 (no identification: the record's format).
experiments::CrosstalkCalibration random_calibration(uint64_t seed) {
  core::RandomStream rng(seed, 0);
  experiments::CrosstalkCalibration c;
  c.device = "rehab-exos";
  c.seed = seed;
  c.poses = 414;
  c.networks.resize(4);
  const char* names[] = {"J1", "J2", "J3", "J4"};
  for (int j : {0, 1, 3}) {
    identification::CrosstalkNetwork net(5, 7);
    std::vector<double> p(net.num_parameters()), mean(5), sd(5);
    for (double& v : p) v = rng.normal();
    for (int i = 0; i < 5; ++i) mean[i] = rng.normal(), sd[i] = 0.5 + rng.uniform();
    net.set_parameters(p);
    net.set_standardization(mean, sd, 0.1 * rng.normal(), 0.7);
    c.networks[j] = net;
    experiments::CrosstalkJoint cj;
    cj.name = names[j];
    cj.joint = j;
    cj.report.r_test = 0.99;
    c.joints.push_back(cj);
  }
  return c;
}
}  // namespace

TEST(RehabExos, CrosstalkRecordReadsBackBitForBit) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rehab_xtalk_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "crosstalk_calibration.json").string();
  const auto c = random_calibration(3);
  experiments::write_crosstalk_calibration(c, path);
  const auto dev = model::load_device("rehab-exos");
  const auto r = experiments::read_crosstalk_calibration(path, dev);
  EXPECT_EQ(r.seed, 3u);
  EXPECT_EQ(r.source, path);
  ASSERT_EQ(r.networks.size(), 4u);
  EXPECT_FALSE(r.networks[2].has_value());  // J3: no spoke sensor
  core::RandomStream rng(11, 0);
  for (int j : {0, 1, 3}) {
    ASSERT_TRUE(r.networks[j].has_value());
    for (int k = 0; k < 50; ++k) {
      double in[identification::CrosstalkNetwork::kMaxInputs] = {};
      for (int i = 0; i < 5; ++i) in[i] = 2.0 * rng.normal();
      EXPECT_EQ(r.networks[j]->predict(in), c.networks[j]->predict(in)) << j;
    }
  }
  // Refused, naming the key: another format, another device, a short weight list, a zero
  // scale, a text where a weight goes.
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& key) {
    std::ifstream f(path);
    auto j = nlohmann::json::parse(f);
    edit(j);
    const std::string bad = (dir / "bad.json").string();
    std::ofstream(bad) << j.dump();
    try {
      experiments::read_crosstalk_calibration(bad, dev);
      ADD_FAILURE() << key << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  refused([](nlohmann::json& j) { j["format"] = "rehab-calibration-1"; }, "format");
  refused([](nlohmann::json& j) { j["device"] = "cbm-motus"; }, "device");
  refused([](nlohmann::json& j) { j["networks"]["J2"]["parameters"].erase(0); },
          "networks.J2.parameters");
  refused([](nlohmann::json& j) { j["networks"]["J4"]["input_std"][1] = 0.0; },
          "networks.J4.input_std");
  refused([](nlohmann::json& j) { j["networks"]["J1"]["parameters"][3] = "x"; },
          "networks.J1.parameters");
  refused([](nlohmann::json& j) { j["networks"].erase("J4"); }, "networks.J4");
  // The command line: a missing record is bad input (exit 2) before anything runs.
  std::string out, err;
  EXPECT_EQ(test::run_cli("wall --device rehab-exos --calibration " + (dir / "none.json").string(),
                          &out, &err),
            2);
  std::filesystem::remove_all(dir);
}

TEST(RehabExos, CrosstalkRecordNamesItsUnitAndTheDevicesJoints) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rehab_xtalk_unit_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "crosstalk_calibration.json").string();
  auto c = random_calibration(4);
  c.unit = io::CalibrationUnit{"rehab-exos", "seed 4"};
  c.joint_names = {"J1", "J2", "J3", "J4"};
  experiments::write_crosstalk_calibration(c, path);
  const auto dev = model::load_device("rehab-exos");
  const auto r = experiments::read_crosstalk_calibration(path, dev);
  ASSERT_TRUE(r.unit.has_value());
  EXPECT_EQ(r.unit->device, "rehab-exos");
  EXPECT_EQ(r.unit->identity, "seed 4");
  auto refused_key = [&](const std::function<void(nlohmann::json&)>& edit) {
    std::ifstream f(path);
    auto j = nlohmann::json::parse(f);
    edit(j);
    const std::string bad = (dir / "bad.json").string();
    std::ofstream(bad) << j.dump();
    try {
      experiments::read_crosstalk_calibration(bad, dev);
    } catch (const ConfigError& e) {
      return e.key();
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refused_key([](nlohmann::json&) {}), "accepted");
  EXPECT_EQ(refused_key([](nlohmann::json& j) {
              j["joint_names"] = {"J1", "J2", "J3"};
            }),
            "joint_names");
  EXPECT_EQ(refused_key([](nlohmann::json& j) { j["networks"]["J3"] = j["networks"]["J1"]; }),
            "networks.J3");
  EXPECT_EQ(refused_key([](nlohmann::json& j) { j["unit"]["device"] = "cbm-motus"; }),
            "unit.device");
  // The format before units has neither field: there they are keys it does not have (the
  // first in key order is named).
  EXPECT_EQ(refused_key([](nlohmann::json& j) { j["format"] = "rehab-crosstalk-calibration-1"; }),
            "joint_names");
  std::filesystem::remove_all(dir);
}

TEST(RehabExos, TransparencyAndWallReportTheContractKeys) {
  // A short session: one person, one circle; the keys the issue names, units, and every
  // number finite. (The physics is scored in docs/REHAB_EXOS.md; here: the commands run.)
  const auto t = cli_json(
      "transparency --device rehab-exos --controller jtfc1 --speed slow --subjects 1 "
      "--repetitions 1");
  EXPECT_EQ(t["subjects"], 1);
  ASSERT_EQ(t["mean_torque_nm"].size(), 4u);
  ASSERT_EQ(t["mean_peak_torque_nm"].size(), 4u);
  EXPECT_TRUE(t["completed"].get<bool>());
  for (int j = 0; j < 4; ++j) {
    EXPECT_TRUE(std::isfinite(t["mean_torque_nm"][j].get<double>()));
    // A peak of |tau| over a circle is at least the circle's mean |tau|.
    EXPECT_GE(t["mean_peak_torque_nm"][j].get<double>(), t["mean_torque_nm"][j].get<double>());
  }
  EXPECT_GT(t["ee_force_mean_n"].get<double>(), 0.0);
  EXPECT_GT(t["smoothness"].get<double>(), 0.0);
  // The three controllers on the same two people: paired t-tests for every pair and joint.
  const auto all = cli_json(
      "transparency --device rehab-exos --controller all --speed fast --subjects 2 "
      "--repetitions 1");
  EXPECT_EQ(all["controllers"].size(), 3u);
  ASSERT_EQ(all["t_tests"].size(), 12u);
  for (const auto& tt : all["t_tests"]) {
    EXPECT_EQ(tt["dof"], 1);
    const double p = tt["p"];
    EXPECT_TRUE(p >= 0.0 && p <= 1.0) << tt;
  }
  std::string out, err;
  EXPECT_EQ(test::run_cli("transparency --device rehab-exos --controller jtfc9", &out, &err), 2);
  EXPECT_EQ(test::run_cli("wall --device rehab-exos --stiffness -5", &out, &err), 2);
  EXPECT_EQ(test::run_cli("transparency --device youbot-planar --subjects 1", &out, &err), 2);
}

TEST(RehabExos, WallRendersTheSoftWallStably) {
  // 5 kN/m: the rendered normal force follows eq. (29) to within the contract's 5 N on average
  // (T1-T4 together) and every trial is stable; the slides press at the aimed-at force.
  const auto j =
      cli_json("wall --device rehab-exos --controller jtfc1 --stiffness 5000 --damping 2");
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_LE(j["normal_error_n"].get<double>(), 5.0);
  for (const char* trial : {"T1", "T2", "T3", "T4"}) {
    EXPECT_TRUE(j["trials"][trial]["stable"].get<bool>()) << trial;
    EXPECT_GT(j["trials"][trial]["contact_samples"].get<int>(), 100) << trial;
  }
  EXPECT_TRUE(test::near(j["trials"]["T1"]["mean_normal_force_n"].get<double>(), 22.0, 0.0, 0.15));
  EXPECT_TRUE(test::near(j["trials"]["T2"]["mean_normal_force_n"].get<double>(), 55.0, 0.0, 0.15));
}

TEST(RehabExos, AFasterStrikeMeetsTheWallFasterAndDrivesTheMotorsIntoTheirLimits) {
  // The 40 kN/m wall's strikes (T3, T4) begun on the surface and 2 cm above it (the intent's
  // start, exercise.wall.strike_start_m), on the same unit and experimenter. Physics, not the
  // code's numbers: a start farther out gives the handle more speed where it meets the plane,
  // and stopping the reflected motor inertia (3.7 kg m^2 per joint) in a few millimetres asks for
  // more than the 150 N m drives give, so more of the contact runs with cut commands. Raw sensor
  // readings (no crosstalk networks) keep the test short; the contrast does not depend on them.
  const experiments::CrosstalkCalibration raw;
  auto run = [&](double start_m) {
    const auto dev = model::load_device(
        "rehab-exos", {"exercise.wall.strike_start_m=" + std::to_string(start_m)});
    return experiments::run_wall(dev, 3, control::TorqueLaw::kJtfc1, 40000.0, 10.0, raw);
  };
  const auto near = run(0.0), far = run(0.02);
  ASSERT_EQ(near.trials.size(), 4u);
  ASSERT_EQ(far.trials.size(), 4u);
  for (size_t i = 2; i < 4; ++i) {  // T3, T4
    const auto &a = near.trials[i], &b = far.trials[i];
    ASSERT_TRUE(a.completed && b.completed) << a.name;
    EXPECT_GT(b.contact_speed_m_s, a.contact_speed_m_s) << a.name;
    EXPECT_GT(b.saturated_fraction, a.saturated_fraction) << a.name;
    for (double f : {a.saturated_fraction, b.saturated_fraction}) {
      EXPECT_GE(f, 0.0);
      EXPECT_LE(f, 1.0);
    }
  }
  // T4's press-in (0.22 s) from 2 cm out: at least 0.1 m/s faster than from the surface.
  EXPECT_GT(far.trials[3].contact_speed_m_s, near.trials[3].contact_speed_m_s + 0.1);
  // The slides (T1, T2) do not depend on the strikes' start: the same runs bit for bit.
  EXPECT_EQ(near.trials[0].force_error_norm_n, far.trials[0].force_error_norm_n);
  EXPECT_EQ(near.trials[1].saturated_fraction, far.trials[1].saturated_fraction);
  // The rendering's error grows with the arrival speed (docs/REHAB_EXOS.md, the strike's
  // approach).
  EXPECT_GT(far.trials[3].force_error_norm_n, near.trials[3].force_error_norm_n);
}

TEST(RehabExos, DynamicsCompensationLowersTheSineTestTorque) {
  // Eq. (18): with alpha > 0 the person moving the joints in sines pays less of the links'
  // inertia than with alpha = 0, on every moved joint (J1, J2, J4) (seed 1's numbers are in
  // docs/REHAB_EXOS.md; this is another person and unit).
  for (const char* seed : {"4"}) {
    const auto j = cli_json(std::string("sine-test --device rehab-exos --seed ") + seed);
    ASSERT_TRUE(j["completed"].get<bool>()) << seed;
    EXPECT_GT(j["alpha"].get<double>(), 0.0);
    for (int joint : {0, 1, 3})
      EXPECT_LT(j["mean_torque_nm"][joint].get<double>(),
                j["mean_torque_alpha0_nm"][joint].get<double>())
          << "seed " << seed << " joint " << joint;
  }
}

TEST(RehabExos, TheControllerReportsTheJointsWhoseCommandTheDrivesCut) {
  // At rest with nothing to render no command reaches a limit; a wall 10 cm deep at 40 kN/m
  // asks for 4 kN, far beyond the 150 N m drives, and the cut joints are reported.
  const auto dev = model::load_device("rehab-exos");
  const auto& cfg = dev.config;
  const VecJ q = experiments::reference_pose(dev);
  auto saturated_after = [&](bool deep_wall) {
    sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, 0), 0);
    plant.reset(q);
    model::RobotModel model(cfg);
    control::JointTorqueController ctl(
        cfg, model, experiments::jtfc_options(dev, control::TorqueLaw::kJtfc1, 0.0));
    model.update_kinematics(q);
    VecT n(3);
    n << 0.5, 0.0, -0.866;
    const VecT x = model.ee_position();
    control::VirtualWall wall(x - 0.1 * n, n, 40000.0, 10.0);
    if (deep_wall) ctl.set_task_force(&wall);
    HeldLoop loop(plant, ctl, q);
    for (int k = 0; k < 100; ++k) loop.tick();  // past the bumpless start
    return ctl.saturated_joints();
  };
  EXPECT_EQ(saturated_after(false), 0);
  EXPECT_GE(saturated_after(true), 1);
}

TEST(RehabExos, JointTorqueControllerAndElasticPlantAllocateNothing) {
  // The real-time path: the controller's update (Kalman filters, observers, crosstalk networks,
  // the wall) and the elastic plant's step and read, after the first tick.
  const auto dev = model::load_device("rehab-exos");
  const auto& cfg = dev.config;
  sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, 2), 2);
  const VecJ q = experiments::reference_pose(dev);
  plant.reset(q);
  model::RobotModel model(cfg);
  for (auto law :
       {control::TorqueLaw::kJtfc1, control::TorqueLaw::kJtfc2, control::TorqueLaw::kJtfc3}) {
    control::JointTorqueController ctl(cfg, model, experiments::jtfc_options(dev, law, 0.7));
    std::vector<std::optional<identification::CrosstalkNetwork>> nets(4);
    nets[0] = identification::CrosstalkNetwork();
    ctl.set_crosstalk(nets);
    VecT p(3), n(3);
    p << 0.4, 0.0, -0.2;
    n << 0.5, 0.0, -0.866;
    control::VirtualWall wall(p, n, 40000.0, 10.0);
    ctl.set_task_force(&wall);
    HeldLoop loop(plant, ctl, q);
    loop.tick();
    EXPECT_EQ(test::count_allocations([&] {
                for (int k = 0; k < 200; ++k) loop.tick();
              }),
              0)
        << control::torque_law_name(law);
  }
}
