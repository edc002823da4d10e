// Force-from-current identification of the power-on calibration (Zollo 2011 sec. 6.1, eq. 22-23)
// and the free-motion current thresholds (sec. 6.2).
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "calibration_internal.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/identification/statistics.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/trajectory.hpp"

namespace rehab::experiments {
namespace {

struct Condition {
  int axis = 0;        ///< joint the string pulls along
  double sign = -1.0;  ///< the string pulls towards sign * e_axis
  double mass = 0.0;   ///< [kg]
  int first_dir = 0;   ///< first radial direction of its moves
};

struct Move {
  double t0 = 0.0;
  VecT from, to;
  bool held_out = false;  ///< not fitted; scores the estimator
};

struct ConditionRun {
  Condition c;
  std::vector<Move> moves;
  task::EpisodeResult episode;
  std::vector<VecT> sensed, tension;
};

/// Feeds a logged episode through the estimator, tick by tick, as it ran in the loop.
void replay(const task::EpisodeResult& ep, const model::DeviceConfig& cfg,
            estimation::CurrentForceEstimator& est, std::vector<VecJ>* ic, std::vector<VecT>* h) {
  const int n = cfg.dofs;
  const auto& log = ep.log;
  std::vector<int> cq(n), cv(n), ci(n);
  for (int j = 0; j < n; ++j) {
    cq[j] = detail::column(log, "q_meas_" + cfg.joint_names[j]);
    cv[j] = detail::column(log, "qd_est_" + cfg.joint_names[j]);
    ci[j] = detail::column(log, "i_meas_" + cfg.joint_names[j]);
  }
  est.reset();
  VecJ q(n), qd(n), cur(n);
  for (size_t k = 0; k < log.rows(); ++k) {
    for (int j = 0; j < n; ++j) {
      q[j] = log.at(k, cq[j]);
      qd[j] = log.at(k, cv[j]);
      cur[j] = log.at(k, ci[j]);
    }
    const VecT& f = est.update(q, qd, cur);
    if (ic) ic->push_back(est.corrected_current());
    if (h) h->push_back(f);
  }
}

void require_cartesian(const model::DeviceConfig& cfg, model::RobotModel& model, const VecJ& q0) {
  bool ok = cfg.task_axes.size() == static_cast<size_t>(cfg.dofs);
  for (int j = 0; ok && j < cfg.dofs; ++j) ok = cfg.joint_types[j] == model::JointType::kPrismatic;
  if (ok) {
    model.update(q0, VecJ::Zero(cfg.dofs));
    ok = (model.jacobian() - MatTJ::Identity(cfg.dofs, cfg.dofs)).cwiseAbs().maxCoeff() < 1e-9;
  }
  if (!ok)
    throw ConfigError("", "--device",
                      "the force-current calibration of Zollo sec. 6.1 (strings along the axes) "
                      "needs a Cartesian device whose joints are its task axes");
}

}  // namespace

ForceCurrentResult identify_force_current(const model::Device& dev, uint64_t seed,
                                          const CalibrationSettings& s,
                                          const ViscousFrictionResult& friction) {
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const double T = cfg.control_period_s;
  model::RobotModel model(cfg), log_model(cfg), est_model(cfg);
  const double velocity_filter_hz = dev.params.positive("controller.velocity_filter_hz");
  const VecJ q_mid = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
  require_cartesian(cfg, log_model, q_mid);
  log_model.update(q_mid, VecJ::Zero(n));
  const VecT p0 = log_model.ee_position();

  // Conditions: every string orientation (+- each axis) with every mass; mass 0 is free motion.
  std::vector<Condition> conds;
  for (int a = 0; a < n; ++a)
    for (double sign : {-1.0, 1.0})
      for (double mass : s.masses_kg)
        conds.push_back({a, sign, mass, static_cast<int>(conds.size()) % s.directions});
  const int per = static_cast<int>(std::ceil(static_cast<double>(s.moves) / conds.size()));
  const double slot = s.move_time + s.pause;

  std::vector<VecT> dirs;  // Fig. 6a: radial directions in the task plane
  for (int k = 0; k < s.directions; ++k) {
    VecT d = VecT::Zero(n);
    const double a = 2.0 * kPi * k / s.directions;
    d[0] = std::cos(a);
    if (n > 1) d[1] = std::sin(a);
    for (int i = 0; i < n; ++i)
      if (std::abs(d[i]) < 1e-12) d[i] = 0.0;
    dirs.push_back(d);
  }

  std::vector<ConditionRun> runs;
  int total_moves = 0;
  for (size_t ci = 0; ci < conds.size(); ++ci) {
    ConditionRun run;
    run.c = conds[ci];
    for (int i = 0; i < per && total_moves < s.moves; ++i, ++total_moves) {
      const VecT out = p0 + s.move_distance * dirs[(run.c.first_dir + i / 2) % s.directions];
      run.moves.push_back(
          {s.fc_settle + i * slot, i % 2 == 0 ? p0 : out, i % 2 == 0 ? out : p0, (i / 2) % 4 == 3});
    }
    const auto moves = run.moves;
    const double tm = s.move_time, settle = s.fc_settle;
    const double dur = moves.empty() ? settle : moves.back().t0 + slot;
    detail::FunctionExercise ex(
        q_mid, p0, dur, [moves, p0, tm, settle, slot](double t, control::Reference& r) {
          if (t < settle || moves.empty()) {
            r.x = p0;
            r.xd.setZero(p0.size());
            r.xdd.setZero(p0.size());
          } else {
            const size_t i = std::min(moves.size() - 1, static_cast<size_t>((t - settle) / slot));
            task::minimum_jerk(moves[i].from, moves[i].to, tm, t - moves[i].t0, r);
          }
          // Cartesian device: the joints are the task axes.
          r.joint_space = true;
          r.q = r.x;
          r.qd = r.xd;
          r.qdd = r.xdd;
        });
    const uint64_t cseed = seed * 7919ULL + 101ULL * (ci + 1);
    sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, seed), cseed);
    plant.add_ee_mass(s.sensor_mass);
    VecT u = VecT::Zero(n);
    u[run.c.axis] = run.c.sign;
    if (run.c.mass > 0.0) plant.attach_hanging_mass(run.c.mass, u);
    const auto ticks = static_cast<size_t>(std::llround(dur / T)) + 1;
    detail::RigSensor::Params rp;
    rp.mass_kg = run.c.mass;
    rp.direction = u;
    rp.noise_std = s.sensor_noise;
    rp.resolution = s.sensor_resolution;
    rp.filter_hz = s.sensor_filter_hz;
    rp.full_scale = s.sensor_full_scale;
    detail::RigSensor rig(rp, cseed, plant.substeps(), cfg.physics_timestep_s, ticks);
    detail::TrackingController ctl(model, s.tracking_bandwidth_hz, s.tracking_damping);
    runtime::SafetySupervisor safety(cfg);
    task::EpisodeOptions opt;
    opt.velocity_filter_hz = velocity_filter_hz;
    run.episode = task::run_episode(plant, log_model, ctl, ex, safety, &rig, opt);
    if (!run.episode.completed)
      throw RunFailure("force-current calibration move: " + run.episode.trip.describe(cfg));
    run.sensed = rig.sensed();
    run.tension = rig.truth();
    runs.push_back(std::move(run));
  }

  // The lines are fitted on three of every four out-and-back pairs of each condition; the fourth
  // pair is held out and scores the estimator on moves it has not seen. Two versions: on the
  // corrected current I_c (the estimator's; slope -K_t/R by construction) and on the measured
  // current as the paper regressed it (eq. 22, filtered alike, nothing taken out).
  estimation::CurrentForceModel pm;
  pm.slope_pos = pm.slope_neg = VecJ::Constant(n, -1.0);
  pm.intercept_pos = pm.intercept_neg = VecJ::Zero(n);
  const double inf = std::numeric_limits<double>::infinity();
  pm.threshold_a = VecJ::Constant(n, inf);
  pm.free_lo_pos = pm.free_lo_neg = VecJ::Constant(n, -inf);
  pm.free_hi_pos = pm.free_hi_neg = VecJ::Constant(n, inf);
  pm.viscous = friction.viscous.cwiseMax(0.0);
  pm.current_filter_hz = s.current_filter_hz;
  pm.motion_band = s.motion_band;
  const auto settle_tick = static_cast<size_t>(std::llround(s.fc_settle / T));
  const auto move_ticks = static_cast<size_t>(std::llround(s.move_time / T));
  const auto slot_ticks = static_cast<size_t>(std::llround(slot / T));

  auto fit = [&](bool corrected, ForceCurrentLines& out) {
    estimation::CurrentForceModel probe = pm;
    probe.dynamics_correction = corrected;
    // Group sums: key (joint, direction, signed load) -> (sum I, sum F, moves).
    std::map<std::tuple<int, int, double>, std::tuple<double, double, int>> groups;
    std::vector<std::vector<double>> single_i(n), single_f(n);
    VecJ threshold = VecJ::Zero(n);
    VecJ lo_pos = VecJ::Constant(n, inf), hi_pos = VecJ::Constant(n, -inf);
    VecJ lo_neg = VecJ::Constant(n, inf), hi_neg = VecJ::Constant(n, -inf);
    for (const auto& run : runs) {
      estimation::CurrentForceEstimator est(est_model, probe, T, velocity_filter_hz);
      std::vector<VecJ> ic;
      replay(run.episode, cfg, est, &ic, nullptr);
      const auto& log = run.episode.log;
      std::vector<int> cv(n);
      for (int j = 0; j < n; ++j) cv[j] = detail::column(log, "qd_est_" + cfg.joint_names[j]);
      if (run.c.mass == 0.0) {
        // Sec. 6.2: the thresholds are the largest free-motion currents; while moving, the band
        // of currents per direction. Fitted moves only.
        for (const auto& mv : run.moves) {
          if (mv.held_out) continue;
          const auto k0 = static_cast<size_t>(std::llround(mv.t0 / T));
          for (size_t k = std::max(k0, settle_tick); k < std::min(k0 + slot_ticks, ic.size());
               ++k) {
            threshold = threshold.cwiseMax(ic[k].cwiseAbs());
            for (int j = 0; j < n; ++j) {
              const double v = log.at(k, cv[j]);
              if (v > s.motion_band) {
                lo_pos[j] = std::min(lo_pos[j], ic[k][j]);
                hi_pos[j] = std::max(hi_pos[j], ic[k][j]);
              } else if (v < -s.motion_band) {
                lo_neg[j] = std::min(lo_neg[j], ic[k][j]);
                hi_neg[j] = std::max(hi_neg[j], ic[k][j]);
              }
            }
          }
        }
      }
      for (const auto& mv : run.moves) {
        if (mv.held_out) continue;
        const auto k0 = static_cast<size_t>(std::llround(mv.t0 / T));
        const size_t k1 = std::min(k0 + move_ticks, std::min(ic.size(), run.sensed.size()));
        if (k1 <= k0) continue;
        for (int j = 0; j < n; ++j) {
          const double disp = mv.to[j] - mv.from[j];
          // Means over the sliding part of the move (the joint moving the commanded way): at
          // rest the current says nothing about friction's sign. A joint not moved: the whole
          // window.
          const bool moved = std::abs(disp) > 0.1 * s.move_distance;
          double si = 0.0, sf = 0.0;
          int cnt = 0;
          for (size_t k = k0; k < k1; ++k) {
            if (moved &&
                !(log.at(k, cv[j]) * disp > 0.0 && std::abs(log.at(k, cv[j])) > s.motion_band))
              continue;
            si += ic[k][j];
            sf += run.sensed[k][j];
            ++cnt;
          }
          if (cnt == 0) continue;
          si /= cnt;
          sf /= cnt;
          const double load = run.c.axis == j ? run.c.sign * run.c.mass : 0.0;
          if (moved) {
            auto& g = groups[{j, disp > 0 ? 1 : -1, load}];
            std::get<0>(g) += si;
            std::get<1>(g) += sf;
            std::get<2>(g) += 1;
          } else if (run.c.axis == j && run.c.mass > 0.0) {
            single_i[j].push_back(si);  // eq. (23): the loaded joint is not commanded to move
            single_f[j].push_back(sf);
          }
        }
      }
    }
    auto& m = out.model;
    m = probe;
    m.threshold_a = threshold;
    m.free_lo_pos = lo_pos;
    m.free_hi_pos = hi_pos;
    m.free_lo_neg = lo_neg;
    m.free_hi_neg = hi_neg;
    if (!lo_pos.allFinite() || !lo_neg.allFinite() || !hi_pos.allFinite() || !hi_neg.allFinite())
      throw RunFailure("force-current calibration: a joint never moved in free motion");
    for (VecJ* v : {&out.r_pos, &out.r_neg, &out.single_axis_slope}) v->setZero(n);
    out.points.clear();
    for (int j = 0; j < n; ++j) {
      for (int dir : {1, -1}) {
        std::vector<double> x, y;
        for (const auto& [key, g] : groups) {
          if (std::get<0>(key) != j || std::get<1>(key) != dir) continue;
          const int cnt = std::get<2>(g);
          ForceCurrentPoint p{j,  dir, std::get<2>(key), std::get<0>(g) / cnt, std::get<1>(g) / cnt,
                              cnt};
          out.points.push_back(p);
          x.push_back(p.current_a);
          y.push_back(p.force_n);
        }
        if (x.size() < 2)
          throw RunFailure("force-current calibration: too few moves per direction");
        const auto line = identification::fit_line(x, y);  // eq. (22)
        (dir > 0 ? m.slope_pos : m.slope_neg)[j] = line.slope;
        (dir > 0 ? m.intercept_pos : m.intercept_neg)[j] = line.intercept;
        (dir > 0 ? out.r_pos : out.r_neg)[j] = line.r;
        if (!(line.slope < 0.0))
          throw RunFailure("force-current calibration: the force does not fall with the current");
      }
      if (single_i[j].size() >= 2)
        out.single_axis_slope[j] = identification::fit_through_origin(single_i[j], single_f[j]);
    }
  };

  // The estimator with a fitted model over the fitted or the held-out moves (Fig. 8).
  struct Score {
    double vs_sensor = 0.0, vs_truth = 0.0;
    std::vector<ForceErrorCell> cells;
  };
  auto score = [&](const estimation::CurrentForceModel& model, bool held_out) {
    std::map<std::tuple<int, int, double>, std::tuple<double, double, int>> cells;
    double sum_s = 0.0, sum_t = 0.0;
    long count = 0;
    for (const auto& run : runs) {
      estimation::CurrentForceEstimator est(est_model, model, T, velocity_filter_hz);
      std::vector<VecT> h;
      replay(run.episode, cfg, est, nullptr, &h);
      for (const auto& mv : run.moves) {
        if (mv.held_out != held_out) continue;
        const auto k0 = static_cast<size_t>(std::llround(mv.t0 / T));
        const size_t k1 = std::min(k0 + move_ticks, std::min(h.size(), run.sensed.size()));
        for (int j = 0; j < n; ++j) {
          const double disp = mv.to[j] - mv.from[j];
          if (std::abs(disp) <= 0.1 * s.move_distance) continue;
          const double mass = run.c.axis == j ? run.c.mass : 0.0;
          auto& cell = cells[{j, disp > 0 ? 1 : -1, mass}];
          for (size_t k = k0; k < k1; ++k) {
            const double es = std::abs(run.sensed[k][j] - h[k][j]);
            const double et = std::abs(run.tension[k][j] - h[k][j]);
            std::get<0>(cell) += es;
            std::get<1>(cell) += et;
            std::get<2>(cell) += 1;
            sum_s += es;
            sum_t += et;
            ++count;
          }
        }
      }
    }
    Score out;
    for (const auto& [key, c] : cells)
      out.cells.push_back({std::get<0>(key), std::get<1>(key), std::get<2>(key),
                           std::get<0>(c) / std::get<2>(c), std::get<1>(c) / std::get<2>(c),
                           std::get<2>(c)});
    out.vs_sensor = count ? sum_s / count : 0.0;
    out.vs_truth = count ? sum_t / count : 0.0;
    return out;
  };

  ForceCurrentResult res;
  res.moves = total_moves;
  for (const auto& run : runs)
    for (const auto& mv : run.moves) res.held_out_moves += mv.held_out ? 1 : 0;
  ForceCurrentLines corrected;
  fit(true, corrected);
  res.model = corrected.model;
  res.r_pos = corrected.r_pos;
  res.r_neg = corrected.r_neg;
  res.single_axis_slope = corrected.single_axis_slope;
  res.points = corrected.points;
  const auto fitted = score(res.model, false);
  res.errors = fitted.cells;
  res.mean_abs_error_n = fitted.vs_sensor;
  res.mean_abs_error_truth_n = fitted.vs_truth;
  const auto held = score(res.model, true);
  res.held_out_error_n = held.vs_sensor;
  res.held_out_error_truth_n = held.vs_truth;
  fit(false, res.measured);
  const auto measured_held = score(res.measured.model, true);
  res.measured_held_out_error_n = measured_held.vs_sensor;
  res.measured_held_out_error_truth_n = measured_held.vs_truth;
  return res;
}

}  // namespace rehab::experiments
