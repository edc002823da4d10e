// Friction identification of the power-on calibration (Zollo 2011 sec. 4).
#include <algorithm>
#include <array>
#include <cmath>

#include "calibration_internal.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/identification/least_squares.hpp"
#include "rehab/identification/statistics.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::experiments {
namespace {

struct ProbeOutcome {
  bool completed = false;
  bool all_detected = false;
  VecJ current;  ///< signed breakaway current per joint [A]
  VecJ time;     ///< detection time [s]
  std::string trip;
};

ProbeOutcome run_probe(const model::Device& dev, sim::SimulatedRobot& plant,
                       model::RobotModel& model, model::RobotModel& log_model, const VecJ& q0,
                       const VecJ& start, double approach, const VecJ& rate, double sign,
                       double threshold, double duration) {
  const auto& cfg = dev.config;
  const int m = static_cast<int>(cfg.task_axes.size());
  log_model.update(q0, VecJ::Zero(cfg.dofs));
  const VecT x0 = log_model.ee_position();
  detail::FunctionExercise hold(q0, x0, duration, [q0, x0, m](double, control::Reference& r) {
    r.joint_space = true;
    r.q = q0;
    r.qd.setZero(q0.size());
    r.qdd.setZero(q0.size());
    r.x = x0;
    r.xd.setZero(m);
    r.xdd.setZero(m);
  });
  detail::ProbeController probe(model, start, approach, rate, sign, threshold);
  runtime::SafetySupervisor safety(cfg);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = dev.params.positive("controller.velocity_filter_hz");
  const auto ep = task::run_episode(plant, log_model, probe, hold, safety, nullptr, opt);
  ProbeOutcome out;
  out.completed = ep.completed;
  if (!ep.completed) out.trip = ep.trip.describe(cfg);
  out.all_detected = probe.all_detected();
  out.current.resize(cfg.dofs);
  out.time.resize(cfg.dofs);
  for (int j = 0; j < cfg.dofs; ++j) {
    out.current[j] = probe.breakaway_current(j);
    out.time[j] = probe.detection_time(j);
  }
  return out;
}

VecJ joint_mid(const model::DeviceConfig& cfg) {
  return 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
}

VecJ joint_range(const model::DeviceConfig& cfg) {
  return cfg.safety.joint_position_max - cfg.safety.joint_position_min;
}

}  // namespace

StaticFrictionResult identify_static_friction(const model::Device& dev, uint64_t seed,
                                              const CalibrationSettings& s) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  model::RobotModel model(cfg);
  model::RobotModel log_model(cfg);
  sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, seed), seed);
  core::RandomStream rng(seed, core::kStreamCalibrationTrials);
  const VecJ effort_per_amp = cfg.torque_constant.cwiseProduct(cfg.transmission_ratio);
  // The probe never asks for more than the software force limit allows.
  const VecJ i_limit = 0.9 * cfg.effort_trip_level().cwiseQuotient(effort_per_amp);
  const double i_cap = i_limit.minCoeff();

  StaticFrictionResult res;
  res.trial_pos.assign(n, {});
  res.trial_neg.assign(n, {});
  const VecJ mid = joint_mid(cfg), range = joint_range(cfg);
  double coarse_duration = 2.0;
  for (int k = 0; k < s.static_trials; ++k) {
    VecJ q0(n);
    for (int j = 0; j < n; ++j)
      q0[j] = mid[j] + (rng.uniform() - 0.5) * s.workspace_fraction * range[j];
    res.trial_points.push_back(q0);
    for (double sign : {1.0, -1.0}) {
      // 1) Coarse ramp from zero: a first breakaway current, a little high (detection lag).
      ProbeOutcome coarse;
      const VecJ zero = VecJ::Zero(n);
      const VecJ coarse_rate = VecJ::Constant(n, s.coarse_rate);
      for (;;) {
        coarse = run_probe(dev, plant, model, log_model, q0, zero, 1e-9, coarse_rate, sign,
                           s.motion_speed, coarse_duration);
        if (!coarse.completed) throw RunFailure("static friction probe: " + coarse.trip);
        if (coarse.all_detected) break;
        coarse_duration *= 2.0;
        if (s.coarse_rate * coarse_duration > 2.0 * i_cap)
          throw RunFailure(
              "static friction: a joint did not start moving below the software force limit");
      }
      VecJ i1 = coarse.current.cwiseAbs();
      // The next trials ramp only as long as this one needed, with margin.
      coarse_duration = std::max(0.5, 1.5 * i1.maxCoeff() / s.coarse_rate);
      // 2) Fine ramp from a fraction of it: the detection overshoot scales with rate^(2/3).
      double f = s.fine_start_fraction;
      // The approach to f I1 is fast, so pre-sliding creeps quickly while it lasts; a detection
      // before the speed window has seen only the slow ramp means "started above breakaway".
      const double approach = 0.5, guard = 0.25;
      ProbeOutcome fine;
      double extra = 1.0;
      for (int attempt = 0; attempt < 8; ++attempt) {
        const VecJ start = f * i1;
        const double climb = ((1.0 - f) * i1).maxCoeff() / s.fine_rate;
        fine = run_probe(dev, plant, model, log_model, q0, start, approach,
                         VecJ::Constant(n, s.fine_rate), sign, s.motion_speed,
                         approach + extra * (1.5 * climb + 0.3));
        if (!fine.completed) throw RunFailure("static friction probe: " + fine.trip);
        bool early = false;
        for (int j = 0; j < n; ++j) early = early || (fine.time[j] < approach + guard);
        if (early) {
          f = std::max(0.0, f - 0.3);  // started above the breakaway: start lower
          continue;
        }
        if (fine.all_detected) break;
        extra *= 2.0;
      }
      if (!fine.all_detected) throw RunFailure("static friction: fine ramp found no breakaway");
      model.update(q0, VecJ::Zero(n));
      for (int j = 0; j < n; ++j) {
        // Detection lag: after breakaway the joint accelerates at k r (t - t_b) / M, so its speed
        // reaches v_det sqrt(2 M v_det / (k r)) later; the 10-tick speed window and the 5-tick
        // current mean add 2.5 ticks. The current climbed r times that meanwhile (M: the
        // controller model's joint inertia).
        const double M = model.mass_matrix()(j, j);
        const double lag_a = std::sqrt(2.0 * M * s.motion_speed * s.fine_rate / effort_per_amp[j]) +
                             2.5 * s.fine_rate * cfg.control_period_s;
        // Zollo eq. (9): F = K_t I / R (through the datasheet transmission).
        const double force = effort_per_amp[j] * std::max(0.0, std::abs(fine.current[j]) - lag_a);
        (sign > 0 ? res.trial_pos : res.trial_neg)[j].push_back(force);
      }
    }
  }
  res.static_n.resize(n);
  res.static_ci_n.resize(n);
  res.std_n.resize(n);
  for (int j = 0; j < n; ++j) {
    std::vector<double> both;
    for (int k = 0; k < s.static_trials; ++k)
      both.push_back(0.5 * (res.trial_pos[j][k] + res.trial_neg[j][k]));
    const auto ci = identification::t_interval(both, s.confidence);  // eq. (10)
    res.static_n[j] = ci.mean;
    res.static_ci_n[j] = ci.half_width;
    res.std_n[j] = ci.std_dev;
  }
  return res;
}

ViscousFrictionResult identify_viscous_friction(const model::Device& dev, uint64_t seed,
                                                const CalibrationSettings& s) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const int m = static_cast<int>(cfg.task_axes.size());
  const double T = cfg.control_period_s;
  model::RobotModel model(cfg);
  model::RobotModel log_model(cfg);
  model::RobotModel id_model(cfg);
  sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, seed), seed + 0x9E37);
  const VecJ effort_per_amp = cfg.torque_constant.cwiseProduct(cfg.transmission_ratio);
  const VecJ mid = joint_mid(cfg), range = joint_range(cfg);
  const int levels = std::max(2, s.viscous_trials / 2);
  const int half = 3;  // central differences over +-3 ticks

  std::vector<std::vector<std::array<double, 5>>> rows(n);  // v, |v|, sgn, 1, tau
  for (int i = 0; i < s.viscous_trials; ++i) {
    VecJ v(n), q0(n), window(n), hold(n);
    for (int j = 0; j < n; ++j) {
      // Each joint sees every speed level in both directions; levels are shuffled across
      // joints so that no two joints' regressors are the same.
      const int level = (i / 2 + 3 * j) % levels;
      const double sign = ((i + j * (i / 2)) % 2 == 0) ? 1.0 : -1.0;
      v[j] = sign * (s.speed_min + (s.speed_max - s.speed_min) * level / (levels - 1));
      // The window covers a whole number of friction periods (at least one), as close to
      // window_s as that allows: friction that repeats along the travel averages out.
      const double period_s = s.friction_period[j] / std::abs(v[j]);
      window[j] = period_s * std::max(1.0, std::round(s.window_s / period_s));
      hold[j] = s.settle_s + window[j];
      const double span = std::abs(v[j]) * (s.ramp_s + hold[j]);
      if (span > 0.9 * range[j])
        dev.params.fail("calibration.viscous_friction.speed_max_mps",
                        "a trial run of " + std::to_string(span) +
                            " would leave the joint range; lower the speed");
      q0[j] = mid[j] - (v[j] > 0 ? 0.5 : -0.5) * span;
    }
    log_model.update(q0, VecJ::Zero(n));
    const VecT x0 = log_model.ee_position();
    const double ramp = s.ramp_s;
    detail::FunctionExercise ex(q0, x0, 2.0 * ramp + hold.maxCoeff() + 0.1,
                                [q0, v, x0, m, ramp, hold](double t, control::Reference& r) {
                                  r.joint_space = true;
                                  const int nj = static_cast<int>(q0.size());
                                  r.q.resize(nj);
                                  r.qd.resize(nj);
                                  r.qdd.resize(nj);
                                  for (int j = 0; j < nj; ++j) {
                                    double p, vel, acc;
                                    detail::ramp_hold_profile(t, v[j], ramp, hold[j], p, vel, acc);
                                    r.q[j] = q0[j] + p;
                                    r.qd[j] = vel;
                                    r.qdd[j] = acc;
                                  }
                                  r.x = x0;
                                  r.xd.setZero(m);
                                  r.xdd.setZero(m);
                                });
    detail::TrackingController ctl(model, s.tracking_bandwidth_hz, s.tracking_damping);
    runtime::SafetySupervisor safety(cfg);
    task::EpisodeOptions opt;
    opt.velocity_filter_hz = dev.params.positive("controller.velocity_filter_hz");
    const auto ep = task::run_episode(plant, log_model, ctl, ex, safety, nullptr, opt);
    if (!ep.completed) throw RunFailure("viscous friction trial: " + ep.trip.describe(cfg));
    const auto& log = ep.log;
    std::vector<int> cq(n), ci(n);
    for (int j = 0; j < n; ++j) {
      cq[j] = detail::column(log, "q_meas_" + cfg.joint_names[j]);
      ci[j] = detail::column(log, "i_meas_" + cfg.joint_names[j]);
    }
    const auto k0 = static_cast<size_t>(std::llround((ramp + s.settle_s) / T));
    std::vector<size_t> k1(n);
    for (int j = 0; j < n; ++j)
      k1[j] = std::min(k0 + static_cast<size_t>(std::llround(window[j] / T)), log.rows() - half);
    const size_t k_end = *std::max_element(k1.begin(), k1.end());
    VecJ q(n), qd(n), qdd(n);
    for (size_t k = std::max<size_t>(k0, half); k < k_end; ++k) {
      // Velocity and acceleration from the encoders by central differences (offline, so
      // non-causal: no lag between the current and the motion it drives).
      for (int j = 0; j < n; ++j) {
        q[j] = log.at(k, cq[j]);
        qd[j] = (log.at(k + 2, cq[j]) - log.at(k - 2, cq[j])) / (4.0 * T);
        qdd[j] = (log.at(k + half, cq[j]) - 2.0 * q[j] + log.at(k - half, cq[j])) /
                 (half * half * T * T);
      }
      id_model.update(q, qd);
      // Zollo eq. (13): tau_bar = tau - B qdd (- c - g), the measured torque from the current.
      const VecJ dyn = id_model.mass_matrix() * qdd + id_model.bias();
      for (int j = 0; j < n; ++j) {
        if (k >= k1[j]) continue;  // past this joint's window
        const double tau = effort_per_amp[j] * log.at(k, ci[j]) - dyn[j];
        const double vj = qd[j];
        rows[j].push_back({vj, std::abs(vj), vj > 0 ? 1.0 : (vj < 0 ? -1.0 : 0.0), 1.0, tau});
      }
    }
  }

  ViscousFrictionResult res;
  for (VecJ* p : {&res.viscous, &res.viscous_pos, &res.viscous_neg, &res.coulomb, &res.coulomb_pos,
                  &res.coulomb_neg, &res.viscous_std_error, &res.residual_rms})
    p->resize(n);
  for (int j = 0; j < n; ++j) {
    // Eq. (14)-(15), per joint: tau_bar = [qd, |qd|, sgn qd, 1] pi. The |qd| and constant columns
    // carry the direction dependence of F_v and F_c, so F_v is the mean of both directions.
    Eigen::MatrixXd Y(rows[j].size(), 4);
    Eigen::VectorXd tau(rows[j].size());
    for (size_t r = 0; r < rows[j].size(); ++r) {
      for (int c = 0; c < 4; ++c) Y(r, c) = rows[j][r][c];
      tau[r] = rows[j][r][4];
    }
    const auto ls = identification::solve_least_squares(Y, tau);
    res.viscous[j] = ls.params[0];
    res.viscous_pos[j] = ls.params[0] + ls.params[1];
    res.viscous_neg[j] = ls.params[0] - ls.params[1];
    res.coulomb[j] = ls.params[2];
    res.coulomb_pos[j] = ls.params[2] + ls.params[3];
    res.coulomb_neg[j] = ls.params[2] - ls.params[3];
    res.viscous_std_error[j] = ls.std_error[0];
    res.residual_rms[j] = ls.residual_rms;
    res.samples = std::max(res.samples, static_cast<int>(rows[j].size()));
  }
  // A friction level is >= 0; a fit below (noise on a nearly frictionless axis) is taken as 0,
  // here, so that the record holds what the compensation applies (read_calibration refuses < 0).
  for (VecJ* p : {&res.viscous, &res.viscous_pos, &res.viscous_neg, &res.coulomb, &res.coulomb_pos,
                  &res.coulomb_neg})
    *p = p->cwiseMax(0.0);
  return res;
}

}  // namespace rehab::experiments
