// TTI-Exo experiments (Ugurlu 2015): exercises, friction identification and the three tasks.
#include "rehab/experiments/ugurlu/exo.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/json.hpp"
#include "rehab/human/wearer.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/json_record.hpp"
#include "rehab/io/output.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/friction.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {
namespace {

constexpr double kDeg = kPi / 180.0;

VecJ deg_list(const core::ParamTree& p, const std::string& key, int n) {
  const auto v = p.numbers(key, n);
  VecJ out(n);
  for (int i = 0; i < n; ++i) out[i] = v[i] * kDeg;
  return out;
}

VecJ num_list(const core::ParamTree& p, const std::string& key, int n) {
  const auto v = p.numbers(key, n);
  VecJ out(n);
  for (int i = 0; i < n; ++i) out[i] = v[i];
  return out;
}

void require_exo(const model::Device& dev) {
  if (dev.config.command != model::CommandInterface::kJointTorque || dev.config.dofs != 2)
    throw ConfigError(dev.config.yaml_path, "--device",
                      "this experiment needs a two-joint torque-controlled exoskeleton (tti-exo)");
}

task::EpisodeOptions episode_options(const core::ParamTree& p) {
  task::EpisodeOptions o;
  o.velocity_filter_hz = p.positive("controller.velocity_filter_hz");  // 32 Hz [U] sec. III-B
  return o;
}

size_t ticks_of(const model::DeviceConfig& cfg, double duration) {
  return static_cast<size_t>(std::llround(duration / cfg.control_period_s)) + 2;
}

task::EpisodeResult run_checked(sim::SimulatedRobot& plant, model::RobotModel& model,
                                control::Controller& ctl, const task::Exercise& ex,
                                human::Subject* subject, const model::Device& dev,
                                const std::string& what) {
  runtime::SafetySupervisor safety(plant.config());
  auto res = task::run_episode(plant, model, ctl, ex, safety, subject, episode_options(dev.params));
  if (!res.completed)
    throw RunFailure(res.trip.describe(plant.config()) + " (" + what + " aborted)");
  return res;
}

/// The person's arm alone: the plant without the exoskeleton's link masses (scaled to a
/// negligible 1e-6), rotor inertia and joint friction; the drives command nothing.
/// Without the exoskeleton no exoskeleton workspace applies: the supervisor watches the arm's
/// anatomical range of motion instead (subject.range_*_deg).
model::DeviceConfig arm_only(const model::DeviceConfig& c, const core::ParamTree& p) {
  model::DeviceConfig a = c;
  a.rotor_inertia.setZero();
  a.reflected_inertia.setZero();
  a.safety.joint_position_min = deg_list(p, "subject.range_min_deg", c.dofs);
  a.safety.joint_position_max = deg_list(p, "subject.range_max_deg", c.dofs);
  return a;
}
sim::PlantTruth arm_only(sim::PlantTruth u) {
  u.mass_scale = 1e-6;
  u.friction.coulomb.setZero();
  u.friction.viscous.setZero();
  u.cogging.amplitude_nm.setZero();  // no motor either
  return u;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

double p2p(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return *hi - *lo;
}

/// Writes t and two runs' per-joint series (a's joints, then b's) as gnuplot columns, every 5th
/// tick: the data of the plots that compare two runs joint by joint.
void write_two_runs(const std::string& path, const std::string& header,
                    const std::vector<double>& t, const std::vector<std::vector<double>>& a,
                    const std::vector<std::vector<double>>& b) {
  std::ostringstream d;
  d << header << "\n";
  const size_t rows =
      std::min({t.size(), a.empty() ? 0 : a[0].size(), b.empty() ? 0 : b[0].size()});
  for (size_t k = 0; k < rows; k += 5) {
    d << t[k];
    for (const auto& e : a) d << " " << e[k];
    for (const auto& e : b) d << " " << e[k];
    d << "\n";
  }
  io::write_file_atomic(path, d.str());
}

int col(const core::TrialLog& log, const std::string& name) {
  const int c = log.find(name);
  if (c < 0) throw RunFailure("log has no column " + name);
  return c;
}

/// The exoskeleton plant, the controller's model and the device's wearer strapped to it: what
/// every TTI-Exo task with a person builds first.
struct ExoRig {
  sim::SimulatedRobot plant;
  model::RobotModel model;
  human::Wearer wearer;
  /// The unit and the person of `seed`; `noise_seed` the sensor noise of this run.
  ExoRig(const model::Device& dev, uint64_t seed, uint64_t noise_seed)
      : plant(dev.config, sim::draw_unit(dev, seed), noise_seed),
        model(dev.config),
        wearer(human::WearerParams::from_params(dev.params, dev.config), seed) {
    wearer.attach(plant);
  }
};

/// A dithered position hold (the load weighing and the drive-gain calibration): the keys
/// <prefix>{hold_deg, dither_deg, dither_hz, settle_s, average_s}.
struct HoldSpec {
  VecJ q;
  double dither_rad, dither_hz, settle_s, average_s;
  static HoldSpec from_params(const core::ParamTree& p, const std::string& prefix, int n) {
    return {deg_list(p, prefix + "hold_deg", n), p.non_negative(prefix + "dither_deg") * kDeg,
            p.positive(prefix + "dither_hz"), p.non_negative(prefix + "settle_s"),
            p.positive(prefix + "average_s")};
  }
};

/// Holds `spec` under PID + the calibrated model + DOB feedback and returns the mean over the
/// averaging window of u = T_cmd - T_model, what the model does not explain [N m].
VecJ hold_residual(sim::SimulatedRobot& plant, model::RobotModel& model, human::Wearer* wearer,
                   const ExoCalibration& cal, const model::Device& dev, const HoldSpec& spec,
                   const std::string& what) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs, m = static_cast<int>(cfg.task_axes.size());
  const DitherHoldExercise ex(spec.q, spec.dither_rad, spec.dither_hz,
                              spec.settle_s + spec.average_s, m);
  auto o = control::JointControlOptions::from_params(dev.params, n);
  o.input = control::JointControlOptions::Input::kPid;
  o.dob_feedback = true;
  o.friction_on_reference = true;
  control::JointController ctl(model, cfg.reflected_inertia, cal.friction, o);
  ctl.set_torque_gain(cal.torque_gain);
  const size_t ticks = ticks_of(cfg, ex.duration());
  ctl.reserve(ticks);
  if (wearer) wearer->reset(ticks);
  run_checked(plant, model, ctl, ex, wearer, dev, what);
  VecJ mean = VecJ::Zero(n);
  int cnt = 0;
  for (const auto& r : ctl.records()) {
    if (r.t < spec.settle_s || r.t >= spec.settle_s + spec.average_s) continue;
    mean += r.cmd - r.model;  // u = T_inp - T^_d
    ++cnt;
  }
  if (cnt == 0) throw RunFailure(what + ": empty averaging window");
  return mean / cnt;
}

}  // namespace

// ---------------------------------------------------------------- exercises

JointExercise::JointExercise(int n, int m, double duration) : n_(n), duration_(duration) {
  x0_.setZero(m);
  segments_.push_back({"all", 0.0, duration});
}

VecJ JointExercise::start_configuration(model::RobotModel&) const {
  VecJ q(n_), qd(n_), qdd(n_);
  joint(0.0, q, qd, qdd);
  return q;
}

void JointExercise::reference(double t, control::Reference& r) const {
  r.joint_space = true;
  r.q.resize(n_);
  r.qd.resize(n_);
  r.qdd.resize(n_);
  joint(t, r.q, r.qd, r.qdd);
}

SineExercise::SineExercise(const VecJ& c, double a, double f, double duration, int m)
    : JointExercise(static_cast<int>(c.size()), m, duration), c_(c), a_(a), w_(2.0 * kPi * f) {}

void SineExercise::joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const {
  const double s = std::sin(w_ * t), co = std::cos(w_ * t);
  for (int j = 0; j < n_; ++j) {
    q[j] = c_[j] + a_ * s;
    qd[j] = a_ * w_ * co;
    qdd[j] = -a_ * w_ * w_ * s;
  }
}

MetronomeExercise::MetronomeExercise(const VecJ& rest, const VecJ& amp, double period, int cycles,
                                     int m)
    : JointExercise(static_cast<int>(rest.size()), m, period * cycles),
      rest_(rest),
      amp_(amp),
      period_(period) {}

void MetronomeExercise::joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const {
  const double w = 2.0 * kPi / period_;
  const double tc = std::min(t, duration_);
  for (int j = 0; j < n_; ++j) {
    q[j] = rest_[j] + amp_[j] * std::sin(w * tc);
    qd[j] = t > duration_ ? 0.0 : amp_[j] * w * std::cos(w * tc);
    qdd[j] = t > duration_ ? 0.0 : -amp_[j] * w * w * std::sin(w * tc);
  }
}

DumbbellExercise::DumbbellExercise(const VecJ& low, const VecJ& high, double move, double hold,
                                   int cycles, int m)
    : JointExercise(static_cast<int>(low.size()), m, cycles * 2.0 * (move + hold)),
      low_(low),
      high_(high),
      move_(move),
      hold_(hold) {}

void DumbbellExercise::joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const {
  const double per = 2.0 * (move_ + hold_);
  double tl = std::fmod(std::clamp(t, 0.0, duration_), per);
  if (t >= duration_) tl = per - 1e-9;
  // Minimum jerk (Flash & Hogan): s = 10 u^3 - 15 u^4 + 6 u^5.
  double u = 0.0, dir = 1.0;
  if (tl < move_) {
    u = tl / move_;
  } else if (tl < move_ + hold_) {
    u = 1.0;
  } else if (tl < 2.0 * move_ + hold_) {
    u = (tl - move_ - hold_) / move_;
    dir = -1.0;
  } else {
    u = 1.0;
    dir = -1.0;
  }
  const double s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
  const double ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / move_;
  const double dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (move_ * move_);
  const bool moving = u > 0.0 && u < 1.0;
  for (int j = 0; j < n_; ++j) {
    const double d = high_[j] - low_[j];
    q[j] = dir > 0 ? low_[j] + d * s : high_[j] - d * s;
    qd[j] = moving ? dir * d * ds : 0.0;
    qdd[j] = moving ? dir * d * dds : 0.0;
  }
}

DitherHoldExercise::DitherHoldExercise(const VecJ& q, double a, double f, double duration, int m)
    : JointExercise(static_cast<int>(q.size()), m, duration), q_(q), a_(a), w_(2.0 * kPi * f) {}

void DitherHoldExercise::joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const {
  const double s = std::sin(w_ * t), c = std::cos(w_ * t);
  for (int j = 0; j < n_; ++j) {
    q[j] = q_[j] + a_ * s;
    qd[j] = a_ * w_ * c;
    qdd[j] = -a_ * w_ * w_ * s;
  }
}

// ---------------------------------------------------------------- friction identification

// ---------------------------------------------------------------- calibration

DriveGainResult calibrate_drive_gain(const model::Device& dev, uint64_t seed) {
  require_exo(dev);
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const std::string key = "identification.drive_gain.";
  const HoldSpec spec = HoldSpec::from_params(p, key, n);
  DriveGainResult out;
  out.mass_kg = p.positive(key + "mass_kg");
  model::RobotModel model(cfg);
  model.update(spec.q, VecJ::Zero(n));
  // A point mass m at the hand needs tau = m J^T g (g = +9.81 along world z).
  out.lever_nm_per_kg = model.jacobian().transpose() * cfg.gravity_task();
  const VecJ limit = kLiftMargin * control::ActuatorMap::effort_limit(cfg);
  for (int j = 0; j < n; ++j) {
    // Below 1 cm of horizontal lever the mass says little about this drive.
    if (!(std::abs(out.lever_nm_per_kg[j]) >= 0.098))
      p.fail(key + "hold_deg", "the " + cfg.joint_names[j] +
                                   " joint has (almost) no lever on a mass at the hand in this "
                                   "posture; choose one with the hand away from the joint's "
                                   "vertical");
    const double needed =
        std::abs(model.bias()[j]) + out.mass_kg * std::abs(out.lever_nm_per_kg[j]);
    if (!(needed <= limit[j]))
      p.fail(key + "mass_kg", "the " + cfg.joint_names[j] + " drive cannot hold it in this " +
                                  "posture (needs " + std::to_string(needed) + " N m, limit " +
                                  std::to_string(limit[j]) + " N m)");
  }
  // Before calibration: datasheet gains, no friction known (the friction of the hold is the same
  // empty and loaded and drops out of the difference).
  const ExoCalibration datasheet{VecJ::Ones(n), identification::IdentifiedFriction::zero(n),
                                 std::nullopt};
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  VecJ residual[2];
  double session_s = 0.0;
  for (int phase = 0; phase < 2; ++phase) {
    // One unit, two trials: the loaded one follows the empty one in the session and has its own
    // sensor noise.
    sim::SimulatedRobot plant(cfg, unit, seed * 2654435761ULL + 1000003ULL + phase);
    plant.set_operating_time(session_s);
    if (phase == 1)
      plant.add_body_mass(n - 1, out.mass_kg, plant.ee_site_local(), Eigen::Vector3d::Zero());
    residual[phase] =
        hold_residual(plant, model, nullptr, datasheet, dev, spec, "drive-gain calibration");
    session_s = plant.operating_time();
  }
  out.extra_command_nm = residual[1] - residual[0];
  out.gain.resize(n);
  for (int j = 0; j < n; ++j) {
    out.gain[j] = out.mass_kg * out.lever_nm_per_kg[j] / out.extra_command_nm[j];
    if (!(out.gain[j] > 0.5 && out.gain[j] < 2.0))
      throw RunFailure("drive-gain calibration: the " + cfg.joint_names[j] + " drive delivers " +
                       std::to_string(out.gain[j]) +
                       " x its datasheet torque, outside (0.5, 2): a drive fault, not a gain");
  }
  return out;
}

ExoFrictionResult identify_exo_friction(const model::Device& dev, uint64_t seed) {
  require_exo(dev);
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const int m = static_cast<int>(cfg.task_axes.size());
  const VecJ kp = num_list(p, "identification.kp", n), ki = num_list(p, "identification.ki", n),
             kd = num_list(p, "identification.kd", n);
  ExoFrictionResult out;
  out.drive = calibrate_drive_gain(dev, seed);
  out.unit = sim::draw_unit(dev, seed);
  for (int j = 0; j < n; ++j) {
    const auto sch = control::RampSchedule::from_params(p, j, n);
    sim::SimulatedRobot plant(cfg, out.unit, seed);
    model::RobotModel model(cfg);
    control::RampFrictionController ctl(model, cfg.reflected_inertia, sch, kp, ki, kd,
                                        p.positive("controller.accel_filter_hz"));
    ctl.set_torque_gain(out.drive.gain);
    ctl.reserve(ticks_of(cfg, sch.duration));
    DitherHoldExercise hold(sch.hold, 0.0, 1.0, sch.duration, m);
    run_checked(plant, model, ctl, hold, nullptr, dev, "friction ramp of " + cfg.joint_names[j]);
    std::vector<identification::RampSample> samples;
    size_t w = 0;
    int k = 0;
    for (const auto& r : ctl.records()) {
      while (w < sch.sweeps.size() && r.t >= sch.sweeps[w].t1) ++w;
      if (w >= sch.sweeps.size()) break;
      if (r.t < sch.sweeps[w].t0) continue;
      if (k++ % 5 != 0) continue;  // 200 Hz is plenty for a steady-speed window
      samples.push_back({r.v, r.cmd - r.g_model, r.g_model});
    }
    out.fits.push_back(identification::fit_ramp_friction(samples));
    out.samples.push_back(std::move(samples));
  }
  out.friction = identification::to_identified(out.fits);
  return out;
}

nlohmann::ordered_json exo_friction_json(const ExoFrictionResult& r, const model::Device& dev) {
  const auto& cfg = dev.config;
  sim::LuGreFriction truth(r.unit.friction);
  nlohmann::ordered_json id = nlohmann::ordered_json::array(), tr = nlohmann::ordered_json::array();
  // Scored against the unit's true friction [N m]: the ramps ran through the calibrated drives,
  // so the drive-gain calibration's error is part of the score.
  std::vector<double> stiction_err, viscous_err, gain_err;
  auto pct = [](double id_v, double truth_v) { return 100.0 * std::abs(id_v - truth_v) / truth_v; };
  for (int j = 0; j < cfg.dofs; ++j) {
    const auto& f = r.fits[j];
    gain_err.push_back(pct(r.drive.gain[j], r.unit.torque_constant_factor[j]));
    stiction_err.push_back(pct(f.stiction_pos, truth.coulomb(j, 1.0)));
    stiction_err.push_back(pct(f.stiction_neg, truth.coulomb(j, -1.0)));
    viscous_err.push_back(pct(f.viscous_pos, truth.viscous(j, 1.0)));
    viscous_err.push_back(pct(f.viscous_neg, truth.viscous(j, -1.0)));
    id.push_back(
        {{"name", cfg.joint_names[j]},
         {"pos", {{"stiction_nm", f.stiction_pos}, {"viscous_nms_per_rad", f.viscous_pos}}},
         {"neg", {{"stiction_nm", f.stiction_neg}, {"viscous_nms_per_rad", f.viscous_neg}}},
         {"stribeck_excess_pos_nm", f.excess_pos},
         {"stribeck_excess_neg_nm", f.excess_neg},
         {"gravity_error", f.gravity_error},
         {"fit_rms_nm", f.rms_residual}});
    tr.push_back(
        {{"name", cfg.joint_names[j]},
         {"pos",
          {{"stiction_nm", truth.coulomb(j, 1.0)}, {"viscous_nms_per_rad", truth.viscous(j, 1.0)}}},
         {"neg",
          {{"stiction_nm", truth.coulomb(j, -1.0)},
           {"viscous_nms_per_rad", truth.viscous(j, -1.0)}}},
         {"torque_gain_factor", r.unit.torque_constant_factor[j]}});
  }
  return {
      {"joints", id},
      {"drive_gain",
       {{"gain", r.drive.gain},
        {"calibration_mass_kg", r.drive.mass_kg},
        {"lever_nm_per_kg", r.drive.lever_nm_per_kg},
        {"extra_command_nm", r.drive.extra_command_nm}}},
      {"score",
       {{"stiction_abs_error_pct", stiction_err},
        {"viscous_abs_error_pct", viscous_err},
        {"drive_gain_abs_error_pct", gain_err},
        {"order",
         "friction: joint 0 +, joint 0 -, joint 1 +, joint 1 -, vs the true N m; drive gain: per "
         "joint, vs truth.joints[].torque_gain_factor"}}},
      {"truth",
       {{"joints", tr},
        {"note",
         "the unit's friction when cold, mean over the travel (ripple and warm-up "
         "excluded)"}}}};
}

void plot_exo_friction(const ExoFrictionResult& r, const model::Device& dev,
                       const std::string& png5, const std::string& png6, const std::string& work) {
  const auto& cfg = dev.config;
  const auto& f = r.friction;
  std::ostringstream s5, s6;
  s5 << "set terminal pngcairo size 1100,450 font 'Sans,10'\nset output " << io::gp(png5) << "\n"
     << "set multiplot layout 1,2 title 'Friction identification (Ugurlu Fig. 5)'\nset grid\n"
     << "set xlabel 'angular velocity [rad/s]'\nset ylabel 'frictional torque [N m]'\n";
  s6 << "set terminal pngcairo size 1100,450 font 'Sans,10'\nset output " << io::gp(png6) << "\n"
     << "set multiplot layout 1,2 title 'Friction remaining after compensation with eq. (9)-(12) "
        "(Ugurlu Fig. 6)'\nset grid\nset yrange [-0.6:0.6]\n"
     << "set xlabel 'angular velocity [rad/s]'\nset ylabel 'remaining torque [N m]'\n";
  for (int j = 0; j < cfg.dofs; ++j) {
    const std::string data = work + "/friction_" + cfg.joint_names[j] + ".dat";
    const std::string model = work + "/friction_model_" + cfg.joint_names[j] + ".dat";
    std::ostringstream d, mo;
    d << "# v[rad/s] friction[Nm] remaining[Nm]\n";
    for (const auto& smp : r.samples[j]) {
      // Friction = residual minus the identified gravity error (what eq. 9-10 describe).
      const double fr = smp.residual - f.gravity_error[j] * smp.g_model;
      d << smp.v << " " << fr << " " << fr - f.torque(j, smp.v, 0.0) << "\n";
    }
    mo << "# v[rad/s] line_eq9_10[Nm] fit_with_stribeck[Nm]\n";
    for (int k = -400; k <= 400; ++k) {
      const double v = k * 0.0055;
      if (k == 0) {
        mo << "\n";
        continue;
      }
      mo << v << " " << f.torque(j, v, 0.0) << " " << f.fitted(j, v) << "\n";
    }
    io::write_file_atomic(data, d.str());
    io::write_file_atomic(model, mo.str());
    s5 << "set title '" << cfg.joint_names[j] << " joint'\n"
       << "plot " << io::gp(data)
       << " using 1:2 with points pt 7 ps 0.3 lc rgb '#6a3d9a' title 'data', " << io::gp(model)
       << " using 1:2 with lines lw 2 lc rgb '#17becf' title 'identified eq. (9)-(10)', "
       << io::gp(model)
       << " using 1:3 with lines lw 1 dt 2 lc rgb '#333333' title 'fit incl. Stribeck'\n";
    s6 << "set title '" << cfg.joint_names[j] << " joint'\n"
       << "plot " << io::gp(data)
       << " using 1:3 with points pt 7 ps 0.3 lc rgb '#6a3d9a' notitle\n";
  }
  s5 << "unset multiplot\n";
  s6 << "unset multiplot\n";
  io::run_gnuplot(s5.str(), work + "/fig5.gp");
  io::run_gnuplot(s6.str(), work + "/fig6.gp");
}

namespace {
// /3 names the unit the record was made on; /2 (before units were recorded) stays readable.
constexpr const char* kExoFormat = "rehab-exo-calibration/3";
constexpr const char* kExoFormatWithoutUnit = "rehab-exo-calibration/2";

}  // namespace

nlohmann::ordered_json exo_calibration_json(const ExoFrictionResult& r, const model::Device& dev,
                                            uint64_t seed) {
  const auto& f = r.friction;
  nlohmann::ordered_json fits = nlohmann::ordered_json::array();
  for (const auto& fit : r.fits) fits.push_back({{"rms_residual_nm", fit.rms_residual}});
  return {{"format", kExoFormat},
          {"device", dev.config.name},
          {"seed", seed},
          {"unit", io::calibration_unit_json({dev.config.name, io::simulated_unit_identity(seed)})},
          {"joint_names", dev.config.joint_names},
          {"drive",
           {{"torque_gain", core::to_json_list(r.drive.gain)},
            {"calibration_mass_kg", r.drive.mass_kg}}},
          {"friction",
           {{"stiction_pos_nm", core::to_json_list(f.stiction_pos)},
            {"viscous_pos_nms_per_rad", core::to_json_list(f.viscous_pos)},
            {"stiction_neg_nm", core::to_json_list(f.stiction_neg)},
            {"viscous_neg_nms_per_rad", core::to_json_list(f.viscous_neg)},
            {"stribeck_excess_pos_nm", core::to_json_list(f.stribeck_excess_pos)},
            {"stribeck_excess_neg_nm", core::to_json_list(f.stribeck_excess_neg)},
            {"stribeck_velocity_pos_rad_s", core::to_json_list(f.stribeck_velocity_pos)},
            {"stribeck_velocity_neg_rad_s", core::to_json_list(f.stribeck_velocity_neg)},
            {"gravity_error", core::to_json_list(f.gravity_error)}}},
          {"fits", fits}};
}

ExoCalibration read_exo_calibration(const std::string& path, const model::Device& dev) {
  const io::JsonRecord r = io::JsonRecord::read(path);
  const std::string format = r.text("format");
  if (format != kExoFormat && format != kExoFormatWithoutUnit)
    r.fail("format", std::string("expected '") + kExoFormat + "' (or the older '" +
                         kExoFormatWithoutUnit +
                         "'; a record of `rehab identify friction` on this device)");
  const bool names_unit = format == kExoFormat;
  std::vector<std::string> keys = {"format",
                                   "device",
                                   "seed",
                                   "joint_names",
                                   "drive.torque_gain",
                                   "drive.calibration_mass_kg",
                                   "fits[].rms_residual_nm"};
  if (names_unit) keys.insert(keys.end(), {"unit.device", "unit.identity"});
  for (const char* f :
       {"stiction_pos_nm", "viscous_pos_nms_per_rad", "stiction_neg_nm", "viscous_neg_nms_per_rad",
        "stribeck_excess_pos_nm", "stribeck_excess_neg_nm", "stribeck_velocity_pos_rad_s",
        "stribeck_velocity_neg_rad_s", "gravity_error"})
    keys.push_back(std::string("friction.") + f);
  r.refuse_unknown_keys(keys);
  if (r.text("device") != dev.config.name)
    r.fail("device", "the record is for '" + r.text("device") + "', not '" + dev.config.name + "'");
  const auto& seed = r.at("seed");
  if (!seed.is_number_unsigned()) r.fail("seed", "expected a whole number >= 0");
  // Every per-joint list is in the record's joint order: it must be the device's.
  r.names("joint_names", dev.config.joint_names);
  const int n = dev.config.dofs;
  ExoCalibration cal;
  if (names_unit) cal.unit = io::read_calibration_unit(r, dev.config.name);
  cal.torque_gain = r.vec("drive.torque_gain", n);
  for (int j = 0; j < n; ++j)
    if (!(cal.torque_gain[j] > 0.5 && cal.torque_gain[j] < 2.0))
      r.fail("drive.torque_gain", "entries must lie in (0.5, 2) (delivered / datasheet torque)");
  auto& f = cal.friction;
  // Every level the compensation applies is >= 0 (the fit's bounds, ramp_friction.cpp); the
  // Stribeck velocity divides (eq. 9-10 with the Stribeck term): > 0.
  f.stiction_pos = r.non_negative_vec("friction.stiction_pos_nm", n);
  f.viscous_pos = r.non_negative_vec("friction.viscous_pos_nms_per_rad", n);
  f.stiction_neg = r.non_negative_vec("friction.stiction_neg_nm", n);
  f.viscous_neg = r.non_negative_vec("friction.viscous_neg_nms_per_rad", n);
  f.stribeck_excess_pos = r.non_negative_vec("friction.stribeck_excess_pos_nm", n);
  f.stribeck_excess_neg = r.non_negative_vec("friction.stribeck_excess_neg_nm", n);
  f.stribeck_velocity_pos = r.non_negative_vec("friction.stribeck_velocity_pos_rad_s", n);
  f.stribeck_velocity_neg = r.non_negative_vec("friction.stribeck_velocity_neg_rad_s", n);
  for (int j = 0; j < n; ++j) {
    if (!(f.stribeck_velocity_pos[j] > 0.0))
      r.fail("friction.stribeck_velocity_pos_rad_s", "entries must be > 0");
    if (!(f.stribeck_velocity_neg[j] > 0.0))
      r.fail("friction.stribeck_velocity_neg_rad_s", "entries must be > 0");
  }
  f.gravity_error = r.vec("friction.gravity_error", n);
  for (int j = 0; j < n; ++j)
    if (!(std::abs(f.gravity_error[j]) < 1.0))
      r.fail("friction.gravity_error", "entries must lie in (-1, 1)");
  return cal;
}

ExoCalibration obtain_exo_calibration(const model::Device& dev, uint64_t seed,
                                      const std::string& path) {
  if (path.empty()) return identify_exo_friction(dev, seed).calibration();
  return read_exo_calibration(path, dev);
}

std::string exo_friction_samples_csv(const ExoFrictionResult& r, const model::Device& dev) {
  std::ostringstream csv;
  csv << "joint [-],v [rad/s],residual [N m],g_model [N m]\n";
  for (int k = 0; k < dev.config.dofs; ++k)
    for (const auto& s : r.samples[k])
      csv << k << "," << s.v << "," << s.residual << "," << s.g_model << "\n";
  return csv.str();
}

void print_exo_friction_table(const ExoFrictionResult& r, const model::Device& dev, uint64_t seed) {
  const auto j = exo_friction_json(r, dev);
  // Paper eq. (9)-(10).
  const double paper[2][4] = {{0.368, 0.067, 0.236, 0.056}, {0.355, 0.078, 0.225, 0.068}};
  std::cout << "Ramp friction identification on " << dev.config.name
            << " (Ugurlu 2015 sec. III-D, eq. 9-10), seed " << seed << "\n"
            << std::left << std::setw(10) << "joint" << std::setw(6) << "dir" << std::setw(16)
            << "stiction [N m]" << std::setw(12) << "truth" << std::setw(12) << "paper"
            << std::setw(20) << "viscous [N m s/rad]" << std::setw(12) << "truth"
            << "paper\n";
  for (int k = 0; k < dev.config.dofs; ++k) {
    for (int d = 0; d < 2; ++d) {
      const char* dn = d == 0 ? "pos" : "neg";
      const auto& id = j["joints"][k][dn];
      const auto& tr = j["truth"]["joints"][k][dn];
      std::cout << std::setw(10) << dev.config.joint_names[k] << std::setw(6) << dn << std::setw(16)
                << std::setprecision(4) << id["stiction_nm"].get<double>() << std::setw(12)
                << tr["stiction_nm"].get<double>() << std::setw(12)
                << (k < 2 ? paper[k][2 * d] : 0.0) << std::setw(20)
                << id["viscous_nms_per_rad"].get<double>() << std::setw(12)
                << tr["viscous_nms_per_rad"].get<double>() << (k < 2 ? paper[k][2 * d + 1] : 0.0)
                << "\n";
    }
    std::cout << "  gravity model error kappa (plant/model - 1): " << r.fits[k].gravity_error
              << ", fit rms " << r.fits[k].rms_residual << " N m\n";
  }
}

// ---------------------------------------------------------------- patient-passive

PassiveRun run_passive(const model::Device& dev, uint64_t seed, bool proposed,
                       const ExoCalibration& calibration) {
  require_exo(dev);
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs, m = static_cast<int>(cfg.task_axes.size());
  ExoRig rig(dev, seed, seed);
  auto& [plant, model, wearer] = rig;
  wearer.set_passive();
  auto o = control::JointControlOptions::from_params(p, n);
  o.input = control::JointControlOptions::Input::kPid;
  if (proposed) {
    o.dob_feedback = true;
    o.friction_on_reference = true;
  } else {
    o.inertia = o.coriolis = o.gravity = o.friction = false;
    o.dob_feedback = false;
  }
  control::JointController ctl(model, cfg.reflected_inertia, calibration.friction, o);
  ctl.set_torque_gain(calibration.torque_gain);
  const double duration = p.positive("exercise.passive.duration_s");
  SineExercise ex(deg_list(p, "exercise.passive.centre_deg", n),
                  p.positive("exercise.passive.amplitude_deg") * kDeg,
                  p.positive("exercise.passive.frequency_hz"), duration, m);
  wearer.reset(ticks_of(cfg, duration));
  const auto res = run_checked(plant, model, ctl, ex, &wearer, dev, "passive task");
  PassiveRun out;
  // Scored after the first 2 s (start transient of the integrators; Fig. 12 starts at 3 s).
  out.eval_from_s = 2.0;
  const auto& log = res.log;
  out.error_deg.resize(n);
  std::vector<int> cd(n), ct(n);
  for (int j = 0; j < n; ++j) {
    cd[j] = col(log, "q_des_" + cfg.joint_names[j]);
    ct[j] = col(log, "q_true_" + cfg.joint_names[j]);
  }
  std::vector<std::vector<double>> scored(n);
  for (size_t r = 0; r < log.rows(); ++r) {
    const double t = log.at(r, res.col_t);
    out.t.push_back(t);
    for (int j = 0; j < n; ++j) {
      const double e = (log.at(r, cd[j]) - log.at(r, ct[j])) / kDeg;
      out.error_deg[j].push_back(e);
      if (t >= out.eval_from_s) scored[j].push_back(e);
    }
  }
  for (int j = 0; j < n; ++j) {
    double mx = 0;
    for (double e : scored[j]) mx = std::max(mx, std::abs(e));
    out.max_error_deg.push_back(mx);
    out.peak_to_peak_error_deg.push_back(p2p(scored[j]));
  }
  return out;
}

nlohmann::ordered_json passive_json(const PassiveRun& r) {
  return {{"max_error_deg", r.max_error_deg}, {"peak_to_peak_error_deg", r.peak_to_peak_error_deg}};
}

void plot_passive(const PassiveRun& pid, const PassiveRun& prop, const model::Device& dev,
                  const std::string& png, const std::string& work) {
  const auto& cfg = dev.config;
  const std::string data = work + "/passive_error.dat";
  write_two_runs(data, "# t[s] pid_err[deg] x n, proposed_err[deg] x n", pid.t, pid.error_deg,
                 prop.error_deg);
  const int n = cfg.dofs;
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 font 'Sans,10'\nset output " << io::gp(png) << "\n"
    << "set multiplot layout " << n
    << ",1 title 'Patient-passive task: joint error (Ugurlu Fig. 12), "
       "sine 5 deg at 0.3 Hz'\nset grid\nset xlabel 't [s]'\nset ylabel 'error [deg]'\n"
    << "set xrange [" << pid.eval_from_s << ":*]\n";  // the scored part (Fig. 12 starts at 3 s)
  for (int j = n - 1; j >= 0; --j) {
    const double red =
        100.0 * (1.0 - prop.peak_to_peak_error_deg[j] / pid.peak_to_peak_error_deg[j]);
    s << "set title sprintf('" << cfg.joint_names[j] << ": peak-to-peak error %.0f %% lower', "
      << red << ")\nplot " << io::gp(data) << " using 1:" << 2 + j
      << " with lines lw 1.5 lc rgb '#2ca02c' title 'PID', '' using 1:" << 2 + n + j
      << " with lines lw 1.5 dt 2 lc rgb '#6a3d9a' title 'proposed'\n";
  }
  s << "unset multiplot\n";
  io::run_gnuplot(s.str(), work + "/fig12.gp");
}

// ---------------------------------------------------------------- patient-active

ActiveRun run_active(const model::Device& dev, uint64_t seed, bool stiff,
                     const ExoCalibration& calibration) {
  require_exo(dev);
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs, m = static_cast<int>(cfg.task_axes.size());
  ExoRig rig(dev, seed, seed);
  auto& [plant, model, wearer] = rig;
  const MetronomeExercise ex(deg_list(p, "exercise.active.rest_deg", n),
                             deg_list(p, "exercise.active.amplitude_deg", n),
                             p.positive("exercise.active.period_s"),
                             static_cast<int>(p.positive("exercise.active.cycles")), m);
  wearer.set_active([&ex](double t, VecJ& q, VecJ& qd) {
    VecJ qdd(q.size());
    ex.joint(t, q, qd, qdd);
  });
  auto o = control::JointControlOptions::from_params(p, n);
  o.input = control::JointControlOptions::Input::kSpring;
  o.spring_k = num_list(p, stiff ? "controller.spring.stiff_k" : "controller.spring.soft_k", n);
  o.spring_b = num_list(p, "controller.spring.b", n);
  o.dob_feedback = false;  // force control: the DOB only estimates (sec. III-C)
  control::JointController ctl(model, cfg.reflected_inertia, calibration.friction, o);
  ctl.set_torque_gain(calibration.torque_gain);
  const size_t ticks = ticks_of(cfg, ex.duration());
  ctl.reserve(ticks);
  wearer.reset(ticks);
  run_checked(plant, model, ctl, ex, &wearer, dev, "active task");
  ActiveRun out;
  out.est.resize(n);
  out.truth.resize(n);
  out.effort.resize(n);
  const auto& cr = ctl.records();
  const auto& wr = wearer.records();
  const size_t N = std::min(cr.size(), wearer.complete());
  const double T = cfg.control_period_s;
  std::vector<std::vector<double>> err(n);
  for (size_t k = 0; k < N; ++k) {
    if (std::abs(cr[k].t - wr[k].t) > 0.5 * T) throw RunFailure("active task: records out of step");
    out.t.push_back(cr[k].t);
    for (int j = 0; j < n; ++j) {
      out.est[j].push_back(cr[k].dob[j]);
      out.truth[j].push_back(wr[k].interaction[j]);
      out.effort[j].push_back(std::abs(wr[k].muscle[j]) / wearer.max_voluntary_torque()[j]);
    }
  }
  const VecJ effort = wearer.effort_rms(0.5, ex.duration() + 1.0);
  out.effort_rms.assign(effort.data(), effort.data() + effort.size());
  // Scored after 0.5 s (DOB and filters start from rest).
  for (int j = 0; j < n; ++j) {
    std::vector<double> e, est, tr;
    for (size_t k = 0; k < out.t.size(); ++k) {
      if (out.t[k] < 0.5) continue;
      e.push_back(out.est[j][k] - out.truth[j][k]);
      est.push_back(out.est[j][k]);
      tr.push_back(out.truth[j][k]);
    }
    out.error_pct.push_back(100.0 * rms(e) / rms(tr));
    out.rms_est.push_back(rms(est));
    out.p2p_est.push_back(p2p(est));
    out.rms_true.push_back(rms(tr));
    out.p2p_true.push_back(p2p(tr));
  }
  return out;
}

nlohmann::ordered_json active_json(const ActiveRun& r) {
  return {{"torque_estimate_error_pct", r.error_pct}, {"human_torque_rms_nm", r.rms_est},
          {"human_torque_p2p_nm", r.p2p_est},         {"human_torque_true_rms_nm", r.rms_true},
          {"human_torque_true_p2p_nm", r.p2p_true},   {"effort_rms_per_joint", r.effort_rms}};
}

void plot_active_effort(const ActiveRun& stiff, const ActiveRun& soft, const model::Device& dev,
                        const std::string& png, const std::string& work) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const std::string data = work + "/active_effort.dat";
  write_two_runs(data, "# t[s] stiff_effort[-] x n, soft_effort[-] x n", stiff.t, stiff.effort,
                 soft.effort);
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 font 'Sans,10'\nset output " << io::gp(png) << "\n"
    << "set multiplot layout " << n
    << ",1 title 'Patient-active task: muscle activity of the wearer, |muscle torque| / MVT "
       "(Ugurlu Fig. 10)'\nset grid\nset xlabel 't [s]'\nset ylabel 'normalized activity [-]'\n";
  for (int j = n - 1; j >= 0; --j)
    s << "set title sprintf('" << cfg.joint_names[j] << ": RMS stiff %.3f, soft %.3f', "
      << stiff.effort_rms[j] << ", " << soft.effort_rms[j] << ")\nplot " << io::gp(data)
      << " using 1:" << 2 + j
      << " with lines lw 1.5 lc rgb '#2ca02c' title 'stiff', '' using 1:" << 2 + n + j
      << " with lines lw 1.5 dt 2 lc rgb '#6a3d9a' title 'soft'\n";
  s << "unset multiplot\n";
  io::run_gnuplot(s.str(), work + "/fig10.gp");
}

void plot_active(const ActiveRun& stiff, const ActiveRun& soft, const model::Device& dev,
                 const std::string& png, const std::string& work) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,800 font 'Sans,10'\nset output " << io::gp(png) << "\n"
    << "set multiplot layout 2," << n
    << " title 'Patient-active task: DOB estimate vs true wearer torque (Ugurlu Fig. 11)'\n"
    << "set grid\nset xlabel 't [s]'\nset ylabel 'human torque [N m]'\n";
  int idx = 0;
  for (const ActiveRun* r : {&stiff, &soft}) {
    const std::string name = idx == 0 ? "stiff" : "soft";
    const std::string data = work + "/active_" + name + ".dat";
    std::ostringstream d;
    for (size_t k = 0; k < r->t.size(); k += 5) {
      d << r->t[k];
      for (int j = 0; j < n; ++j) d << " " << r->est[j][k] << " " << r->truth[j][k];
      d << "\n";
    }
    io::write_file_atomic(data, d.str());
    for (int j = n - 1; j >= 0; --j)
      s << "set title sprintf('" << cfg.joint_names[j] << ", " << name
        << " spring (error %.1f %%)', " << r->error_pct[j] << ")\nplot " << io::gp(data)
        << " using 1:" << 2 + 2 * j
        << " with lines lw 1.5 lc rgb '#17becf' title 'DOB', '' using 1:" << 3 + 2 * j
        << " with lines lw 1.5 dt 2 lc rgb '#6a3d9a' title 'true (strap torque)'\n";
    ++idx;
  }
  s << "unset multiplot\n";
  io::run_gnuplot(s.str(), work + "/fig11.gp");
}

// ---------------------------------------------------------------- power assistance

AssistMode parse_assist_mode(const std::string& s) {
  if (s == "no-exo") return AssistMode::kNoExo;
  if (s == "gravity") return AssistMode::kGravity;
  if (s == "full") return AssistMode::kFull;
  throw ConfigError("", "--mode", "expected no-exo, gravity or full, got '" + s + "'");
}

std::string assist_mode_name(AssistMode m) {
  switch (m) {
    case AssistMode::kNoExo:
      return "no-exo";
    case AssistMode::kGravity:
      return "gravity";
    case AssistMode::kFull:
      return "full";
  }
  return "?";
}

double weigh_load(const model::Device& dev, uint64_t seed, double true_load_kg,
                  const ExoCalibration& calibration) {
  require_exo(dev);
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const HoldSpec spec = HoldSpec::from_params(dev.params, "exercise.weigh.", n);
  VecJ residual[2];
  double session_s = 0.0;
  for (int phase = 0; phase < 2; ++phase) {
    // Tare (empty hand), then the same hold with the load in the hand: one unit and one person,
    // but two trials. The loaded trial follows the tare in the unit's session (friction has
    // warmed a little), has its own sensor noise and finds the person a little differently
    // relaxed (Wearer::begin_trial), so the two do not cancel exactly.
    ExoRig rig(dev, seed, seed * 2654435761ULL + 17ULL * (phase + 1));
    auto& [plant, model, wearer] = rig;
    plant.set_operating_time(session_s);
    wearer.set_passive();
    wearer.begin_trial(static_cast<uint64_t>(phase) + 1);
    if (phase == 1)
      plant.add_body_mass(n - 1, true_load_kg, plant.ee_site_local(), Eigen::Vector3d::Zero());
    residual[phase] = hold_residual(plant, model, &wearer, calibration, dev, spec, "load weighing");
    session_s = plant.operating_time();
  }
  // A point mass m at the hand needs tau = m J^T g (g = +9.81 along world z).
  model::RobotModel model(cfg);
  model.update(spec.q, VecJ::Zero(n));
  const VecJ jtg = model.jacobian().transpose() * cfg.gravity_task();
  const VecJ d = residual[1] - residual[0];
  return jtg.dot(d) / jtg.squaredNorm();
}

double max_assist_load_kg(const model::Device& dev) {
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const VecJ limit = kLiftMargin * control::ActuatorMap::effort_limit(cfg);
  const VecJ lo = deg_list(p, "exercise.assist.low_deg", n);
  const VecJ hi = deg_list(p, "exercise.assist.high_deg", n);
  const VecJ hold = deg_list(p, "exercise.weigh.hold_deg", n);
  const human::TwoLinkArm arm = human::WearerParams::from_params(p, cfg).nominal_arm();
  model::RobotModel model(cfg);
  const VecT g = cfg.gravity_task();
  double best = std::numeric_limits<double>::infinity();
  auto check = [&](const VecJ& q) {
    model.update(q, VecJ::Zero(n));
    const VecJ carried = model.bias() + arm.gravity(q);  // at rest: gravity only
    const VecJ per_kg = model.jacobian().transpose() * g;
    for (int j = 0; j < n; ++j) {
      if (std::abs(per_kg[j]) < 1e-9) continue;
      best = std::min(best, (limit[j] - std::abs(carried[j])) / std::abs(per_kg[j]));
    }
  };
  // The lift moves every joint from low to high together (minimum jerk): its postures lie on
  // the segment between them.
  for (int k = 0; k <= 100; ++k) check(lo + (hi - lo) * (k / 100.0));
  check(hold);
  return std::max(best, 0.0);
}

void check_assist_load(const model::Device& dev, double load_kg) {
  require_exo(dev);
  if (!(load_kg >= 0.0 && load_kg <= 10.0))
    throw ConfigError("", "--load-kg", "expected 0 to 10 kg (5 kg continuous payload, Table I)");
  // Refused before the run, not met by a safety trip mid-lift.
  const double max_load = max_assist_load_kg(dev);
  if (load_kg > max_load) {
    std::ostringstream why;
    why << std::fixed << std::setprecision(2) << load_kg << " kg is more than the drives can carry "
        << "through this task: the largest load is " << max_load << " kg (gravity of the "
        << "exoskeleton, the arm and the load within " << kLiftMargin
        << " of the command limit at every posture of the lift and the weighing hold)";
    throw ConfigError("", "--load-kg", why.str());
  }
}

AssistRun run_assist(const model::Device& dev, uint64_t seed, AssistMode mode, double load_kg,
                     bool estimate_load, const ExoCalibration& calibration) {
  check_assist_load(dev, load_kg);
  const auto& p = dev.params;
  const auto& cfg = dev.config;
  const int n = cfg.dofs, m = static_cast<int>(cfg.task_axes.size());
  AssistRun out;
  out.mode = mode;
  out.load_kg = load_kg;
  out.estimated = estimate_load;
  out.load_estimate_kg = estimate_load ? weigh_load(dev, seed, load_kg, calibration) : load_kg;

  const model::DeviceConfig plant_cfg = mode == AssistMode::kNoExo ? arm_only(cfg, p) : cfg;
  const sim::PlantTruth unit = sim::draw_unit(dev, seed);
  sim::SimulatedRobot plant(plant_cfg, mode == AssistMode::kNoExo ? arm_only(unit) : unit, seed);
  model::RobotModel model(cfg);
  const auto wp = human::WearerParams::from_params(p, cfg);
  human::Wearer wearer(wp, seed);
  wearer.attach(plant);
  if (load_kg > 0.0)
    plant.add_body_mass(n - 1, load_kg, plant.ee_site_local(), Eigen::Vector3d::Zero());
  const DumbbellExercise ex(
      deg_list(p, "exercise.assist.low_deg", n), deg_list(p, "exercise.assist.high_deg", n),
      p.positive("exercise.assist.move_time_s"), p.non_negative("exercise.assist.hold_time_s"),
      static_cast<int>(p.positive("exercise.assist.cycles")), m);
  wearer.set_active([&ex](double t, VecJ& q, VecJ& qd) {
    VecJ qdd(q.size());
    ex.joint(t, q, qd, qdd);
  });
  auto o = control::JointControlOptions::from_params(p, n);
  o.input = control::JointControlOptions::Input::kNone;  // torque control: follow the wearer
  o.dob_feedback = false;
  o.friction_on_reference = false;
  o.inertia = o.coriolis = mode == AssistMode::kFull;
  o.friction = mode == AssistMode::kFull;
  o.gravity = mode != AssistMode::kNoExo;
  control::JointController ctl(model, cfg.reflected_inertia, calibration.friction, o);
  ctl.set_torque_gain(calibration.torque_gain);
  // The tip weight (known, or the weighed estimate) is part of the compensated dynamics
  // (sec. IV-B3). Case 2 compensates the gravity of the robot and the tip only, as the paper's.
  // Full assistance (Case 3) also carries the weight of the strapped arm unless
  // exercise.assist.full_carries_arm_weight is false (the paper's Case 3): taken from the
  // population table at the stated body mass (the individual differs).
  const human::TwoLinkArm nominal = wp.nominal_arm();
  if (mode == AssistMode::kFull && p.boolean("exercise.assist.full_carries_arm_weight"))
    ctl.compensation().set_segments(&nominal, true);
  ctl.compensation().set_tip_load(std::max(out.load_estimate_kg, 0.0));
  const size_t ticks = ticks_of(cfg, ex.duration());
  ctl.reserve(ticks);
  wearer.reset(ticks);
  run_checked(plant, model, ctl, ex, &wearer, dev, "assistance task");
  const VecJ e = wearer.effort_rms(0.5, ex.duration() + 1.0);
  out.effort_per_joint.assign(e.data(), e.data() + e.size());
  out.effort_rms = std::sqrt(e.squaredNorm() / n);
  out.effort.resize(n);
  for (const auto& s : wearer.records()) {
    out.t.push_back(s.t);
    for (int j = 0; j < n; ++j)
      out.effort[j].push_back(std::abs(s.muscle[j]) / wearer.max_voluntary_torque()[j]);
  }
  return out;
}

nlohmann::ordered_json assist_json(const AssistRun& r) {
  nlohmann::ordered_json j = {{"effort_rms", r.effort_rms},
                              {"effort_rms_per_joint", r.effort_per_joint}};
  if (r.estimated) j["load_estimate_kg"] = r.load_estimate_kg;
  return j;
}

void plot_assist(const std::vector<AssistRun>& runs, const std::string& png,
                 const std::string& work) {
  if (runs.empty()) return;
  const std::string data = work + "/assist_effort.dat";
  std::ostringstream d;
  const size_t N = runs.front().t.size();
  const int n = static_cast<int>(runs.front().effort.size());
  for (size_t k = 0; k < N; k += 5) {
    d << runs.front().t[k];
    for (const auto& r : runs)
      for (int j = 0; j < n; ++j) d << " " << (k < r.t.size() ? r.effort[j][k] : 0.0);
    d << "\n";
  }
  io::write_file_atomic(data, d.str());
  const char* colors[3] = {"#2ca02c", "#1f77b4", "#6a3d9a"};
  const char* dashes[3] = {"1", "3", "2"};
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 font 'Sans,10'\nset output " << io::gp(png) << "\n"
    << "set multiplot layout " << n << ",1 title sprintf('Power assistance, "
    << runs.front().load_kg
    << " kg dumbbell: normalized muscle torque (Ugurlu Fig. 13)')\nset grid\nset xlabel 't [s]'\n"
    << "set ylabel '|muscle torque| / MVT'\n";
  const char* jn[2] = {"shoulder", "elbow"};
  for (int j = n - 1; j >= 0; --j) {
    s << "set title '" << (j < 2 ? jn[j] : "joint") << "'\nplot ";
    for (size_t c = 0; c < runs.size(); ++c) {
      s << (c ? ", " : "") << "" << io::gp(data) << " using 1:" << 2 + c * n + j
        << " with lines lw 1.5 lc rgb '" << colors[c % 3] << "' dt " << dashes[c % 3]
        << " title sprintf('" << assist_mode_name(runs[c].mode) << " (RMS %.3f)', "
        << runs[c].effort_per_joint[j] << ")";
    }
    s << "\n";
  }
  s << "unset multiplot\n";
  io::run_gnuplot(s.str(), work + "/fig13.gp");
}

}  // namespace rehab::experiments
