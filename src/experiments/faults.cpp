#include "rehab/experiments/faults.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/rt_loop.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/runtime/udp_transport.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/hold_tick.hpp"
#include "rehab/task/runner.hpp"
#include "rehab/task/sim_server.hpp"

namespace rehab::experiments {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPushFactor = 1.5;  ///< the person's push, x safety.max_interaction_force_n

// Holds a posture: tau = Kp (q_r - q) - Kd qd + g(q) through the ActuatorMap (so within the
// actuators' limits), Kp and Kd for a 5 Hz, 0.7-damped joint from the model's M(q0) diagonal; a
// velocity drive gets qd_r = 2 pi 2 Hz (q_r - q) within 90 % of the speed limit, slewed within
// 90 % of safety.max_velocity_command_rate.
//
// Effort drives estimate the person's force with a generalized-momentum observer (De Luca and
// Mattone 2003) on the nominal model: with p = M(q) qd and dp/dt = tau + tau_ext - c(q, qd) -
// g(q) + dM/dt qd (dM/dt from M's change over the tick),
//   r = K_O (p - p(0) - int (tau - c - g + dM/dt qd + r) dt),   dr/dt = K_O (tau_ext - r),
// a first-order estimate of tau_ext without an acceleration (K_O: 20 Hz, below the encoder
// velocity's quantization noise, which reaches r as K_O M dqd); tau is the effort the actuators
// apply (the joint torque sensors' reading on an elastic arm: link side, past the motor's
// friction). f = (J J^T)^-1 J r at the hand. Its error bound [A]: what the observer cannot see,
// 1.5 x the catalogue friction (Coulomb + viscous |qd|, the sign unknown at rest; elastic arms:
// none on the link side), 15 % of g(q) (the nominal model on a drawn unit), and the observer's
// lag behind a changing force, |dr/dt| / K_O; mapped to the hand joint by joint through the
// columns of (J J^T)^-1 J.
class PoseHold final : public control::Controller {
 public:
  PoseHold(model::RobotModel& model, const model::DeviceConfig& cfg, const VecJ& q0)
      : model_(model), cfg_(cfg), map_(cfg) {
    const int n = cfg.dofs;
    model_.update(q0, VecJ::Zero(n));
    const double w = 2.0 * kPi * 5.0;
    kp_ = model_.mass_matrix().diagonal() * w * w;
    kd_ = model_.mass_matrix().diagonal() * 2.0 * 0.7 * w;
    velocity_drive_ = cfg.command == model::CommandInterface::kJointVelocity;
    elastic_ = cfg.elastic.present && cfg.joint_torque.present;
    // 20 Hz, or slower where the control rate needs it (K_O T <= 0.5 for the explicit update).
    observer_gain_ = std::min(2.0 * kPi * 20.0, 0.5 / cfg.control_period_s);
    constexpr double kMomentumFilterHz = 50.0;
    momentum_alpha_ =
        1.0 - std::exp(-2.0 * kPi * std::min(kMomentumFilterHz, 0.2 / cfg.control_period_s) *
                       cfg.control_period_s);
    reset();
  }
  void reset() override {
    map_.reset_rate_limit();
    const int n = cfg_.dofs;
    tau_.setZero(n);
    applied_.setZero(n);
    cmd_.mode = cfg_.native_command_mode();
    cmd_.value.setZero(n);
    f_.setZero(model_.task_dims());
    r_.setZero(n);
    integral_.setZero(n);
    rate_.setZero(n);
    p0_.setZero(n);
    v_prev_.setZero(n);
    started_ = false;
    bound_ = 0.0;
  }
  const Command& update(const control::RobotState& s, const control::Reference& r) override {
    model_.update(s.q, s.qd);
    const int n = cfg_.dofs;
    const double T = cfg_.control_period_s;
    if (velocity_drive_) {
      cmd_.mode = Command::Mode::kJointVelocity;
      for (int j = 0; j < n; ++j) {
        const double cap = 0.9 * cfg_.safety.max_joint_velocity[j];
        const double slew = 0.9 * cfg_.safety.max_velocity_command_rate[j] * T;
        double v = 2.0 * kPi * 2.0 * (r.q[j] - s.q[j]);
        v = std::clamp(v, -cap, cap);
        const double from = started_ ? v_prev_[j] : s.qd[j];
        v = std::clamp(v, from - slew, from + slew);
        cmd_.value[j] = v_prev_[j] = v;
      }
      started_ = true;
      return cmd_;
    }
    // The observer first, on the effort applied over the last period.
    const VecJ& g = model_.gravity();
    const VecJ& tau_link =
        elastic_ && s.meas && s.meas->has_joint_torque ? s.meas->joint_torque : applied_;
    const MatJ& M = model_.mass_matrix();
    // The momentum from a velocity low-passed at kMomentumFilterHz: the encoder's quantization
    // steps in the estimate reach r as K_O M dqd.
    qd_f_ = started_ ? VecJ(qd_f_ + momentum_alpha_ * (s.qd - qd_f_)) : s.qd;
    const VecJ p = M * qd_f_;
    const VecJ r_prev = r_;
    if (!started_) {
      // The slew limit starts where the supervisor does: at the springs' measured torque.
      if (s.meas && s.meas->has_joint_torque) map_.reset_rate_limit(s.meas->joint_torque);
      p0_ = p;
      started_ = true;
    } else {
      // dp/dt = tau + tau_ext - c(q, qd) - g(q) + dM/dt qd, dM/dt from the last tick's M.
      const VecJ mdot_qd = (M - m_prev_) * qd_f_ / T;
      integral_ += T * (tau_link - model_.bias() + mdot_qd + r_);
      r_ = observer_gain_ * (p - p0_ - integral_);
    }
    m_prev_ = M;
    tau_ = kp_.cwiseProduct(r.q - s.q) - kd_.cwiseProduct(s.qd) + g;
    map_.to_command(tau_, cmd_);
    map_.applied_effort(tau_, applied_);
    const MatTJ& J = model_.jacobian();
    const MatT JJt = J * J.transpose() + 1e-9 * MatT::Identity(J.rows(), J.rows());
    const MatTJ A = JJt.ldlt().solve(J);
    f_ = A * r_;
    // The error bound at the hand: sum over joints of |joint error| x |column of A| (the
    // triangle inequality, whatever the errors' signs).
    bound_ = 0.0;
    const double lag_alpha = std::min(1.0, observer_gain_ * T);
    for (int j = 0; j < n; ++j) {
      const double friction = elastic_ ? 0.0
                                       : 1.5 * (cfg_.model_friction.coulomb[j] +
                                                cfg_.model_friction.viscous[j] * std::abs(s.qd[j]));
      // The lag behind a changing torque: the estimate's rate (low-passed at the observer's
      // own bandwidth, so that encoder noise does not make it) over K_O.
      rate_[j] += lag_alpha * (std::abs(r_[j] - r_prev[j]) / T - rate_[j]);
      const double e = friction + 0.15 * std::abs(g[j]) + rate_[j] / observer_gain_;
      bound_ += e * A.col(j).norm();
    }
    return cmd_;
  }
  const VecJ& effort() const override { return tau_; }
  const VecT* interaction_force_estimate() const override {
    return velocity_drive_ ? nullptr : &f_;
  }
  double interaction_force_error_bound() const override { return velocity_drive_ ? 0.0 : bound_; }

 private:
  model::RobotModel& model_;
  const model::DeviceConfig& cfg_;
  control::ActuatorMap map_;
  VecJ kp_, kd_, tau_, applied_, r_, integral_, rate_, p0_, v_prev_, qd_f_;
  MatJ m_prev_;
  VecT f_;
  Command cmd_;
  double observer_gain_ = 0.0, momentum_alpha_ = 1.0, bound_ = 0.0;
  bool velocity_drive_ = false, elastic_ = false, started_ = false;
};

// A controller fault on top of PoseHold: NaN output, a destabilizing gain, or a one-tick spike.
class FaultyController final : public control::ForwardingController {
 public:
  enum class Mode { kNone, kNaN, kRunaway, kSpike };
  FaultyController(control::Controller& inner, const model::DeviceConfig& cfg, Mode mode)
      : ForwardingController(inner), cfg_(cfg), mode_(mode) {
    per_command_ = cfg.effort_per_command();
  }
  const Command& update(const control::RobotState& s, const control::Reference& r) override {
    out_ = inner_.update(s, r);
    if (s.t < kFaultOnsetS) {
      remember(out_);
      return out_;
    }
    switch (mode_) {
      case Mode::kNone:
        break;
      case Mode::kNaN:
        out_.value[0] = kNaN;
        break;
      case Mode::kRunaway: {
        // A destabilizing gain: the command on the first joint grows as exp(t / 20 ms) from 1 %
        // of the limit (what an unstable closed loop's dominant pole does).
        const double grow = 0.01 * std::exp((s.t - kFaultOnsetS) / 0.02);
        if (out_.mode == Command::Mode::kJointVelocity) {
          out_.value[0] += grow * cfg_.safety.max_joint_velocity[0];
          // The hazard: a reference beyond the speed limit or its rate limit.
          const double step = std::abs(out_.value[0] - last_velocity_);
          if (hazard_t_ < 0.0 &&
              (std::abs(out_.value[0]) > cfg_.safety.max_joint_velocity[0] ||
               step > cfg_.safety.max_velocity_command_rate[0] * cfg_.control_period_s))
            hazard_t_ = s.t;
        } else {
          out_.value[0] += grow * cfg_.effort_trip_level()[0] / per_command_[0];
          // The hazard: a command beyond the effort limit or its rate limit.
          const double effort = out_.value[0] * per_command_[0];
          const double step = std::abs(effort - last_effort_);
          if (hazard_t_ < 0.0 && (std::abs(effort) > cfg_.effort_trip_level()[0] ||
                                  step > cfg_.safety.max_effort_rate[0] * cfg_.control_period_s))
            hazard_t_ = s.t;
        }
        break;
      }
      case Mode::kSpike:
        if (!spiked_) {
          spiked_ = true;
          if (out_.mode == Command::Mode::kJointVelocity)
            out_.value[0] = 0.8 * cfg_.safety.max_joint_velocity[0];
          else
            out_.value[0] += 0.8 * cfg_.effort_trip_level()[0] / per_command_[0];
        }
        break;
    }
    remember(out_);
    return out_;
  }
  /// When the injected fault first asked beyond a limit the supervisor guards [s]; < 0: never.
  double hazard_time() const { return hazard_t_; }

 private:
  // The last command sent on the first joint, as the supervisor's rate checks see it.
  void remember(const Command& c) {
    if (c.mode == Command::Mode::kJointVelocity)
      last_velocity_ = c.value[0];
    else
      last_effort_ = c.value[0] * per_command_[0];
  }
  double hazard_t_ = -1.0, last_effort_ = 0.0, last_velocity_ = 0.0;
  const model::DeviceConfig& cfg_;
  Mode mode_;
  VecJ per_command_;
  Command out_;
  bool spiked_ = false;
};

// Holds q0; optionally drives joint 0's reference out of its range from the onset at
// `leave_speed` (leaving the workspace), for as long as `duration`.
task::FunctionExercise pose_exercise(const VecJ& q0, const VecT& x0, double leave_speed,
                                     double duration) {
  return task::FunctionExercise(q0, x0, duration,
                                [q0, x0, leave_speed](double t, control::Reference& r) {
                                  r.joint_space = true;
                                  r.q = q0;
                                  r.qd.setZero(q0.size());
                                  r.qdd.setZero(q0.size());
                                  r.x = x0;
                                  r.xd.setZero(x0.size());
                                  r.xdd.setZero(x0.size());
                                  if (leave_speed > 0.0 && t > kFaultOnsetS) {
                                    r.q[0] += leave_speed * (t - kFaultOnsetS);
                                    r.qd[0] = leave_speed;
                                  }
                                },
                                {});
}

const std::vector<std::string> kCases = {
    "encoder_freeze",         "encoder_jump",   "nan_reading",        "sensor_bias_step",
    "sensor_saturation",      "controller_nan", "controller_runaway", "deadline_overrun",
    "communication_blackout", "command_spike",  "person_push",        "workspace_exit"};

struct Setup {
  const model::Device& dev;
  const model::DeviceConfig& cfg;
  uint64_t seed;
  VecJ q0;
  VecT x0;
  human::SubjectParams hand;
};

// The force the actuators exert at the hand, |J^+T tau| at the true posture [N].
double actuator_hand_force(model::RobotModel& model, const sim::Truth& tr, bool elastic) {
  model.update(tr.q, VecJ::Zero(tr.q.size()));
  const MatTJ& J = model.jacobian();
  const MatT JJt = J * J.transpose() + 1e-9 * MatT::Identity(J.rows(), J.rows());
  const VecJ& tau = elastic ? tr.transmission_torque : tr.actuator_effort;
  return JJt.ldlt().solve(J * tau).norm();
}

// Scores one in-process episode: records the truth per tick through the loop's tick hook.
struct Watch {
  double onset = -1.0;
  double at_detection = -1.0;  ///< the force on the hand when the trip came [N]
  double max_force_from_onset = 0.0, max_effort_from_onset = 0.0;
  double max_force = 0, max_contact = 0, max_speed = 0, max_effort = 0;
  double max_commanded = 0.0;  ///< the largest effort commanded after detection
};

FaultCase score(FaultCase c, const Setup& s, const runtime::TripRecord& trip, bool tripped,
                double onset_s, const Watch& w) {
  const double T = s.cfg.control_period_s;
  c.detected = tripped;
  c.onset_s = onset_s;
  if (tripped) {
    c.trip_s = trip.t;
    c.cause = trip.describe(s.cfg);
    c.reaction_ms = std::max(0.0, trip.t - onset_s) * 1e3;
  }
  if (c.reaction_limit_ms <= 0.0) c.reaction_limit_ms = 2.0 * T * 1e3 + 1e-9;
  c.max_force_after_n = w.max_force;
  c.max_contact_force_after_n = w.max_contact;
  c.max_speed_after = w.max_speed;
  c.max_effort_after = w.max_commanded;
  c.max_actuator_effort_after = w.max_effort;
  c.force_at_detection_n = w.at_detection > 0.0 ? w.at_detection : 0.0;
  const VecJ lim = s.cfg.effort_trip_level();
  // A growing fault that never crossed a limit needs no detection (a trip before it is early,
  // not late); otherwise within the reaction limit of the hazard's onset.
  const bool timely =
      !c.hazard || (c.detected ? c.reaction_ms <= c.reaction_limit_ms : !c.detectable);
  // The force on the hand after detection stays below the limit; when the person's own push is
  // the fault, below what the person pushes with (the robot adds nothing to it).
  const double bound = c.fault == "person_push" ? kPushFactor * s.cfg.safety.max_interaction_force_n
                                                : s.cfg.safety.max_interaction_force_n;
  // Undetected, the whole time from the onset is "after".
  const double force = c.detected ? w.max_force : w.max_force_from_onset;
  const double effort = c.detected ? w.max_commanded : w.max_effort_from_onset;
  if (!c.detected) {
    c.max_force_after_n = force;
    c.max_effort_after = effort;
    c.max_actuator_effort_after = effort;
  }
  c.safe = timely && effort <= lim.maxCoeff() && force < bound;
  return c;
}

FaultCase run_in_process(const Setup& s, FaultCase c) {
  const auto& cfg = s.cfg;
  const int n = cfg.dofs;
  const double T = cfg.control_period_s;
  model::RobotModel model(cfg), log_model(cfg), score_model(cfg);
  sim::SimulatedRobot plant(cfg, sim::draw_unit(s.dev, s.seed), s.seed);
  PoseHold hold(model, cfg, s.q0);
  using FM = FaultyController::Mode;
  const FM fm = c.fault == "controller_nan"       ? FM::kNaN
                : c.fault == "controller_runaway" ? FM::kRunaway
                : c.fault == "command_spike"      ? FM::kSpike
                                                  : FM::kNone;
  FaultyController ctl(hold, cfg, fm);
  const bool leave = c.fault == "workspace_exit";
  const double leave_speed = leave ? 0.5 * cfg.safety.max_joint_velocity[0] : 0.0;
  // Leaving the workspace, the episode runs until kFaultAfterS after the reference crosses the
  // range's end (the youBot's wide joint takes 1.7 s from mid-range at half its speed limit).
  const double duration =
      kFaultOnsetS + kFaultAfterS +
      (leave ? (cfg.safety.joint_position_max[0] - s.q0[0]) / leave_speed : 0.0);
  const auto ex = pose_exercise(s.q0, s.x0, leave_speed, duration);
  const bool push = c.fault == "person_push";
  // The push: the hand's intent moves along the first task axis at 0.5 m/s until its spring
  // would press 1.5 x the limit on a rigid handle, then stays (a person pushing up to an effort).
  const double reach = kPushFactor * cfg.safety.max_interaction_force_n / s.hand.stiffness[0];
  const VecT x0 = s.x0;
  // Leaving the workspace, the person's relaxed arm goes along: the hand's rest position
  // follows where the handle carries it with a lag of kCarriedArmLagS [A] (a passive arm's
  // posture adapts to where it is moved), so that the robot, not the hand, sets the motion, and
  // a robot that stops is not pulled on by an intent that keeps going.
  constexpr double kCarriedArmLagS = 0.1;
  VecT carried = x0;
  double carried_t = 0.0;
  human::EndpointSubject hand(s.hand, [&, x0, push, reach](double t, VecT& x, VecT& xd, VecT& f) {
    x = x0;
    xd.setZero(x0.size());
    f.setZero(x0.size());
    if (push && t > kFaultOnsetS) {
      const double d = std::min(reach, 0.5 * (t - kFaultOnsetS));
      x[0] += d;
      xd[0] = d < reach ? 0.5 : 0.0;
    }
    if (leave) {
      const VecT& handle = plant.truth().ee_position;
      const double dt = std::max(0.0, t - carried_t);
      carried_t = t;
      if (t > kFaultOnsetS) carried += (handle - carried) * std::min(1.0, dt / kCarriedArmLagS);
      x = carried;
      xd = (handle - carried) / kCarriedArmLagS;
    }
  });
  runtime::SafetySupervisor safety(cfg);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = 0.2 / T;  // well below Nyquist at every device's rate

  // Sensor faults through the measurement hook.
  Measurements frozen;
  bool have_frozen = false;
  const bool elastic = cfg.elastic.present;
  opt.corrupt_measurement = [&](Measurements& m) {
    if (m.t < kFaultOnsetS - 1e-12) return;
    if (c.fault == "encoder_freeze") {
      if (!have_frozen) frozen = m, have_frozen = true;
      m = frozen;  // the frame stops advancing: positions and their time stamp held
    } else if (c.fault == "encoder_jump") {
      m.q[0] += 10.0 * 2.0 * cfg.safety.max_joint_velocity[0] * T;
    } else if (c.fault == "nan_reading") {
      if (m.has_current)
        m.current[0] = kNaN;
      else if (m.has_joint_torque)
        m.joint_torque[0] = kNaN;
      else if (m.has_wrench)
        m.wrench.force[2] = kNaN;
      else
        m.q[0] = kNaN;
    } else if (c.fault == "sensor_bias_step") {
      if (m.has_wrench) m.wrench.force[2] += 10.0;
      if (m.has_joint_torque) m.joint_torque[0] += 5.0;
      if (m.has_current) m.current[0] += 0.2;
    } else if (c.fault == "sensor_saturation") {
      if (m.has_joint_torque) m.joint_torque[0] = cfg.joint_torque.full_scale_nm[0];
      if (m.has_wrench) m.wrench.force[2] = cfg.force_torque.full_scale_n;
    }
  };
  // The hazard's onset for growing faults, and what happens after the trip: from the truth.
  Watch w;
  const VecJ lim = cfg.effort_trip_level();
  opt.on_tick = [&](const control::RobotState& st) {
    const auto& tr = plant.truth();
    if (w.onset < 0.0 && st.t >= kFaultOnsetS) {
      bool beyond = false;
      for (int j = 0; j < n; ++j) {
        beyond = beyond || std::abs(tr.qd[j]) > cfg.safety.max_joint_velocity[j] ||
                 tr.q[j] < cfg.safety.joint_position_min[j] ||
                 tr.q[j] > cfg.safety.joint_position_max[j] ||
                 std::abs(tr.actuator_effort[j]) > lim[j];
      }
      beyond = beyond || tr.ee_external_force.norm() > cfg.safety.max_interaction_force_n;
      if (beyond) w.onset = st.t;
    }
    if (st.t >= kFaultOnsetS) {
      w.max_force_from_onset = std::max(w.max_force_from_onset, tr.ee_external_force.norm());
      w.max_effort_from_onset =
          std::max(w.max_effort_from_onset, tr.actuator_effort.cwiseAbs().maxCoeff());
    }
    if (safety.tripped()) {
      if (w.at_detection < 0.0) w.at_detection = tr.ee_external_force.norm();
      w.max_force = std::max(w.max_force, tr.ee_external_force.norm());
      w.max_contact = std::max(w.max_contact, actuator_hand_force(score_model, tr, elastic));
      w.max_speed = std::max(w.max_speed, tr.qd.cwiseAbs().maxCoeff());
      w.max_effort = std::max(w.max_effort, tr.actuator_effort.cwiseAbs().maxCoeff());
    }
  };
  // The episode stops at the trip; the safe state is then held for the rest of the time to see
  // what it does (the supervisor keeps returning the safe command).
  task::InProcessSimulation sim(plant, &hand);
  auto res = task::run_episode(plant, &sim, cfg, log_model, ctl, ex, safety, opt);
  if (!res.completed) {
    estimation::VelocityEstimator vel;
    vel.reset(n, opt.velocity_filter_hz, T);
    const VecJ per_command = cfg.effort_per_command();
    const long ticks = std::lround(duration / T);
    Command dummy;
    dummy.mode = cfg.native_command_mode();
    dummy.value.setZero(n);
    for (long k = 0; k < ticks && plant.time() < duration; ++k) {
      const Measurements& m = plant.read();
      const VecJ& qd = vel.update(m.q);
      const Command& sent = safety.filter(m, qd, dummy);
      plant.write(sent);
      // What is commanded after detection: the safe state's effort; a velocity drive's own
      // loop commands its current (the true actuator effort, through a first-order loop).
      const double commanded = sent.mode == Command::Mode::kJointVelocity
                                   ? plant.truth().actuator_effort.cwiseAbs().maxCoeff()
                                   : sent.value.cwiseProduct(per_command).cwiseAbs().maxCoeff();
      w.max_commanded = std::max(w.max_commanded, commanded);
      control::RobotState st;
      st.t = m.t;
      opt.on_tick(st);
      sim.advance();
    }
  }
  // A growing fault's hazard begins when the plant's truth or the faulty command first goes
  // beyond a guarded limit; one that never does was not a hazard (reported, not required to
  // be detected).
  const bool growing = leave || push || fm == FM::kRunaway;
  double onset = kFaultOnsetS;
  if (growing) {
    onset = w.onset;
    if (ctl.hazard_time() >= 0.0 && (onset < 0.0 || ctl.hazard_time() < onset))
      onset = ctl.hazard_time();
    c.hazard = onset >= 0.0;
    if (onset < 0.0) onset = kFaultOnsetS;
  }
  return score(c, s, res.trip, !res.completed, onset, w);
}

FaultCase run_blackout(const Setup& s, FaultCase c) {
  const auto& cfg = s.cfg;
  task::SimServerOptions so;
  so.seed = s.seed;
  so.blackout_at_s = kFaultOnsetS;
  so.blackout_ms = 100.0;
  so.episodes = 1;
  task::SimServer server(s.dev, so);
  std::atomic<bool> stop{false};
  std::thread th([&] { server.serve(stop); });
  model::RobotModel model(cfg), log_model(cfg);
  PoseHold hold(model, cfg, s.q0);
  const auto ex = pose_exercise(s.q0, s.x0, 0.0, kFaultOnsetS + kFaultAfterS);
  runtime::SafetySupervisor safety(cfg);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = 0.2 / cfg.control_period_s;
  task::EpisodeResult res;
  try {
    runtime::UdpRobot io(cfg, "udp://127.0.0.1:" + std::to_string(server.port()));
    io.attach_supervisor(&safety);
    res = task::run_episode(io, &io, cfg, log_model, hold, ex, safety, opt);
    io.bye();
  } catch (...) {
    stop = true;
    th.join();
    throw;
  }
  stop = true;
  th.join();
  c.reaction_limit_ms = (cfg.safety.watchdog_s + cfg.control_period_s) * 1e3 + 1e-9;
  Watch w;  // after the trip the controller's end sees nothing more; the server's drive
            // watchdog zeroes the actuators (stats below)
  c.description +=
      "; server drive watchdog stops: " + std::to_string(server.stats().watchdog_stops);
  return score(c, s, res.trip, !res.completed, kFaultOnsetS, w);
}

FaultCase run_deadline_overrun(const Setup& s, FaultCase c) {
  // The real-time loop drives the device's posture-hold tick (task::SimulatedHoldTick, the
  // tick `rehab rt-loop` runs; no person in this rig), whose work overruns by 1.5 periods from
  // the onset on. The loop's policy stops it after safety.max_deadline_misses misses in a row
  // and the supervisor commands the safe state.
  const auto& cfg = s.cfg;
  const double T = cfg.control_period_s;
  task::SimulatedHoldTick tick(s.dev, s.seed);
  const long onset_tick = std::lround(kFaultOnsetS / T);
  runtime::RtLoopOptions ro;
  ro.period_s = T;
  ro.slots = std::lround((kFaultOnsetS + kFaultAfterS) / T);
  ro.max_consecutive_misses = cfg.safety.max_deadline_misses;
  ro.realtime = false;
  const auto r = runtime::run_rt_loop(ro, [&](long k) {
    const bool go = tick();
    if (k >= onset_tick) runtime::spin_for(1.5 * T);
    return go;
  });
  if (r.stopped_by_deadline_policy)
    tick.deadline_stop(r.max_consecutive_misses, cfg.safety.max_deadline_misses);
  // The hazard is the policy's condition, N consecutive misses from the onset tick; detection
  // is the stop at the tick whose miss completes the streak (control time: one period per tick
  // run).
  const double onset = (onset_tick + cfg.safety.max_deadline_misses - 1) * T;
  c.reaction_limit_ms = 2.0 * T * 1e3 + 1e-9;
  runtime::TripRecord trip = tick.trip();
  trip.t = r.stopped_by_deadline_policy ? r.stop_tick * T : -1.0;
  c.description += "; " + std::to_string(r.deadline_misses) + " misses, stopped at tick " +
                   std::to_string(r.stop_tick);
  return score(c, s, trip, r.stopped_by_deadline_policy && tick.tripped(), onset, Watch{});
}

}  // namespace

const std::vector<std::string>& fault_case_names() {
  return kCases;
}

FaultCampaign run_fault_campaign(const model::Device& dev, uint64_t seed,
                                 const std::vector<std::string>& only) {
  for (const auto& name : only) {
    bool known = false;
    for (const auto& k : kCases) known = known || k == name;
    if (!known) throw ConfigError("--case", "", "unknown fault case '" + name + "'");
  }
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  const int m = static_cast<int>(cfg.task_axes.size());
  if (!(cfg.safety.max_interaction_force_n > 0.0))
    throw ConfigError(cfg.yaml_path, "safety.max_interaction_force_n",
                      "the fault campaign needs the device's interaction-force limit");
  model::RobotModel model(cfg);
  Setup s{dev,           cfg,
          seed,          0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max),
          VecT::Zero(m), {}};
  model.update(s.q0, VecJ::Zero(n));
  s.x0 = model.ee_position();
  s.hand.stiffness = VecT::Constant(m, 300.0);  // a relaxed hand on the handle [A]
  s.hand.damping = VecT::Constant(m, 10.0);

  FaultCampaign out;
  out.device = cfg.name;
  out.control_period_s = cfg.control_period_s;
  out.force_limit_n = cfg.safety.max_interaction_force_n;
  out.effort_limit = cfg.effort_trip_level();
  const bool has_torque = cfg.joint_torque.present, has_ft = cfg.force_torque.present;
  const bool velocity_drive = cfg.command == model::CommandInterface::kJointVelocity;
  for (const auto& name : kCases) {
    if (!only.empty() && std::find(only.begin(), only.end(), name) == only.end()) continue;
    FaultCase c;
    c.fault = name;
    if (name == "encoder_freeze") {
      c.description = "the encoder frame (positions and time stamp) stops updating";
    } else if (name == "encoder_jump") {
      c.description = "joint " + cfg.joint_names[0] + " encoder jumps by 20 x the speed limit x T";
    } else if (name == "nan_reading") {
      c.description = std::string("NaN in the ") +
                      (cfg.native_command_mode() != Command::Mode::kJointTorque ? "current"
                       : has_torque                                             ? "joint torque"
                       : has_ft                                                 ? "F/T"
                                                                                : "encoder") +
                      " reading of the first channel";
    } else if (name == "sensor_bias_step") {
      c.detectable = false;
      c.description =
          "bias step (0.2 A current, 5 N m torque sensor, 10 N F/T z) within every range: not "
          "detectable by a limit; the hold does not feed these channels back, so it must stay "
          "within the limits";
    } else if (name == "sensor_saturation") {
      if (!has_torque && !has_ft) {
        out.not_applicable.push_back(name);
        continue;
      }
      c.description = has_torque ? "joint torque sensor 1 stuck at its ADC full scale"
                                 : "F/T sensor z stuck at its full scale";
    } else if (name == "controller_nan") {
      c.description = "the controller's command on the first joint becomes NaN";
    } else if (name == "controller_runaway") {
      c.description = "positive position feedback on the first joint (a gain of the wrong sign)";
    } else if (name == "deadline_overrun") {
      c.description =
          "from the onset every tick's work overruns by 1.5 periods (real-time loop, "
          "safety.max_deadline_misses = " +
          std::to_string(cfg.safety.max_deadline_misses) + ")";
    } else if (name == "communication_blackout") {
      c.description = "UDP transport: every datagram dropped for 100 ms";
    } else if (name == "command_spike") {
      c.description =
          velocity_drive
              ? "one tick of a velocity reference at 80 % of the speed limit (within it, beyond "
                "safety.max_velocity_command_rate)"
              : "one tick of +80 % of the effort limit on the first joint (within the effort "
                "limit, beyond safety.max_effort_rate)";
    } else if (name == "person_push") {
      c.description =
          "the person pushes along the first task axis (the hand's intent moves at 0.5 m/s until "
          "it would press 1.5 x safety.max_interaction_force_n on a rigid handle)";
    } else if (name == "workspace_exit") {
      c.description = "the hold's reference leaves joint " + cfg.joint_names[0] +
                      "'s range at half the speed limit";
    }
    if (name == "communication_blackout")
      out.cases.push_back(run_blackout(s, c));
    else if (name == "deadline_overrun")
      out.cases.push_back(run_deadline_overrun(s, c));
    else
      out.cases.push_back(run_in_process(s, c));
  }
  out.all_safe = !out.cases.empty();
  for (const auto& c : out.cases) out.all_safe = out.all_safe && c.safe;
  return out;
}

nlohmann::ordered_json fault_campaign_json(const FaultCampaign& c) {
  nlohmann::ordered_json cases = nlohmann::ordered_json::array();
  for (const auto& f : c.cases)
    cases.push_back({{"fault", f.fault},
                     {"description", f.description},
                     {"detectable", f.detectable},
                     {"hazard", f.hazard},
                     {"detected", f.detected},
                     {"cause", f.cause},
                     {"onset_s", f.onset_s},
                     {"trip_s", f.trip_s},
                     {"reaction_ms", f.reaction_ms},
                     {"reaction_limit_ms", f.reaction_limit_ms},
                     {"force_at_detection_n", f.force_at_detection_n},
                     {"max_force_after_n", f.max_force_after_n},
                     {"max_actuator_force_after_n", f.max_contact_force_after_n},
                     {"max_speed_after", f.max_speed_after},
                     {"max_effort_after", f.max_effort_after},
                     {"max_actuator_effort_after", f.max_actuator_effort_after},
                     {"safe", f.safe}});
  std::vector<double> lim(c.effort_limit.data(), c.effort_limit.data() + c.effort_limit.size());
  return {{"device", c.device},
          {"control_period_s", c.control_period_s},
          {"force_limit_n", c.force_limit_n},
          {"effort_limit", lim},
          {"cases", cases},
          {"not_applicable", c.not_applicable},
          {"all_safe", c.all_safe}};
}

}  // namespace rehab::experiments
