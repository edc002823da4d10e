#include "rehab/experiments/rehab_exos/crosstalk.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/rehab_exos/exos_common.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/json_record.hpp"
#include "rehab/io/output.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr int kCompensated[] = {0, 1, 3};  // J1, J2, J4 carry the spoke sensors
constexpr const char* kNames[] = {"J1", "J2", "J3", "J4"};
// -2 names the unit the record was made on and the joints; -1 (before that) stays readable.
constexpr const char* kCrosstalkFormat = "rehab-crosstalk-calibration-2";
constexpr const char* kCrosstalkFormatWithoutUnit = "rehab-crosstalk-calibration-1";

/// The radical inverse of i in base b (Halton sequence).
double halton(int i, int b) {
  double f = 1.0, r = 0.0;
  for (int k = i; k > 0; k /= b) {
    f /= b;
    r += f * (k % b);
  }
  return r;
}

/// Minimum-jerk moves from pose to pose, each at most `speed` at its peak (1.875 x distance /
/// time) and at least `move` long, then held `hold` seconds.
class PoseSequence final : public task::Exercise {
 public:
  PoseSequence(std::vector<VecJ> poses, double move, double hold, double speed, int m)
      : poses_(std::move(poses)), hold_(hold), x0_(VecT::Zero(m)) {
    double t = 0.0;
    for (size_t k = 0; k < poses_.size(); ++k) {
      const double dist = k == 0 ? 0.0 : (poses_[k] - poses_[k - 1]).cwiseAbs().maxCoeff();
      const double T = std::max(move, 1.875 * dist / speed);
      start_.push_back(t);
      move_.push_back(T);
      t += T + hold;
    }
    duration_ = t;
  }
  double duration() const override { return duration_; }
  /// The pose being approached or held at t, and the time since its move began.
  size_t index(double t) const {
    const auto it = std::upper_bound(start_.begin(), start_.end(), t);
    return it == start_.begin() ? 0 : static_cast<size_t>(it - start_.begin()) - 1;
  }
  /// True over the last `window` seconds of pose k's hold.
  bool averaging(double t, size_t k, double window) const {
    const double end = start_[k] + move_[k] + hold_;
    return t >= end - window && t < end;
  }
  void reference(double t, control::Reference& r) const override {
    const size_t k = index(t);
    const VecJ& to = poses_[k];
    const VecJ& from = k == 0 ? poses_[0] : poses_[k - 1];
    const double s = std::clamp((t - start_[k]) / move_[k], 0.0, 1.0);
    const double b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    r.joint_space = true;
    r.q = from + b * (to - from);
    r.qd.setZero(to.size());
    r.qdd.setZero(to.size());
  }
  const std::vector<task::Segment>& segments() const override { return seg_; }
  const VecT& start() const override { return x0_; }
  VecJ start_configuration(model::RobotModel&) const override { return poses_[0]; }

 private:
  std::vector<VecJ> poses_;
  std::vector<double> start_, move_;
  double hold_, duration_ = 0.0;
  VecT x0_;
  std::vector<task::Segment> seg_;
};

/// A stiff motor-side PD with the model's gravity (the calibration's position hold).
double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

CrosstalkCalibration identify_crosstalk(const model::Device& dev, uint64_t seed) {
  require_rehab_exos(dev, {"crosstalk_identification"}, "identify crosstalk");
  const auto& cfg = dev.config;
  const auto& p = dev.params;
  const int n = cfg.dofs;
  const std::string b = "identification.crosstalk.";
  const int count = static_cast<int>(p.number(b + "poses"));
  const auto lo = p.numbers(b + "min_deg", n), hi = p.numbers(b + "max_deg", n);
  const double move = p.positive(b + "move_s"), hold = p.positive(b + "hold_s");
  const double average = p.positive(b + "average_s");
  const double kp_hold = p.positive(b + "hold_kp_nm_per_rad");
  if (!(average < hold)) throw ConfigError(cfg.yaml_path, b + "average_s", "must be below hold_s");
  // The poses: a Halton sequence over the box (bases 2, 3, 5, 7), the same for every unit.
  const int bases[] = {2, 3, 5, 7};
  std::vector<VecJ> cloud;
  for (int i = 1; i <= count; ++i) {
    VecJ q(n);
    for (int j = 0; j < n; ++j) q[j] = (lo[j] + (hi[j] - lo[j]) * halton(i, bases[j % 4])) * kDeg;
    cloud.push_back(q);
  }
  // Visited in a short path: from the first, always the nearest one not yet visited.
  std::vector<VecJ> poses{cloud[0]};
  std::vector<bool> used(cloud.size(), false);
  used[0] = true;
  for (size_t step = 1; step < cloud.size(); ++step) {
    size_t best = 0;
    double d_best = 1e300;
    for (size_t i = 0; i < cloud.size(); ++i)
      if (!used[i]) {
        const double d = (cloud[i] - poses.back()).cwiseAbs().maxCoeff();
        if (d < d_best) d_best = d, best = i;
      }
    used[best] = true;
    poses.push_back(cloud[best]);
  }
  model::RobotModel model(cfg);
  model.update(poses[0], VecJ::Zero(n));
  VecJ kp = VecJ::Constant(n, kp_hold), kd(n);
  for (int j = 0; j < n; ++j)
    kd[j] = 2.0 * 0.8 * std::sqrt(kp[j] * (cfg.reflected_inertia[j] + model.mass_matrix()(j, j)));
  MotorPd ctl(cfg, model, kp, kd);
  const double speed = p.positive(b + "speed_rad_s");
  PoseSequence ex(poses, move, hold, speed, static_cast<int>(cfg.task_axes.size()));
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  sim::SimulatedRobot plant(cfg, unit, seed * 104729 + 17);
  runtime::SafetySupervisor safety(cfg);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = p.positive("controller.velocity_filter_hz");
  // Per pose: the mean encoder and reading over the last `average` seconds of the hold.
  std::vector<VecJ> q_mean(poses.size(), VecJ::Zero(n)), r_mean(poses.size(), VecJ::Zero(n));
  std::vector<int> samples(poses.size(), 0);
  opt.on_tick = [&](const control::RobotState& s) {
    const size_t k = ex.index(s.t);
    if (!ex.averaging(s.t, k, average)) return;
    q_mean[k] += s.q;
    r_mean[k] += s.meas->joint_torque;
    ++samples[k];
  };
  model::RobotModel log_model(cfg);
  const auto ep = task::run_episode(plant, log_model, ctl, ex, safety, nullptr, opt);
  if (!ep.completed) throw RunFailure(ep.trip.describe(cfg) + " (identify crosstalk aborted)");

  CrosstalkCalibration c;
  c.device = cfg.name;
  c.seed = seed;
  c.unit = io::CalibrationUnit{cfg.name, io::simulated_unit_identity(seed)};
  c.joint_names = cfg.joint_names;
  c.poses = count;
  c.networks.resize(n);
  // Inputs (q^, G^_j) and targets G^_j(q^) - r_j at each pose.
  std::vector<VecJ> q_hat(poses.size()), g_hat(poses.size()), r_pose(poses.size());
  for (size_t k = 0; k < poses.size(); ++k) {
    if (samples[k] == 0) throw RunFailure("identify crosstalk: a pose got no samples");
    const VecJ qm = q_mean[k] / samples[k];
    r_pose[k] = r_mean[k] / samples[k];
    q_hat[k] = qm - r_pose[k].cwiseQuotient(cfg.elastic.stiffness);
    model.update(q_hat[k], VecJ::Zero(n));
    g_hat[k] = model.gravity();
  }
  std::vector<double> before, after;
  c.r_test = 1.0;
  for (int j : kCompensated) {
    Eigen::MatrixXd X(poses.size(), 5);
    std::vector<double> y(poses.size());
    for (size_t k = 0; k < poses.size(); ++k) {
      for (int i = 0; i < 4; ++i) X(k, i) = q_hat[k][i];
      X(k, 4) = g_hat[k][j];
      y[k] = g_hat[k][j] - r_pose[k][j];
    }
    identification::TrainingOptions to;
    to.seed = 1;  // the split and initial weights: fixed, not the unit's seed
    auto res = identification::train_crosstalk_network(X, y, to);
    CrosstalkJoint cj;
    cj.name = kNames[j];
    cj.joint = j;
    cj.report = res.report;
    std::vector<double> tt, tp;
    for (int k : res.report.test_indices) {
      double in[identification::CrosstalkNetwork::kMaxInputs] = {};
      for (int i = 0; i < 5; ++i) in[i] = X(k, i);
      const double pred = res.network.predict(in);
      before.push_back(y[k]);
      after.push_back(y[k] - pred);
      tt.push_back(y[k]);
      tp.push_back(pred);
    }
    c.test_target.push_back(tt);
    c.test_prediction.push_back(tp);
    c.r_test = std::min(c.r_test, res.report.r_test);
    c.networks[j] = res.network;
    c.joints.push_back(std::move(cj));
  }
  c.residual_rms_before_nm = rms(before);
  c.residual_rms_after_nm = rms(after);
  return c;
}

nlohmann::ordered_json crosstalk_json(const CrosstalkCalibration& c) {
  nlohmann::ordered_json j;
  j["r_test"] = c.r_test;
  j["residual_rms_before_nm"] = c.residual_rms_before_nm;
  j["residual_rms_after_nm"] = c.residual_rms_after_nm;
  j["poses"] = c.poses;
  j["paper_r"] = 0.99;
  j["joints"] = nlohmann::ordered_json::array();
  for (const auto& cj : c.joints)
    j["joints"].push_back({{"name", cj.name},
                           {"r_test", cj.report.r_test},
                           {"r_validation", cj.report.r_validation},
                           {"residual_rms_before_nm", cj.report.rms_before_test},
                           {"residual_rms_after_nm", cj.report.rms_after_test},
                           {"train", cj.report.n_train},
                           {"validation", cj.report.n_validation},
                           {"test", cj.report.n_test}});
  j["units"] = {{"residual", "N m"}};
  j["note"] =
      "residual = G^_j(q^) - reading at a static pose (crosstalk, mounting error, offset and the "
      "gravity model's error); r_test = the smallest test-set R over J1, J2, J4";
  return j;
}

void write_crosstalk_calibration(const CrosstalkCalibration& c, const std::string& path) {
  nlohmann::ordered_json j;
  j["format"] = c.unit ? kCrosstalkFormat : kCrosstalkFormatWithoutUnit;
  j["device"] = c.device;
  j["seed"] = c.seed;
  if (c.unit) {
    j["unit"] = io::calibration_unit_json(*c.unit);
    j["joint_names"] = c.joint_names;
  }
  j["poses"] = c.poses;
  j["r_test"] = c.r_test;
  j["residual_rms_before_nm"] = c.residual_rms_before_nm;
  j["residual_rms_after_nm"] = c.residual_rms_after_nm;
  nlohmann::ordered_json nets = nlohmann::ordered_json::object();
  for (const auto& cj : c.joints) {
    const auto& net = *c.networks[cj.joint];
    nets[cj.name] = {{"joint", cj.joint},
                     {"inputs", net.inputs()},
                     {"hidden", net.hidden()},
                     {"r_test", cj.report.r_test},
                     {"residual_rms_before_nm", cj.report.rms_before_test},
                     {"residual_rms_after_nm", cj.report.rms_after_test},
                     {"input_mean", net.input_mean()},
                     {"input_std", net.input_std()},
                     {"output_mean", net.output_mean()},
                     {"output_std", net.output_std()},
                     {"parameters", net.parameters()}};
  }
  j["networks"] = nets;
  j["units"] = {{"residual", "N m"},
                {"inputs", "q1..q4 [rad] (motor side, minus the deflection), G^_j [N m]"}};
  io::write_file_atomic(path, j.dump(2) + "\n");
}

CrosstalkCalibration read_crosstalk_calibration(const std::string& path, const model::Device& dev) {
  const io::JsonRecord r = io::JsonRecord::read(path);
  const std::string format = r.text("format");
  if (format != kCrosstalkFormat && format != kCrosstalkFormatWithoutUnit)
    r.fail("format", std::string("expected '") + kCrosstalkFormat + "' (or the older '" +
                         kCrosstalkFormatWithoutUnit + "')");
  const bool names_unit = format == kCrosstalkFormat;
  const auto& cfg = dev.config;
  // Every key of the format: a network for a joint without a compensated sensor, or any other
  // key, is refused rather than ignored.
  std::vector<std::string> keys = {"format",
                                   "device",
                                   "seed",
                                   "poses",
                                   "r_test",
                                   "residual_rms_before_nm",
                                   "residual_rms_after_nm",
                                   "units.residual",
                                   "units.inputs"};
  if (names_unit) keys.insert(keys.end(), {"unit.device", "unit.identity", "joint_names"});
  for (int j : kCompensated)
    for (const char* f :
         {"joint", "inputs", "hidden", "r_test", "residual_rms_before_nm", "residual_rms_after_nm",
          "input_mean", "input_std", "output_mean", "output_std", "parameters"})
      keys.push_back(std::string("networks.") + kNames[j] + "." + f);
  r.refuse_unknown_keys(keys);
  CrosstalkCalibration c;
  c.source = path;
  c.device = r.text("device");
  if (c.device != cfg.name)
    r.fail("device", "the record is for '" + c.device + "', not '" + cfg.name + "'");
  if (names_unit) {
    c.unit = io::read_calibration_unit(r, c.device);
    r.names("joint_names", cfg.joint_names);
  }
  c.joint_names = cfg.joint_names;
  const auto& seed = r.at("seed");
  if (!seed.is_number_unsigned()) r.fail("seed", "expected a whole number >= 0");
  c.seed = seed.get<uint64_t>();
  // The scores are reported with the run: a correlation lies in [-1, 1], an RMS is >= 0.
  auto correlation = [&](const std::string& key) {
    const double v = r.number(key);
    if (!(v >= -1.0 && v <= 1.0)) r.fail(key, "must lie in [-1, 1]");
    return v;
  };
  auto rms = [&](const std::string& key) {
    const double v = r.number(key);
    if (!(v >= 0.0)) r.fail(key, "must be >= 0");
    return v;
  };
  c.poses = static_cast<int>(r.count("poses", 1, 1000000));
  c.r_test = correlation("r_test");
  c.residual_rms_before_nm = rms("residual_rms_before_nm");
  c.residual_rms_after_nm = rms("residual_rms_after_nm");
  c.networks.resize(cfg.dofs);
  for (int j : kCompensated) {
    const std::string b = std::string("networks.") + kNames[j] + ".";
    if (r.count(b + "joint", 0, cfg.dofs - 1) != j)
      r.fail(b + "joint", "expected " + std::to_string(j));
    using Net = identification::CrosstalkNetwork;
    const int inputs = static_cast<int>(r.count(b + "inputs", 5, 5));  // q1..q4 and G^_j
    const int hidden = static_cast<int>(r.count(b + "hidden", 1, Net::kMaxHidden));
    Net net(inputs, hidden);
    const auto params = r.numbers(b + "parameters", Net::parameter_count(inputs, hidden));
    const auto mean = r.numbers(b + "input_mean", inputs);
    const auto sd = r.numbers(b + "input_std", inputs);
    for (double v : sd)
      if (!(v > 0.0)) r.fail(b + "input_std", "entries must be > 0");
    const double out_sd = r.positive(b + "output_std");
    net.set_parameters(params);
    net.set_standardization(mean, sd, r.number(b + "output_mean"), out_sd);
    CrosstalkJoint cj;
    cj.name = kNames[j];
    cj.joint = j;
    cj.report.r_test = correlation(b + "r_test");
    cj.report.rms_before_test = rms(b + "residual_rms_before_nm");
    cj.report.rms_after_test = rms(b + "residual_rms_after_nm");
    c.networks[j] = net;
    c.joints.push_back(cj);
  }
  return c;
}

CrosstalkCalibration obtain_crosstalk(const model::Device& dev, uint64_t seed,
                                      const std::string& path) {
  return path.empty() ? identify_crosstalk(dev, seed) : read_crosstalk_calibration(path, dev);
}

void plot_crosstalk(const CrosstalkCalibration& c, const std::string& png,
                    const std::string& work_dir) {
  std::ostringstream d;
  for (size_t i = 0; i < c.joints.size(); ++i) {
    for (size_t k = 0; k < c.test_target[i].size(); ++k)
      d << c.test_target[i][k] << " " << c.test_prediction[i][k] << "\n";
    d << "\n\n";
  }
  const std::string dat = work_dir + "/crosstalk.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 800,620 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset title 'Torque-sensor residual on held-out poses: network against target (sec. "
       "II-B)'\nset grid\nset xlabel 'residual G^(q) - reading [N m]'\nset ylabel 'network "
       "output [N m]'\nset key top left\nset size ratio -1\n";
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c"};
  g << "plot x with lines dt 2 lc rgb 'black' title 'ideal'";
  for (size_t i = 0; i < c.joints.size(); ++i) {
    std::ostringstream label;
    label.precision(3);
    label << c.joints[i].name << " (R " << c.joints[i].report.r_test << ")";
    g << ", " << io::gp(dat) << " index " << i << " using 1:2 with points pt 7 ps 0.8 lc rgb '"
      << colours[i % 3] << "' title '" << label.str() << "'";
  }
  g << "\n";
  io::run_gnuplot(g.str(), work_dir + "/crosstalk.gp");
}

}  // namespace rehab::experiments
