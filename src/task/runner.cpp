#include "rehab/task/runner.hpp"

#include <cmath>

#include "rehab/core/error.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/model/device_schema.hpp"
#include "rehab/runtime/control_tick.hpp"

namespace rehab::task {
namespace {

bool exercise_is_joint_space(const Exercise& exercise, const model::RobotModel& model) {
  control::Reference r;
  r.x.setZero(model.task_dims());
  r.xd = r.x;
  r.xdd = r.x;
  r.q.setZero(model.dofs());
  r.qd = r.q;
  r.qdd = r.q;
  exercise.reference(0.0, r);
  return r.joint_space;
}

}  // namespace

VecJ inverse_kinematics(model::RobotModel& model, const VecT& x, const VecJ& q_guess) {
  VecJ q = q_guess;
  const VecJ zero = VecJ::Zero(q.size());
  for (int it = 0; it < 100; ++it) {
    model.update_kinematics(q);  // the position and J are all a step needs
    const VecT e = x - model.ee_position();
    if (e.norm() < 1e-12) break;
    const MatTJ& J = model.jacobian();
    const MatT JJt = J * J.transpose() + 1e-9 * MatT::Identity(J.rows(), J.rows());
    q += J.transpose() * JJt.ldlt().solve(e);
  }
  model.update(q, zero);
  if ((x - model.ee_position()).norm() > 1e-6)
    throw ConfigError("", "exercise", "start point is outside the device's reach");
  return q;
}

void InProcessSimulation::advance() {
  for (int s = 0; s < plant_.substeps(); ++s) {
    if (subject_) subject_->act(plant_.time(), plant_);
    plant_.step();
  }
}

EpisodeResult run_episode(sim::SimulatedRobot& plant, model::RobotModel& model,
                          control::Controller& controller, const Exercise& exercise,
                          runtime::SafetySupervisor& safety, human::Subject* subject,
                          const EpisodeOptions& options) {
  InProcessSimulation sim(plant, subject);
  return run_episode(plant, &sim, plant.config(), model, controller, exercise, safety, options);
}

EpisodeResult run_episode(RobotIO& io, core::SimulationHook* sim, const model::DeviceConfig& cfg,
                          model::RobotModel& model, control::Controller& controller,
                          const Exercise& exercise, runtime::SafetySupervisor& safety,
                          const EpisodeOptions& options) {
  const int n = cfg.dofs;
  const int m = static_cast<int>(cfg.task_axes.size());
  const double T = cfg.control_period_s;
  const double duration = options.duration >= 0 ? options.duration : exercise.duration();
  // Every size that follows from input is bounded before anything is allocated or run.
  const double substeps = std::round(T / cfg.physics_timestep_s);
  if (!(duration >= 0.0 && duration <= model::kMaxEpisodeSeconds &&
        duration / T <= static_cast<double>(model::kMaxEpisodeTicks) &&
        duration / T * substeps <= static_cast<double>(model::kMaxPhysicsStepsPerEpisode)))
    throw ConfigError(cfg.yaml_path, "exercise",
                      "an episode of " + std::to_string(duration) + " s at a control period of " +
                          std::to_string(T) + " s exceeds the limits (" +
                          std::to_string(static_cast<long>(model::kMaxEpisodeSeconds)) + " s, " +
                          std::to_string(model::kMaxEpisodeTicks) + " ticks, " +
                          std::to_string(model::kMaxPhysicsStepsPerEpisode) +
                          " physics steps; docs/CONFIG.md)");
  const auto ticks = static_cast<size_t>(std::llround(duration / T)) + 1;

  const VecJ q0 = exercise.start_configuration(model);
  if (sim) sim->reset(q0);
  controller.reset();
  safety.reset();
  estimation::VelocityEstimator velocity;
  velocity.reset(n, options.velocity_filter_hz, T);

  EpisodeResult res;
  auto& log = res.log;
  const char* axis_names = "xyz";
  res.col_t = log.add_column("t", "s");
  std::vector<int> c_xd(m), c_x(m), c_xm(m), c_f(m), c_q(n), c_qd(n), c_qt(n), c_u(n), c_im(n),
      c_eff(n), c_fr(n), c_qdes(n);
  for (int a = 0; a < m; ++a) {
    const std::string ax(1, axis_names[cfg.task_axes[a]]);
    c_xd[a] = log.add_column("x_des_" + ax, "m");
    if (sim) c_x[a] = log.add_column("x_" + ax, "m");
    c_xm[a] = log.add_column("x_meas_" + ax, "m");
  }
  // Task-space exercises: |x_d - x| [m]; joint-space exercises: |q_d - q| [rad] (or [m]).
  res.col_err = log.add_column("error_norm", cfg.joint_types[0] == model::JointType::kRevolute &&
                                                     exercise_is_joint_space(exercise, model)
                                                 ? "rad"
                                                 : "m");
  for (int a = 0; a < m && sim; ++a)
    c_f[a] = log.add_column(std::string("f_ext_true_") + axis_names[cfg.task_axes[a]], "N");
  for (int j = 0; j < n; ++j) {
    const bool pr = cfg.joint_types[j] == model::JointType::kPrismatic;
    const std::string& jn = cfg.joint_names[j];
    c_qdes[j] = log.add_column("q_des_" + jn, pr ? "m" : "rad");
    c_q[j] = log.add_column("q_meas_" + jn, pr ? "m" : "rad");
    c_qd[j] = log.add_column("qd_est_" + jn, pr ? "m/s" : "rad/s");
    if (sim) c_qt[j] = log.add_column("q_true_" + jn, pr ? "m" : "rad");
    // The command column in the drive's native unit (a velocity drive's current commands, a
    // perturbation, appear in its measured current).
    switch (cfg.command) {
      case model::CommandInterface::kCurrent:
        c_u[j] = log.add_column("i_cmd_" + jn, "A");
        break;
      case model::CommandInterface::kJointTorque:
        c_u[j] = log.add_column("tau_cmd_" + jn, pr ? "N" : "N m");
        break;
      case model::CommandInterface::kJointVelocity:
        c_u[j] = log.add_column("qd_cmd_" + jn, pr ? "m/s" : "rad/s");
        break;
    }
    c_im[j] = log.add_column("i_meas_" + jn, "A");
    c_eff[j] = log.add_column("effort_cmd_" + jn, pr ? "N" : "N m");
    if (sim) c_fr[j] = log.add_column("friction_true_" + jn, pr ? "N" : "N m");
  }
  std::vector<int> c_ft;
  if (cfg.force_torque.present)
    for (const char* ax : {"x", "y", "z"})
      c_ft.push_back(log.add_column(std::string("ft_force_") + ax, "N"));  // sensor frame, raw
  const int c_safe = log.add_column("safety_ok", "1");
  log.reserve(ticks);

  control::Reference ref;
  ref.x.setZero(m);
  ref.xd.setZero(m);
  ref.xdd.setZero(m);
  ref.q.setZero(n);
  ref.qd.setZero(n);
  ref.qdd.setZero(n);
  runtime::ControlTick tick(io, velocity, controller, safety);
  tick.set_observer(&options.on_tick);

  // Completed only when the episode runs to the exercise's end (its last tick, or a frame past
  // the end within the watchdog of the last tick's: a lost final frame), never when it ends
  // before the exercise does.
  res.completed = false;
  bool started = false;
  double t0 = 0.0, last_tick_t = 0.0;
  for (;;) {
    Measurements& meas = tick.read();
    if (options.corrupt_measurement) options.corrupt_measurement(meas);
    if (!started) t0 = meas.t;
    started = true;
    // The tick on the control grid (a finite, advancing time stamp is the supervisor's check;
    // a broken one is still run through it below, at tick 0, so that it trips).
    const double since = meas.t - t0;
    const double k_real = std::isfinite(since) ? std::round(since / T) : 0.0;
    if (k_real >= static_cast<double>(ticks)) {
      // A frame past the exercise's end. A time stamp that jumped there from the last tick's
      // by more than the watchdog is a gap (the supervisor's rule), not the exercise's end.
      const double gap = meas.t - last_tick_t;
      if (gap <= cfg.safety.watchdog_s) {
        res.completed = true;
      } else {
        safety.trip_external(runtime::TripCause::kMeasurementGap, gap, cfg.safety.watchdog_s,
                             last_tick_t);
        res.trip = safety.record();
      }
      break;
    }
    const double t = (k_real > 0.0 ? k_real : 0.0) * T;
    exercise.reference(t, ref);
    // The shared tick: velocity estimate, on_tick, controller, supervisor, write.
    const runtime::TickResult& out = tick.step(t, ref);
    const VecJ& qd = *out.qd;
    const Command& safe = *out.safe;

    const size_t row = log.new_row();
    log.set(row, res.col_t, t);
    const VecJ& eff = controller.effort();
    for (int a = 0; a < m; ++a) log.set(row, c_xd[a], ref.x[a]);
    if (sim) {
      const auto& tr = sim->truth();
      double err2 = 0.0;
      for (int a = 0; a < m; ++a) {
        log.set(row, c_x[a], tr.ee_position[a]);
        const double e = ref.x[a] - tr.ee_position[a];
        err2 += e * e;
        log.set(row, c_f[a], tr.ee_external_force[a]);
      }
      if (ref.joint_space) err2 = (ref.q - tr.q).squaredNorm();
      log.set(row, res.col_err, std::sqrt(err2));
      for (int j = 0; j < n; ++j) {
        log.set(row, c_qt[j], tr.q[j]);
        log.set(row, c_fr[j], tr.friction_effort[j]);
      }
    } else if (ref.joint_space) {
      log.set(row, res.col_err, (ref.q - meas.q).norm());
    }
    for (int j = 0; j < n; ++j) {
      log.set(row, c_qdes[j], ref.joint_space ? ref.q[j] : 0.0);
      log.set(row, c_q[j], meas.q[j]);
      log.set(row, c_qd[j], qd[j]);
      // A velocity drive's current command (a perturbation) is logged in i_meas, not here.
      log.set(row, c_u[j],
              safe.mode == Command::Mode::kJointVelocity ||
                      cfg.command != model::CommandInterface::kJointVelocity
                  ? safe.value[j]
                  : 0.0);
      log.set(row, c_im[j], meas.has_current ? meas.current[j] : 0.0);
      log.set(row, c_eff[j], eff.size() == n ? eff[j] : 0.0);
    }
    for (size_t k = 0; k < c_ft.size(); ++k)
      log.set(row, c_ft[k], meas.has_wrench ? meas.wrench.force[static_cast<int>(k)] : 0.0);
    log.set(row, c_safe, safety.tripped() ? 0.0 : 1.0);
    if (safety.tripped()) {
      res.trip = safety.record();
      break;
    }
    last_tick_t = meas.t;
    if (sim) sim->advance();
    if (k_real + 1.0 >= static_cast<double>(ticks)) {
      res.completed = true;
      break;
    }
  }
  // The measured end-effector position (forward kinematics of the encoders), after the loop.
  VecJ q(n);
  VecT x(m);
  for (size_t r = 0; r < log.rows(); ++r) {
    for (int j = 0; j < n; ++j) q[j] = log.at(r, c_q[j]);
    model.ee_position_at(q, x);
    double err2 = 0.0;
    for (int a = 0; a < m; ++a) {
      log.set(r, c_xm[a], x[a]);
      const double e = log.at(r, c_xd[a]) - x[a];
      err2 += e * e;
    }
    // Without a simulation (a real robot) a task-space exercise's error is the measured one.
    if (!sim && !exercise_is_joint_space(exercise, model)) log.set(r, res.col_err, std::sqrt(err2));
  }
  return res;
}

}  // namespace rehab::task
