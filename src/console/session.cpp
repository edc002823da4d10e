#include "rehab/console/session.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <mutex>
#include <thread>

#include "rehab/console/handoff.hpp"
#include "rehab/control/impedance.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/estimation/current_force_monitor.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/estimation/force_from_current.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/session_store.hpp"
#include "rehab/model/device_schema.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/control_tick.hpp"
#include "rehab/runtime/rt_loop.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/ball_game.hpp"
#include "rehab/task/exercise.hpp"
#include "rehab/task/runner.hpp"
#include "rehab/task/trajectory.hpp"

namespace rehab::console {
namespace {

constexpr size_t kRingSize = 64;
/// Mean speed of the approach from where the handle is held to the exercise's start [m/s], and
/// the approach's shortest and longest duration [s].
constexpr double kApproachSpeed = 0.08, kApproachMin = 0.5, kApproachMax = 4.0;
/// Reset is accepted only with every joint slower than this ([m/s] or [rad/s]): at rest in the
/// supervisor's safe state.
constexpr double kRestSpeed = 0.01;
/// The simulated person lets go when the page sent no intended position for this long [s] (a
/// lost mouse-up does not leave the hand pulling).
constexpr double kPatientHoldS = 1.0;
/// Seconds of real-time loop per run_rt_loop call (its time stamps are preallocated per call).
constexpr double kLoopChunkS = 60.0;
/// The ball game: the paddle's height is the handle's height above the clock's centre times
/// this (Fortineau 2020 scales the hand's motion onto the projected paddle; [A] 4 puts the 0.9 m
/// target 22.5 cm of hand travel up, inside CBM-Motus's 25 cm half range), the ball is dropped
/// from kBallDropM above the paddle's rest, and a game lasts kBallGameS.
constexpr double kBallScale = 4.0, kBallDropM = 0.5, kBallGameS = 30.0;
/// An impact counts as a hit when it sends the ball at least this high above the paddle [m]
/// (a ball resting on the paddle touches it every step).
constexpr double kBallHitM = 0.02;

enum class Result : int32_t { kPending = 0, kOk, kRunning, kFault, kBusy, kMoving };
enum class TrialEnd : int32_t { kDone, kStopped, kFault };

struct Request {
  uint64_t seq = 0;
  ConsoleSession::RequestKind kind = ConsoleSession::RequestKind::kStop;
  StartCommand start;
  int64_t trial_id = -1;
  double x[kMaxTask] = {};
  bool release = false;
  int64_t received_ns = 0;     ///< the request's arrival at the server; 0 until submit()
  uint64_t received_tick = 0;  ///< ticks started when it was pushed into the ring
};

double wall_time_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A trial's time series, filled by the tick (rows reserved up front) and stored by the recorder.
struct TrialBuffer {
  enum State : int { kFree = 0, kFilling = 1, kReady = 2 };
  core::TrialLog log;
  size_t capacity = 0;
  std::atomic<int> state{kFree};
  int64_t trial_id = -1;
  StartCommand cmd;
  TrialEnd end = TrialEnd::kDone;
  runtime::TripRecord trip;
  int ball_impacts = 0;
  double ball_apex_error_sum = 0.0;  ///< sum over the hits of |apex - target| [m]
};

const char* controller_law(ControllerKind c) {
  return c == ControllerKind::kImpedance ? "inverse-dynamics impedance"
                                         : "compliance (PD + gravity)";
}

}  // namespace

struct ConsoleSession::Impl {
  Impl(const model::Device& device, const experiments::CalibrationRecord& cal,
       const SessionOptions& opt)
      : dev(checked(device)),
        cfg(dev.config),
        options(opt),
        m(static_cast<int>(cfg.task_axes.size())),
        n(cfg.dofs),
        plant(cfg, sim::draw_unit(dev, opt.seed), opt.seed),
        model(cfg),
        gains(control::TaskGains::from_params(dev.params, m)),
        friction(cal.friction_model()),
        no_force(m),
        impedance(model, gains, friction, no_force),
        compliance(model, gains, friction),
        estimator(model, cal.force_current.model, cfg.control_period_s,
                  dev.params.positive("controller.velocity_filter_hz")),
        safety(cfg),
        clock(task::ClockParams::from_params(dev.params, m)),
        circle(circle_params(task::ClockParams::from_params(dev.params, m))),
        ball_hold(hold(model, clock.start(), kBallGameS)),
        ball_game(task::BallGameParams{}),
        subject(human::SubjectParams::from_params(dev.params, m),
                [this](double, VecT& x_int, VecT& xd_int, VecT& f_vol) {
                  intent(x_int, xd_int, f_vol);
                }),
        sim(plant, &subject) {
    if (!cal.has_force_current)
      throw ConfigError("--device", "",
                        "the console needs the force-current calibration (the hand force "
                        "estimate)");
    const auto kp = dev.params.numbers("console.kp_range_n_per_m", 2);
    const auto kd = dev.params.numbers("console.kd_range_ns_per_m", 2);
    limits.task_dims = m;
    limits.kp_min_n_per_m = kp[0];
    limits.kp_max_n_per_m = kp[1];
    limits.kd_min_ns_per_m = kd[0];
    limits.kd_max_ns_per_m = kd[1];
    workspace_box(limits.x_min, limits.x_max);
    cmd.exercise = ExerciseKind::kClock;
    cmd.controller = ControllerKind::kImpedance;
    cmd.kp_n_per_m = gains.kp[0];
    cmd.kd_ns_per_m = gains.kd[0];
    if (!(cmd.kp_n_per_m >= kp[0] && cmd.kp_n_per_m <= kp[1] && cmd.kd_ns_per_m >= kd[0] &&
          cmd.kd_ns_per_m <= kd[1]))
      throw ConfigError(cfg.yaml_path, "controller.kp",
                        "the default stiffness and damping lie outside console.kp_range_n_per_m "
                        "/ console.kd_range_ns_per_m");

    // The handle starts at rest at the clock's centre, where the controller holds it.
    const VecJ q0 = clock.start_configuration(model);
    plant.reset(q0);
    velocity.reset(n, dev.params.positive("controller.velocity_filter_hz"), cfg.control_period_s);
    hold_x = clock.start();
    approach_from = hold_x;
    patient_x = hold_x;
    ref.x = hold_x;
    ref.xd.setZero(m);
    ref.xdd.setZero(m);
    ref.q.setZero(n);
    ref.qd.setZero(n);
    ref.qdd.setZero(n);
    x_meas.setZero(m);
    impedance.reset();
    compliance.reset();
    estimator.reset();
    safety.reset();

    // Every row the longest exercise and its approach can take, reserved now.
    const double longest = std::max(clock.duration(), circle.duration()) + 1.0;
    for (auto& b : buffers) {
      b.capacity = static_cast<size_t>(std::ceil(longest / cfg.control_period_s)) + 2;
      b.log = new_log(b.capacity);
    }
    if (!options.db_path.empty()) store = io::SessionStore::open(options.db_path);
    publish();
  }

  static const model::Device& checked(const model::Device& d) {
    model::require_features(
        d, {"velocity_estimate", "impedance", "clock", "endpoint_subject", "console"}, "serve");
    return d;
  }

  // The ball game's reference: hold at x0 for `seconds`.
  static task::FunctionExercise hold(model::RobotModel& model, const VecT& x0, double seconds) {
    const VecJ q0 = task::inverse_kinematics(model, x0, VecJ::Zero(model.dofs()));
    return task::FunctionExercise(q0, x0, seconds, [x0](double, control::Reference& r) {
      r.joint_space = false;
      r.x = x0;
      r.xd.setZero(x0.size());
      r.xdd.setZero(x0.size());
    });
  }

  static task::CircleParams circle_params(const task::ClockParams& c) {
    task::CircleParams p;
    p.centre = c.centre;
    p.radius = c.radius;
    return p;
  }

  // The task-space box the joint ranges reach (forward kinematics over a grid of the joint
  // ranges): where a patient's intended hand position may lie.
  void workspace_box(VecT& lo, VecT& hi) {
    lo = VecT::Constant(m, std::numeric_limits<double>::infinity());
    hi = VecT::Constant(m, -std::numeric_limits<double>::infinity());
    const int steps = n <= 3 ? 20 : 4;
    long total = 1;
    for (int j = 0; j < n; ++j) total *= steps + 1;
    VecJ q(n);
    VecT x(m);
    for (long k = 0; k < total; ++k) {
      long r = k;
      for (int j = 0; j < n; ++j) {
        const double u = static_cast<double>(r % (steps + 1)) / steps;
        r /= steps + 1;
        q[j] = cfg.safety.joint_position_min[j] +
               u * (cfg.safety.joint_position_max[j] - cfg.safety.joint_position_min[j]);
      }
      model.ee_position_at(q, x);
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
  }

  core::TrialLog new_log(size_t rows) const {
    core::TrialLog log;
    const char* axes = "xyz";
    log.add_column("t", "s");
    for (int a = 0; a < m; ++a) log.add_column(std::string("x_des_") + axes[cfg.task_axes[a]], "m");
    for (int a = 0; a < m; ++a) log.add_column(std::string("x_") + axes[cfg.task_axes[a]], "m");
    log.add_column("error_norm", "m");
    for (int a = 0; a < m; ++a) log.add_column(std::string("f_est_") + axes[cfg.task_axes[a]], "N");
    for (int a = 0; a < m; ++a)
      log.add_column(std::string("f_ext_true_") + axes[cfg.task_axes[a]], "N");
    for (int j = 0; j < n; ++j) log.add_column("cmd_" + cfg.joint_names[j], command_unit());
    for (int j = 0; j < n; ++j) log.add_column("i_meas_" + cfg.joint_names[j], "A");
    log.reserve(rows);
    return log;
  }

  const char* command_unit() const {
    switch (cfg.command) {
      case model::CommandInterface::kCurrent:
        return "A";
      case model::CommandInterface::kJointTorque:
        return "N m";
      case model::CommandInterface::kJointVelocity:
        return "rad/s";
    }
    return "";
  }

  // The simulated person's intent, at the physics rate: pull towards the page's position, or
  // rest on the handle (intent = the handle's own state: no force). Real-time safe.
  void intent(VecT& x_int, VecT& xd_int, VecT& f_vol) {
    const auto& tr = plant.truth();
    f_vol.setZero(m);
    if (patient_active) {
      x_int = patient_x;
      xd_int.setZero(m);
    } else {
      x_int = tr.ee_position;
      xd_int = tr.ee_velocity;
    }
  }

  const task::Exercise& exercise_of(ExerciseKind e) const {
    switch (e) {
      case ExerciseKind::kCircle:
        return circle;
      case ExerciseKind::kBall:
        return ball_hold;
      case ExerciseKind::kClock:
        break;
    }
    return clock;
  }
  // The controller with the current-based hand-force estimate the supervisor holds to the limit.
  control::Controller& checked_controller_of(ControllerKind c) {
    return c == ControllerKind::kCompliance ? compliance_checked : impedance_checked;
  }

  // --- the tick (real-time safe) ----------------------------------------------------------

  Result apply(const Request& r, const Measurements& meas, const VecJ& qd_prev) {
    switch (r.kind) {
      case RequestKind::kEstop:
        if (!safety.tripped()) {
          safety.trip_external(runtime::TripCause::kEmergencyStop, 1.0, 0.0, meas.t);
          estop_latency_s = static_cast<double>(runtime::detail::now_ns() - r.received_ns) * 1e-9;
          estop_ticks = static_cast<int64_t>(ticks - r.received_tick);
        }
        return Result::kOk;
      case RequestKind::kStop:
        if (running) end_trial(TrialEnd::kStopped);
        return Result::kOk;
      case RequestKind::kReset: {
        if (!safety.tripped()) return Result::kOk;
        for (int j = 0; j < n; ++j)
          if (!(std::abs(qd_prev[j]) <= kRestSpeed)) return Result::kMoving;
        safety.reset();
        impedance.reset();
        compliance.reset();
        estimator.reset();
        // Hold where the handle stands: the first command after the reset starts near zero.
        model.ee_position_at(meas.q, hold_x);
        return Result::kOk;
      }
      case RequestKind::kPatient:
        patient_active = !r.release;
        for (int a = 0; a < m; ++a) patient_x[a] = r.x[a];
        patient_t = meas.t;
        return Result::kOk;
      case RequestKind::kStart: {
        if (safety.tripped()) return Result::kFault;
        if (running) return Result::kRunning;
        int free = -1;
        for (int b = 0; b < 2 && free < 0; ++b)
          if (buffers[b].state.load(std::memory_order_acquire) == TrialBuffer::kFree) free = b;
        if (free < 0) return Result::kBusy;
        cmd = r.start;
        gain_kp = VecT::Constant(m, cmd.kp_n_per_m);
        gain_kd = VecT::Constant(m, cmd.kd_ns_per_m);
        impedance.set_stiffness_damping(gain_kp, gain_kd);
        compliance.set_stiffness_damping(gain_kp, gain_kd);
        exercise = &exercise_of(cmd.exercise);
        approach_from = hold_x;
        approach_s = std::clamp((exercise->start() - approach_from).norm() / kApproachSpeed,
                                kApproachMin, kApproachMax);
        t_start = meas.t;
        buffer = free;
        auto& b = buffers[free];
        b.state.store(TrialBuffer::kFilling, std::memory_order_relaxed);
        b.trial_id = r.trial_id;
        b.cmd = cmd;
        b.trip = runtime::TripRecord{};
        b.ball_impacts = 0;
        b.ball_apex_error_sum = 0.0;
        ball_started = false;
        ball_hits = 0;
        trial_id = r.trial_id;
        running = true;
        return Result::kOk;
      }
    }
    return Result::kOk;
  }

  void end_trial(TrialEnd end) {
    if (buffer >= 0) {
      auto& b = buffers[buffer];
      b.end = end;
      b.trip = safety.record();
      b.state.store(TrialBuffer::kReady, std::memory_order_release);
    }
    buffer = -1;
    trial_id = -1;
    running = false;
    hold_x = ref.x;  // hold the last reference point
  }

  void fill_reference(double t) {
    if (!running) {
      ref.x = hold_x;
      ref.xd.setZero(m);
      ref.xdd.setZero(m);
      exercise_t = 0.0;
      return;
    }
    exercise_t = t - t_start - approach_s;
    if (exercise_t < 0.0)
      task::minimum_jerk(approach_from, exercise->start(), approach_s, t - t_start, ref);
    else
      exercise->reference(exercise_t, ref);
  }

  void record(const Measurements& meas, const Command& safe, const VecT& f_est) {
    if (buffer < 0 || exercise_t < 0.0) return;
    auto& log = buffers[buffer].log;
    if (log.rows() >= buffers[buffer].capacity) return;
    const auto& tr = plant.truth();
    const size_t row = log.new_row();  // within the reserved rows: no allocation
    int c = 0;
    log.set(row, c++, exercise_t);
    for (int a = 0; a < m; ++a) log.set(row, c++, ref.x[a]);
    for (int a = 0; a < m; ++a) log.set(row, c++, tr.ee_position[a]);
    log.set(row, c++, error_m);
    for (int a = 0; a < m; ++a) log.set(row, c++, f_est[a]);
    for (int a = 0; a < m; ++a) log.set(row, c++, tr.ee_external_force[a]);
    for (int j = 0; j < n; ++j) log.set(row, c++, safe.value[j]);
    for (int j = 0; j < n; ++j) log.set(row, c++, meas.has_current ? meas.current[j] : 0.0);
  }

  void tick() {
    ++ticks;
    ticks_started.store(ticks, std::memory_order_relaxed);
    const Measurements& meas = control_tick.read();
    // The emergency stop first, through its own lock-free path: it never waits in the command
    // ring behind other requests and a full ring cannot refuse it.
    const uint64_t estops = estop_requests.load(std::memory_order_acquire);
    if (estops != estop_applied.load(std::memory_order_relaxed)) {
      Request stop;
      stop.kind = RequestKind::kEstop;
      stop.received_ns = estop_arrival_ns.exchange(0, std::memory_order_acq_rel);
      stop.received_tick = estop_received_tick.load(std::memory_order_relaxed);
      apply(stop, meas, velocity.value());
    }
    Request r;
    uint64_t last = applied_local;
    while (ring.pop(r)) {
      results[r.seq & (kRingSize - 1)].store(static_cast<int32_t>(apply(r, meas, velocity.value())),
                                             std::memory_order_relaxed);
      last = r.seq;
    }
    if (patient_active && meas.t - patient_t > kPatientHoldS) patient_active = false;

    fill_reference(meas.t);
    // The shared tick (velocity estimate, controller, hand-force estimate, supervisor, write):
    // the supervisor judges the current-based estimate with its error bound, as every loop does.
    control_tick.set_controller(checked_controller_of(cmd.controller));
    const Command& safe = *control_tick.step(meas.t, ref).safe;
    const VecT& f_est = estimator.force();
    model.ee_position_at(meas.q, x_meas);

    const auto& tr = plant.truth();
    error_m = (ref.x - tr.ee_position).norm();
    if (running && cmd.exercise == ExerciseKind::kBall && exercise_t >= 0.0) play_ball();
    if (running) {
      record(meas, safe, f_est);
      if (safety.tripped())
        end_trial(TrialEnd::kFault);
      else if (exercise_t >= exercise->duration())
        end_trial(TrialEnd::kDone);
    }
    publish(&meas, &safe, &f_est);
    // Acknowledged after the snapshot that shows them, so an answer reads its own effect.
    applied_local = last;
    applied_seq.store(last, std::memory_order_release);
    estop_applied.store(estops, std::memory_order_release);
    sim.advance();
  }

  // One tick of the ball game: the paddle follows the measured handle's height.
  void play_ball() {
    const int up = m > 1 ? 1 : 0;
    const double paddle = kBallScale * (x_meas[up] - clock.start()[up]);
    if (!ball_started) {
      ball_game.reset(kBallDropM, 0.0, paddle, 0.0);
      ball_started = true;
      return;
    }
    if (ball_game.step(cfg.control_period_s, paddle) &&
        ball_game.last_apex() - paddle > kBallHitM) {
      ++ball_hits;
      if (buffer >= 0) {
        auto& b = buffers[buffer];
        ++b.ball_impacts;
        b.ball_apex_error_sum += std::abs(ball_game.last_apex() - ball_game.params().target_height);
      }
    }
    paddle_z = paddle;
  }

  void publish(const Measurements* meas = nullptr, const Command* safe = nullptr,
               const VecT* f_est = nullptr) {
    StateSnapshot s;
    s.tick = ticks;
    s.t = plant.time();
    s.wall_time_s = wall_time_s();
    s.task_dims = m;
    s.dofs = n;
    s.exercise = cmd.exercise;
    s.controller = cmd.controller;
    s.running = running;
    s.patient_active = patient_active;
    s.tripped = safety.tripped();
    s.kp_n_per_m = cmd.kp_n_per_m;
    s.kd_ns_per_m = cmd.kd_ns_per_m;
    s.exercise_t = running ? exercise_t : 0.0;
    s.exercise_duration_s = exercise_of(cmd.exercise).duration();
    s.error_m = error_m;
    s.trip = safety.record();
    s.estop_latency_s = estop_latency_s;
    s.estop_ticks = estop_ticks;
    s.trial_id = trial_id;
    s.ball = running && cmd.exercise == ExerciseKind::kBall && ball_started;
    if (s.ball) {
      s.ball_z_m = ball_game.ball_height();
      s.paddle_z_m = paddle_z;
      s.ball_last_apex_m = ball_game.last_apex();
      s.ball_impacts = ball_hits;
    }
    const auto& tr = plant.truth();
    for (int a = 0; a < m; ++a) {
      s.x[a] = meas ? x_meas[a] : hold_x[a];
      s.x_des[a] = ref.x[a];
      s.x_patient[a] = patient_x[a];
      s.force_est[a] = f_est ? (*f_est)[a] : 0.0;
      s.force_true[a] = tr.ee_external_force.size() == m ? tr.ee_external_force[a] : 0.0;
    }
    bool zero = true;
    for (int j = 0; j < n; ++j) {
      s.command[j] = safe ? safe->value[j] : 0.0;
      s.current[j] = meas && meas->has_current ? meas->current[j] : 0.0;
      zero = zero && s.command[j] == 0.0;
    }
    // The supervisor's safe state is torque off (a held zero reference is no such state).
    s.torque_off = s.tripped && zero && cfg.command != model::CommandInterface::kJointVelocity;
    snapshot.store(s);
  }

  // The loop's deadline policy stopped a run: the supervisor trips (kDeadlineMiss) and the safe
  // state's command goes out now (runtime::ControlTick::stop, as in task::SimulatedHoldTick).
  void deadline_stop(long misses, long limit) {
    control_tick.stop(runtime::TripCause::kDeadlineMiss, static_cast<double>(misses),
                      static_cast<double>(limit));
  }

  void control_thread() {
    runtime::RtLoopOptions opt;
    opt.period_s = cfg.control_period_s;
    opt.slots = std::max(1L, std::lround(kLoopChunkS / cfg.control_period_s));
    opt.max_consecutive_misses = cfg.safety.max_deadline_misses;
    // SCHED_FIFO and mlockall when permitted (the HTTP threads and the browser then never delay
    // a tick), else one warning and normal scheduling (docs/CONSOLE.md).
    opt.realtime = options.realtime;
    opt.priority = options.priority;
    bool warned = false;
    while (!quit.load(std::memory_order_relaxed)) {
      const auto res = runtime::run_rt_loop(opt, [this] {
        tick();
        return !quit.load(std::memory_order_relaxed);
      });
      if (!res.realtime.warning.empty() && !warned) {
        std::cerr << "rehab serve: warning: " << res.realtime.warning << std::endl;
        warned = true;
      }
      if (res.stopped_by_deadline_policy)
        deadline_stop(res.max_consecutive_misses, opt.max_consecutive_misses);
    }
  }

  // --- the HTTP side -------------------------------------------------------------------------

  uint64_t submit(Request r) {
    std::lock_guard<std::mutex> lock(producer_mutex);  // producers only; the tick takes no lock
    r.seq = next_seq + 1;
    const int64_t now = runtime::detail::now_ns();
    // The server's arrival stamp when it gave one (never later than now: the same clock).
    r.received_ns = r.received_ns > 0 ? std::min(r.received_ns, now) : now;
    r.received_tick = ticks_started.load(std::memory_order_relaxed);
    results[r.seq & (kRingSize - 1)].store(static_cast<int32_t>(Result::kPending));
    if (!ring.push(r)) return 0;
    next_seq = r.seq;
    return r.seq;
  }

  // Stores the trials the tick handed over, then frees their buffers. Not real-time: the
  // recorder thread (or a test) calls it.
  void store_finished() {
    for (auto& b : buffers) {
      if (b.state.load(std::memory_order_acquire) != TrialBuffer::kReady) continue;
      if (store && b.trial_id > 0) {
        try {
          std::lock_guard<std::mutex> lock(store_mutex);
          store_trial(b);
        } catch (const std::exception& e) {
          std::cerr << "rehab serve: session record: " << e.what() << std::endl;
        }
      }
      b.log = new_log(b.capacity);
      trials_saved.fetch_add(1);
      b.state.store(TrialBuffer::kFree, std::memory_order_release);
    }
  }

  void store_trial(TrialBuffer& b) {
    const auto& log = b.log;
    const int c_err = log.find("error_norm");
    double sum = 0.0, max_err = 0.0, max_f = 0.0, max_f_true = 0.0;
    for (size_t r = 0; r < log.rows(); ++r) {
      const double e = log.at(r, c_err);
      sum += e;
      max_err = std::max(max_err, e);
      double f2 = 0.0, ft2 = 0.0;
      for (int a = 0; a < m; ++a) {
        f2 += std::pow(log.at(r, c_err + 1 + a), 2);
        ft2 += std::pow(log.at(r, c_err + 1 + m + a), 2);
      }
      max_f = std::max(max_f, std::sqrt(f2));
      max_f_true = std::max(max_f_true, std::sqrt(ft2));
    }
    const double duration = log.rows() > 0 ? log.at(log.rows() - 1, 0) : 0.0;
    const char* ended = b.end == TrialEnd::kDone      ? "done"
                        : b.end == TrialEnd::kStopped ? "stopped"
                                                      : "fault";
    nlohmann::ordered_json metrics = {
        {"exercise", name(b.cmd.exercise)},
        {"controller", name(b.cmd.controller)},
        {"kp_n_per_m", b.cmd.kp_n_per_m},
        {"kd_ns_per_m", b.cmd.kd_ns_per_m},
        {"ended", ended},
        {"completed", b.end == TrialEnd::kDone},
        {"duration_s", duration},
        {"samples", log.rows()},
        {"mean_error_m", log.rows() > 0 ? sum / static_cast<double>(log.rows()) : 0.0},
        {"max_error_m", max_err},
        {"max_force_est_n", max_f},
        {"max_force_true_n", max_f_true}};
    io::TrialEnd end;
    end.status =
        b.end == TrialEnd::kFault ? io::TrialStatus::kSafetyStop : io::TrialStatus::kComplete;
    if (b.cmd.exercise == ExerciseKind::kBall) {
      metrics["ball_impacts"] = b.ball_impacts;
      metrics["ball_target_height_m"] = ball_game.params().target_height;
      metrics["ball_mean_apex_error_m"] =
          b.ball_impacts > 0 ? nlohmann::ordered_json(b.ball_apex_error_sum / b.ball_impacts)
                             : nlohmann::ordered_json();
    }
    if (b.end == TrialEnd::kFault) {
      metrics["fault"] = b.trip.describe(cfg);
      end.safety_causes.push_back(b.trip.describe(cfg));
    }
    end.metrics = metrics;
    if (log.rows() > 0) store->append_samples(b.trial_id, log);
    store->finish_trial(b.trial_id, end);
  }

  model::Device dev;
  const model::DeviceConfig& cfg;
  SessionOptions options;
  const int m, n;
  sim::SimulatedRobot plant;
  model::RobotModel model;
  control::TaskGains gains;
  model::FrictionModel friction;
  control::NoForce no_force;
  control::ImpedanceController impedance;
  control::ComplianceController compliance;
  estimation::CurrentForceEstimator estimator;
  runtime::SafetySupervisor safety;
  task::ClockExercise clock;
  task::CircleExercise circle;
  task::FunctionExercise ball_hold;
  task::BallGame ball_game;
  human::EndpointSubject subject;
  task::InProcessSimulation sim;
  estimation::VelocityEstimator velocity;
  CommandLimits limits;
  // The hand-force estimate from motor currents, updated after the controller each tick, is
  // what the supervisor checks; its error bound: 0 (no error model for it yet), as for the
  // impedance controller that feeds the same estimate back in run_episode (constrained).
  estimation::CurrentForceMonitor impedance_checked{impedance, estimator, 0.0};
  estimation::CurrentForceMonitor compliance_checked{compliance, estimator, 0.0};
  runtime::ControlTick control_tick{plant, velocity, impedance_checked, safety};

  // Tick-owned state.
  control::Reference ref;
  StartCommand cmd;
  VecT gain_kp, gain_kd, hold_x, approach_from, patient_x, x_meas;
  const task::Exercise* exercise = nullptr;
  bool running = false, patient_active = false, ball_started = false;
  double paddle_z = 0.0;
  int ball_hits = 0;
  double t_start = 0.0, approach_s = 0.0, exercise_t = 0.0, patient_t = 0.0, error_m = 0.0;
  double estop_latency_s = -1.0;
  int64_t estop_ticks = -1;
  int64_t trial_id = -1;
  int buffer = -1;
  uint64_t ticks = 0, applied_local = 0;

  // Hand-offs.
  SpscRing<Request, kRingSize> ring;
  std::mutex producer_mutex;
  uint64_t next_seq = 0;  ///< under producer_mutex
  std::array<std::atomic<int32_t>, kRingSize> results{};
  std::atomic<uint64_t> applied_seq{0};
  // The emergency stop's own path (no ring, no lock): requests counted by the HTTP side, the
  // count the tick has applied, and the earliest pending request's arrival [ns] (0: none).
  std::atomic<uint64_t> estop_requests{0};
  std::atomic<uint64_t> estop_applied{0};
  std::atomic<int64_t> estop_arrival_ns{0};
  std::atomic<uint64_t> estop_received_tick{0};
  std::atomic<uint64_t> ticks_started{0};
  SeqLock<StateSnapshot> snapshot;
  std::array<TrialBuffer, 2> buffers;
  std::atomic<uint64_t> trials_saved{0};

  // Records (non-real-time side).
  std::unique_ptr<io::SessionStore> store;
  mutable std::mutex store_mutex;

  std::atomic<bool> quit{false};
  std::thread control, recorder;
};

ConsoleSession::ConsoleSession(const model::Device& dev,
                               const experiments::CalibrationRecord& calibration,
                               const SessionOptions& options)
    : impl_(std::make_unique<Impl>(dev, calibration, options)) {}

ConsoleSession::~ConsoleSession() {
  stop_threads();
}

void ConsoleSession::start_threads() {
  if (impl_->control.joinable()) return;
  impl_->quit = false;
  impl_->control = std::thread([this] { impl_->control_thread(); });
  impl_->recorder = std::thread([this] {
    while (!impl_->quit.load()) {
      impl_->store_finished();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
}

void ConsoleSession::stop_threads() {
  if (!impl_->control.joinable()) return;
  impl_->quit = true;
  impl_->control.join();
  impl_->recorder.join();
  if (impl_->running) impl_->end_trial(TrialEnd::kStopped);  // the tick no longer runs
  impl_->store_finished();
}

namespace {

/// Waits until the tick has counted `n` in `applied` (polling every `poll`), at most 2 s: false
/// when it did not. For the HTTP threads, never the tick.
bool tick_applied(const std::atomic<uint64_t>& applied, uint64_t n,
                  std::chrono::microseconds poll) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (applied.load(std::memory_order_acquire) < n) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(poll);
  }
  return true;
}

}  // namespace

Outcome ConsoleSession::wait_for(uint64_t seq) const {
  if (seq == 0) return {503, "too many commands in flight; try again"};
  if (!tick_applied(impl_->applied_seq, seq, std::chrono::microseconds(200)))
    return {503, "the control tick did not take the command within 2 s"};
  return *outcome(seq);
}

std::optional<Outcome> ConsoleSession::outcome(uint64_t seq) const {
  if (seq == 0 || impl_->applied_seq.load(std::memory_order_acquire) < seq) return std::nullopt;
  switch (static_cast<Result>(impl_->results[seq & (kRingSize - 1)].load())) {
    case Result::kPending:
    case Result::kOk:
      return Outcome{};
    case Result::kRunning:
      return Outcome{409, "an exercise is running: stop it first"};
    case Result::kFault:
      return Outcome{409, "a fault is latched: reset first"};
    case Result::kBusy:
      return Outcome{409, "the last trials are still being stored; try again"};
    case Result::kMoving:
      return Outcome{409, "the handle is still moving: reset once it is at rest"};
  }
  return Outcome{};
}

uint64_t ConsoleSession::submit_start(const StartCommand& c, int64_t trial_id) {
  Request r;
  r.kind = RequestKind::kStart;
  r.start = c;
  r.trial_id = trial_id;
  return impl_->submit(r);
}

uint64_t ConsoleSession::submit(RequestKind kind, int64_t arrival_ns) {
  Request r;
  r.kind = kind;
  r.received_ns = arrival_ns;
  return impl_->submit(r);
}

uint64_t ConsoleSession::submit_patient(const PatientCommand& c) {
  Request r;
  r.kind = RequestKind::kPatient;
  r.release = c.release;
  for (int a = 0; a < impl_->m && !c.release; ++a) r.x[a] = c.x[a];
  if (c.release)
    for (int a = 0; a < impl_->m; ++a) r.x[a] = impl_->snapshot.load().x[a];
  return impl_->submit(r);
}

void ConsoleSession::step() {
  impl_->tick();
}

void ConsoleSession::store_finished_trials() {
  impl_->store_finished();
}

Outcome ConsoleSession::start(const StartCommand& c) {
  int64_t trial_id = -1;
  if (impl_->store) {
    io::TrialInfo t;
    t.subject = impl_->options.subject;
    t.experiment = std::string("serve ") + name(c.exercise);
    t.device = impl_->cfg.name;
    t.controller = controller_law(c.controller);
    t.parameters = impl_->dev.full_params();
    t.parameters["console_start"] = {{"exercise", name(c.exercise)},
                                     {"controller", name(c.controller)},
                                     {"kp_n_per_m", c.kp_n_per_m},
                                     {"kd_ns_per_m", c.kd_ns_per_m}};
    t.command_line = impl_->options.command_line;
    t.seed = impl_->options.seed;
    t.software_version = io::version();
    std::lock_guard<std::mutex> lock(impl_->store_mutex);
    trial_id = impl_->store->begin_trial(t);
  }
  const Outcome o = wait_for(submit_start(c, trial_id));
  if (o.status != 200 && trial_id > 0) {
    std::lock_guard<std::mutex> lock(impl_->store_mutex);
    impl_->store->delete_trial(trial_id);  // a refused start is not a trial
  }
  return o;
}

Outcome ConsoleSession::stop() {
  return wait_for(submit(RequestKind::kStop));
}
Outcome ConsoleSession::estop(int64_t arrival_ns) {
  // Not through the command ring (see tick()): a lock-free request the tick takes first.
  const int64_t now = runtime::detail::now_ns();
  const int64_t arrival = arrival_ns > 0 ? std::min(arrival_ns, now) : now;
  int64_t none = 0;  // keep the earliest pending arrival, so the latency is never understated
  if (impl_->estop_arrival_ns.compare_exchange_strong(none, arrival, std::memory_order_acq_rel))
    impl_->estop_received_tick.store(impl_->ticks_started.load(std::memory_order_relaxed),
                                     std::memory_order_relaxed);
  const uint64_t n = impl_->estop_requests.fetch_add(1, std::memory_order_acq_rel) + 1;
  if (!tick_applied(impl_->estop_applied, n, std::chrono::microseconds(100)))
    return {503, "the control tick did not take the emergency stop within 2 s"};
  return Outcome{};
}
Outcome ConsoleSession::reset() {
  return wait_for(submit(RequestKind::kReset));
}
Outcome ConsoleSession::patient(const PatientCommand& c) {
  return wait_for(submit_patient(c));
}

StateSnapshot ConsoleSession::snapshot() const {
  return impl_->snapshot.load();
}

const CommandLimits& ConsoleSession::limits() const {
  return impl_->limits;
}
const model::DeviceConfig& ConsoleSession::config() const {
  return impl_->cfg;
}
double ConsoleSession::control_period_s() const {
  return impl_->cfg.control_period_s;
}
uint64_t ConsoleSession::trials_saved() const {
  return impl_->trials_saved.load();
}
bool ConsoleSession::recording() const {
  return impl_->store != nullptr;
}

namespace {
nlohmann::ordered_json list(const double* v, int n) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}
nlohmann::ordered_json list(const VecT& v) {
  return list(v.data(), static_cast<int>(v.size()));
}
}  // namespace

nlohmann::ordered_json ConsoleSession::state_json(const StateSnapshot& s) const {
  const auto& cfg = impl_->cfg;
  nlohmann::ordered_json fault = nullptr;
  if (s.tripped) {
    fault = {{"cause", s.trip.describe(cfg)},
             {"emergency_stop", s.trip.cause == runtime::TripCause::kEmergencyStop},
             {"t", s.trip.t}};
    if (s.trip.cause == runtime::TripCause::kEmergencyStop && s.estop_latency_s >= 0.0) {
      fault["estop_latency_s"] = s.estop_latency_s;
      fault["estop_ticks"] = s.estop_ticks;
    }
  }
  nlohmann::ordered_json j = {
      {"t", s.t},
      {"device", cfg.name},
      {"exercise", name(s.exercise)},
      {"running", s.running},
      {"fault", fault},
      {"x", list(s.x, s.task_dims)},
      {"force_n", list(s.force_est, s.task_dims)},
      {"force_true_n", list(s.force_true, s.task_dims)},
      {"x_des", list(s.x_des, s.task_dims)},
      {"x_patient", s.patient_active ? list(s.x_patient, s.task_dims) : nlohmann::ordered_json()},
      {"error_m", s.error_m},
      {"controller", name(s.controller)},
      {"kp", s.kp_n_per_m},
      {"kd", s.kd_ns_per_m},
      {"exercise_t", s.exercise_t},
      {"exercise_duration_s", s.exercise_duration_s},
      {"command", list(s.command, s.dofs)},
      {"current_a", list(s.current, s.dofs)},
      {"torque_off", s.torque_off},
      {"ball", s.ball ? nlohmann::ordered_json{{"z_m", s.ball_z_m},
                                               {"paddle_m", s.paddle_z_m},
                                               {"last_apex_m", s.ball_last_apex_m},
                                               {"impacts", s.ball_impacts}}
                      : nlohmann::ordered_json()},
      {"trial_id", s.trial_id >= 0 ? nlohmann::ordered_json(s.trial_id) : nlohmann::ordered_json()},
      {"trials_saved", trials_saved()},
      {"tick", s.tick},
      {"wall_time_ms", s.wall_time_s * 1e3}};
  return j;
}

nlohmann::ordered_json ConsoleSession::info_json() const {
  const auto& im = *impl_;
  const auto& cfg = im.cfg;
  nlohmann::ordered_json points = nlohmann::ordered_json::array();
  for (const auto& p : im.clock.points()) points.push_back(list(p));
  const auto cp = task::ClockParams::from_params(im.dev.params, im.m);
  nlohmann::ordered_json exercises = nlohmann::ordered_json::array();
  for (const auto e : all_exercises())
    exercises.push_back({{"name", name(e)}, {"duration_s", im.exercise_of(e).duration()}});
  nlohmann::ordered_json controllers = nlohmann::ordered_json::array();
  for (const auto c : all_controllers())
    controllers.push_back({{"name", name(c)}, {"law", controller_law(c)}});
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (const auto& jn : cfg.joint_names) joints.push_back(jn);
  std::string axes;
  for (const int a : cfg.task_axes) axes += "xyz"[a];
  return {{"device", cfg.name},
          {"dofs", im.n},
          {"task_axes", axes},
          {"joint_names", joints},
          {"control_period_s", cfg.control_period_s},
          {"command_unit", im.command_unit()},
          {"workspace", {{"min", list(im.limits.x_min)}, {"max", list(im.limits.x_max)}}},
          {"clock", {{"centre", list(cp.centre)}, {"radius", cp.radius}, {"points", points}}},
          {"circle", {{"centre", list(cp.centre)}, {"radius", cp.radius}}},
          {"ball",
           {{"centre", list(cp.centre)},
            {"scale", kBallScale},
            {"target_height_m", im.ball_game.params().target_height},
            {"drop_height_m", kBallDropM}}},
          {"exercises", exercises},
          {"controllers", controllers},
          {"kp",
           {{"min", im.limits.kp_min_n_per_m},
            {"max", im.limits.kp_max_n_per_m},
            {"default", im.gains.kp[0]},
            {"unit", "N/m"}}},
          {"kd",
           {{"min", im.limits.kd_min_ns_per_m},
            {"max", im.limits.kd_max_ns_per_m},
            {"default", im.gains.kd[0]},
            {"unit", "N s/m"}}},
          {"max_interaction_force_n", cfg.safety.max_interaction_force_n},
          {"recording", recording()}};
}

nlohmann::ordered_json ConsoleSession::sessions_json() const {
  if (!impl_->store) return {{"recording", false}, {"sessions", nlohmann::ordered_json::array()}};
  std::lock_guard<std::mutex> lock(impl_->store_mutex);
  auto j = impl_->store->list_json();
  j["recording"] = true;
  return j;
}

std::optional<nlohmann::ordered_json> ConsoleSession::trial_json(int64_t id,
                                                                 size_t max_rows) const {
  if (!impl_->store) return std::nullopt;
  std::lock_guard<std::mutex> lock(impl_->store_mutex);
  nlohmann::ordered_json j;
  io::SampleTable table;
  try {
    j = impl_->store->trial_json(id);
    table = impl_->store->samples(id);
  } catch (const ConfigError&) {
    return std::nullopt;
  }
  const size_t rows = table.rows(), cols = table.names.size();
  const size_t stride = rows > max_rows ? (rows + max_rows - 1) / max_rows : 1;
  nlohmann::ordered_json columns = nlohmann::ordered_json::array();
  for (size_t c = 0; c < cols; ++c) {
    nlohmann::ordered_json col = nlohmann::ordered_json::array();
    for (size_t r = 0; r < rows; r += stride) col.push_back(table.values[r * cols + c]);
    columns.push_back(std::move(col));
  }
  j["series"] = {{"names", table.names}, {"units", table.units}, {"columns", columns}};
  return j;
}

}  // namespace rehab::console
