#include "rehab/control/joint_control.hpp"

#include <algorithm>
#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::control {
namespace {

VecJ list(const core::ParamTree& p, const std::string& key, int n) {
  const auto v = p.numbers(key, n);
  VecJ out(n);
  for (int i = 0; i < n; ++i) {
    if (!(v[i] >= 0.0)) p.fail(key, "entries must be >= 0");
    out[i] = v[i];
  }
  return out;
}

}  // namespace

DynamicsCompensation::DynamicsCompensation(model::RobotModel& model, const VecJ& jm)
    : model_(model), jm_(jm) {
  const int n = model.dofs();
  const int m = model.task_dims();
  kappa_.setZero(n);
  tm_.setZero(n);
  tcc_.setZero(n);
  tgr_.setZero(n);
  acc_.setZero(m);
  // Holding a mass against gravity takes +m g along world z, in task coordinates.
  g_task_ = model.config().gravity_task();
}

void DynamicsCompensation::compute(const VecJ& q, const VecJ& qd, const VecJ& qdd) {
  model_.update(q, qd);
  const MatJ& M = model_.mass_matrix();
  // Link-side inertia: the model's M holds the reflected rotor inertia as armature; eq. (3)
  // keeps J_m q'' on the left, so T_m uses M - J_m (Ugurlu eq. 3-5).
  tm_.noalias() = M * qdd;
  tm_ -= jm_.cwiseProduct(qdd);
  tgr_ = model_.gravity().cwiseProduct(VecJ::Ones(jm_.size()) + kappa_);
  tcc_ = model_.bias() - model_.gravity();
  if (tip_mass_ > 0.0) {
    // Point mass at the end-effector: tau = m J^T (J q'' + J' q' + g).
    const MatTJ& J = model_.jacobian();
    acc_.noalias() = J * qdd;
    tm_.noalias() += tip_mass_ * (J.transpose() * acc_);
    tcc_.noalias() += tip_mass_ * (J.transpose() * model_.jdot_qdot());
    tgr_.noalias() += tip_mass_ * (J.transpose() * g_task_);
  }
  if (arm_) {
    arm_->terms(q, qd, qdd, a_, b_, c_);
    if (!arm_gravity_only_) {
      tm_ += a_;
      tcc_ += b_;
    }
    tgr_ += c_;
  }
}

JointControlOptions JointControlOptions::from_params(const core::ParamTree& p, int n) {
  JointControlOptions o;
  const double T = p.positive("sensing.control_period_s");
  o.accel_filter_hz = p.positive("controller.accel_filter_hz");
  o.dob_cutoff_hz = p.positive("controller.dob_cutoff_hz");
  o.dob_feedback_cutoff_hz = p.positive("controller.pid.dob_cutoff_hz");
  o.dob_noise_filter_hz = p.non_negative("controller.dob_noise_filter_hz");
  if (!(o.dob_noise_filter_hz < 0.5 / T))
    p.fail("controller.dob_noise_filter_hz", "must be below Nyquist");
  o.friction_deadband = p.non_negative("controller.friction_deadband_rad_s");
  o.kp = list(p, "controller.pid.kp", n);
  o.ki = list(p, "controller.pid.ki", n);
  o.kd = list(p, "controller.pid.kd", n);
  o.spring_k.setZero(n);
  o.spring_b.setZero(n);
  if (!(o.dob_cutoff_hz < 0.5 / T)) p.fail("controller.dob_cutoff_hz", "must be below Nyquist");
  if (!(o.dob_feedback_cutoff_hz < 0.5 / T))
    p.fail("controller.pid.dob_cutoff_hz", "must be below Nyquist");
  return o;
}

JointController::JointController(model::RobotModel& model, const VecJ& jm,
                                 const identification::IdentifiedFriction& friction,
                                 const JointControlOptions& options)
    : comp_(model, jm), fr_(friction), o_(options), map_(model.config()) {
  comp_.set_gravity_error(friction.gravity_error);
  const int n = model.dofs();
  for (const VecJ* v : {&o_.kp, &o_.ki, &o_.kd})
    if (o_.input == JointControlOptions::Input::kPid && v->size() != n)
      throw ConfigError("", "controller.pid", "one gain per joint expected");
  if (o_.input == JointControlOptions::Input::kSpring &&
      (o_.spring_k.size() != n || o_.spring_b.size() != n))
    throw ConfigError("", "controller.spring", "one value per joint expected");
  reset();
}

void JointController::reset() {
  map_.reset_rate_limit();
  const int n = comp_.model().dofs();
  const double T = comp_.model().config().control_period_s;
  if (o_.dob_feedback)
    dob_.reset(comp_.jm(), o_.dob_feedback_cutoff_hz, T);
  else
    dob_.reset(comp_.jm(), o_.dob_cutoff_hz, T, o_.dob_noise_filter_hz);
  acc_.reset(n, o_.accel_filter_hz, T);
  tau_.setZero(n);
  u_prev_.setZero(n);
  u_.setZero(n);
  integ_.setZero(n);
  err_.setZero(n);
  applied_.setZero(n);
  q0_.setZero(n);
  tinp_.setZero(n);
  tfr_.setZero(n);
  cmd_.value.setZero(n);
  first_ = true;
  rec_.clear();
  rec_.reserve(capacity_);
}

const Command& JointController::update(const RobotState& s, const Reference& r) {
  const int n = static_cast<int>(s.q.size());
  const double T = comp_.model().config().control_period_s;
  if (first_) {
    q0_ = s.q;  // the spring's rest position: the initial joint position (sec. IV-B1)
    first_ = false;
  }
  const VecJ& qdd = acc_.update(s.qd);
  comp_.compute(s.q, s.qd, qdd);
  tau_.setZero(n);
  if (o_.inertia) tau_ += comp_.inertia();
  if (o_.coriolis) tau_ += comp_.coriolis();
  if (o_.gravity) tau_ += comp_.gravity();
  for (int j = 0; j < n; ++j) {
    const double v = o_.friction_on_reference && r.joint_space ? r.qd[j] : s.qd[j];
    tfr_[j] = o_.friction ? fr_.torque(j, v, o_.friction_deadband) : 0.0;
  }
  tau_ += tfr_;
  switch (o_.input) {
    case JointControlOptions::Input::kPid: {
      err_ = r.q - s.q;
      integ_ += err_ * T;
      tinp_ =
          o_.kp.cwiseProduct(err_) + o_.ki.cwiseProduct(integ_) + o_.kd.cwiseProduct(r.qd - s.qd);
      break;
    }
    case JointControlOptions::Input::kSpring:  // eq. (13): T_inp = -K q - B q'
      tinp_ = -o_.spring_k.cwiseProduct(s.q - q0_) - o_.spring_b.cwiseProduct(s.qd);
      break;
    case JointControlOptions::Input::kNone:
      tinp_.setZero(n);
      break;
  }
  // DOB on the compensated plant J_m q'' = u + T_d, u = the input of the last tick (eq. 6-8).
  const VecJ& est = dob_.update(s.q, u_prev_);
  u_ = tinp_;
  if (o_.dob_feedback) u_ -= est;  // Fig. 8: T^_d fed back in position control only
  const VecJ model_part = tau_;
  tau_ += u_;
  u_prev_ = u_;
  map_.to_command(tau_, cmd_);
  map_.applied_effort(tau_, applied_);
  for (int j = 0; j < n; ++j) {
    if (applied_[j] == tau_[j]) continue;
    // Saturated (anti-windup): the DOB is told the input the drive was actually asked for, not
    // the one it could not give (else it reads the shortfall as a disturbance and feeds it back
    // on top), and the PID integral stops while the command is at its limit.
    u_prev_[j] = applied_[j] - model_part[j];
    if (o_.input == JointControlOptions::Input::kPid) integ_[j] -= err_[j] * T;
  }
  if (rec_.size() < rec_.capacity()) {
    Sample smp;
    smp.t = s.t;
    smp.dob = est;
    smp.input = tinp_;
    smp.model = model_part;
    smp.cmd = tau_;
    smp.qdd = qdd;
    rec_.push_back(smp);
  }
  return cmd_;
}

RampSchedule RampSchedule::from_params(const core::ParamTree& p, int joint, int n) {
  RampSchedule s;
  s.joint = joint;
  const auto centre = p.numbers("identification.sweep_centre_rad", n);
  const auto held = p.numbers("identification.held_at_rad", n);
  s.hold.resize(n);
  for (int j = 0; j < n; ++j) s.hold[j] = j == joint ? centre[j] : held[j];
  const auto speeds = p.numbers("identification.speeds_rad_s");
  if (speeds.empty()) p.fail("identification.speeds_rad_s", "needs at least one speed");
  const double dmin = p.positive("identification.min_travel_rad");
  const double dmax = p.positive("identification.max_travel_rad");
  const double tsweep = p.positive("identification.sweep_time_s");
  const double a = p.positive("identification.accel_rad_s2");
  const double settle = p.non_negative("identification.settle_s");
  const double period = p.numbers("identification.friction_period_rad", n)[joint];
  const double c = s.hold[joint];
  double t = 0.0, q = c;
  // Each phase: constant acceleration from (t, q, v0) for dt.
  auto knot = [&](double dt, double v0, double acc) {
    s.knots_t.push_back(t);
    s.knots_q.push_back(q);
    s.knots_v.push_back(v0);
    q += v0 * dt + 0.5 * acc * dt * dt;
    t += dt;
  };
  // A trapezoidal move to `target` at cruise speed `v`; returns the cruise window.
  auto move = [&](double target, double v) {
    const double d = target - q;
    if (std::abs(d) < 1e-12) return std::make_pair(t, t);
    const double sgn = d >= 0 ? 1.0 : -1.0;
    double vc = std::abs(v);
    double ta = vc / a;
    if (a * ta * ta > std::abs(d)) {  // triangular
      ta = std::sqrt(std::abs(d) / a);
      vc = a * ta;
    }
    const double tc = (std::abs(d) - a * ta * ta) / vc;
    knot(ta, 0.0, sgn * a);
    const double t0 = t;
    knot(tc, sgn * vc, 0.0);
    const double t1 = t;
    knot(ta, sgn * vc, -sgn * a);
    return std::make_pair(t0, t1);
  };
  auto pause = [&](double dt) { knot(dt, 0.0, 0.0); };
  pause(0.3);
  for (double v : speeds) {
    if (!(v > 0.0)) p.fail("identification.speeds_rad_s", "speeds must be > 0");
    const double d = std::clamp(v * tsweep, dmin, dmax);
    move(c - 0.5 * d, 0.5);
    pause(0.2);
    for (double dir : {1.0, -1.0}) {
      const auto w = move(c + dir * 0.5 * d, v);
      // Samples from `settle` after reaching the speed to `settle` before braking: the window
      // then spans the same positions, centred on c, in both directions and at every speed, so
      // the model's gravity over a window does not change with the speed or the direction and
      // its error kappa does not trade against the viscous slope or the stiction asymmetry.
      if (w.second - w.first > 2.0 * settle + 0.05) {
        // Trimmed about its middle to whole periods of the gear's friction ripple (when it
        // covers one): a ripple that repeats along the travel then averages out of every window
        // alike, instead of biasing slow and fast sweeps differently.
        double t0 = w.first + settle, t1 = w.second - settle;
        const double periods = std::floor(v * (t1 - t0) / period);
        if (periods >= 1.0) {
          const double mid = 0.5 * (t0 + t1), half = 0.5 * periods * period / v;
          t0 = mid - half;
          t1 = mid + half;
        }
        s.sweeps.push_back({t0, t1, dir * v});
      }
      pause(0.2);
    }
  }
  move(c, 0.5);
  pause(0.2);
  s.knots_t.push_back(t);  // closes the last phase
  s.knots_q.push_back(q);
  s.knots_v.push_back(0.0);
  s.duration = t;
  return s;
}

void RampSchedule::reference(double t, double& q, double& qd, double& qdd) const {
  // Phase k starts at knots_t[k] with position knots_q[k] and velocity knots_v[k]; its
  // acceleration follows from the next phase's start.
  const auto it = std::upper_bound(knots_t.begin(), knots_t.end(), t);
  size_t k = it == knots_t.begin() ? 0 : static_cast<size_t>(it - knots_t.begin()) - 1;
  if (k + 1 >= knots_t.size()) {
    q = knots_q.back();
    qd = 0.0;
    qdd = 0.0;
    return;
  }
  const double dt = knots_t[k + 1] - knots_t[k];
  const double acc = dt > 0 ? (knots_v[k + 1] - knots_v[k]) / dt : 0.0;
  const double tau = t - knots_t[k];
  q = knots_q[k] + knots_v[k] * tau + 0.5 * acc * tau * tau;
  qd = knots_v[k] + acc * tau;
  qdd = acc;
}

RampFrictionController::RampFrictionController(model::RobotModel& model, const VecJ& jm,
                                               const RampSchedule& schedule, const VecJ& kp,
                                               const VecJ& ki, const VecJ& kd,
                                               double accel_filter_hz)
    : comp_(model, jm),
      sch_(schedule),
      kp_(kp),
      ki_(ki),
      kd_(kd),
      accel_hz_(accel_filter_hz),
      map_(model.config()) {
  if (sch_.knots_t.size() < 2) throw ConfigError("", "identification", "empty ramp schedule");
  reset();
}

void RampFrictionController::reset() {
  map_.reset_rate_limit();
  const int n = comp_.model().dofs();
  acc_.reset(n, accel_hz_, comp_.model().config().control_period_s);
  tau_.setZero(n);
  integ_.setZero(n);
  qr_ = sch_.hold;
  qdr_.setZero(n);
  qddr_.setZero(n);
  cmd_.value.setZero(n);
  rec_.clear();
  rec_.reserve(capacity_);
}

const Command& RampFrictionController::update(const RobotState& s, const Reference&) {
  const int j = sch_.joint;
  const double T = comp_.model().config().control_period_s;
  sch_.reference(s.t, qr_[j], qdr_[j], qddr_[j]);
  acc_.update(s.qd);
  // Feed-forward of the model's dynamics along the reference, PID on the tracking error.
  comp_.compute(s.q, s.qd, qddr_);
  const VecJ e = qr_ - s.q;
  integ_ += e * T;
  tau_ = kp_.cwiseProduct(e) + ki_.cwiseProduct(integ_) + kd_.cwiseProduct(qdr_ - s.qd) +
         comp_.inertia() + comp_.coriolis() + comp_.gravity();
  map_.to_command(tau_, cmd_);
  if (rec_.size() < rec_.capacity()) {
    Sample smp;
    smp.t = s.t;
    smp.q = s.q[j];
    smp.v = s.qd[j];
    smp.cmd = tau_[j];
    smp.g_model = comp_.gravity()[j];
    rec_.push_back(smp);
  }
  return cmd_;
}

}  // namespace rehab::control
