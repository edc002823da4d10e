#include "rehab/runtime/safety.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "rehab/model/robot_model.hpp"

namespace rehab::runtime {
namespace {

// True only for a finite value within [lo, hi]; NaN fails every comparison and so fails here.
bool within(double v, double lo, double hi) {
  return v >= lo && v <= hi;
}

// TripRecord::joint for a cause that is no joint's: the F/T sensor (-1), the time stamp.
constexpr int kTimeStamp = -2;
constexpr int kForceEstimate = -3;
constexpr int kFirstTimeStamp = -4;  // the time stamp of the first frame after reset()

}  // namespace

SafetySupervisor::SafetySupervisor(const model::DeviceConfig& cfg)
    : lim_(cfg.safety), period_(cfg.control_period_s) {
  const int n = cfg.dofs;
  mode_ = cfg.native_command_mode();
  // Effort per unit of command: a current (current and velocity drives) or a joint effort.
  effort_per_command_ = cfg.effort_per_command();
  max_interaction_force_ = cfg.safety.max_interaction_force_n;
  effort_limit_ = cfg.effort_trip_level();
  torque_sensor_rail_.setZero(n);
  if (cfg.joint_torque.present)
    for (int j = 0; j < n; ++j)
      torque_sensor_rail_[j] = cfg.joint_torque.full_scale_nm[j] - cfg.joint_torque.resolution(j);
  if (cfg.force_torque.present) ft_rail_n_ = cfg.force_torque.full_scale_n;
  out_.mode = mode_;
  out_.value.setZero(n);
  last_q_.setZero(n);
  last_effort_.setZero(n);
  last_velocity_.setZero(n);
  good_q_.setZero(n);
  // The damped stop holds the arm's weight with the nominal model (an exoskeleton must not drop
  // the wearer's arm); built here so that the stop itself allocates nothing.
  if (lim_.safe_state == model::SafetyLimits::SafeState::kDampedStop)
    gravity_model_ = std::make_unique<model::RobotModel>(cfg);
}

SafetySupervisor::~SafetySupervisor() = default;

void SafetySupervisor::reset() {
  record_ = TripRecord{};
  out_.mode = mode_;
  out_.value.setZero();
  have_last_ = false;
  last_effort_.setZero();
  last_was_effort_ = true;
  last_was_velocity_ = false;
  stop_started_ = false;
}

bool SafetySupervisor::trip(TripCause cause, int joint, double value, double limit, double t) {
  if (record_.cause == TripCause::kNone) record_ = TripRecord{cause, joint, value, limit, t};
  return true;
}

void SafetySupervisor::trip_external(TripCause cause, double value, double limit, double t) {
  trip(cause, -1, value, limit, t);
  out_.mode = mode_;
  out_.value.setZero();
  if (mode_ == Command::Mode::kJointVelocity && last_was_velocity_) {
    out_.value = last_velocity_;  // the ramp to zero starts from the last reference
    stop_started_ = true;
  }
}

void SafetySupervisor::check(const Measurements& meas, const VecJ& qd_est, const Command& cmd,
                             const VecT* interaction_force, double force_error_bound) {
  const int n = static_cast<int>(effort_limit_.size());
  const double t = meas.t;
  const bool mode_ok = cmd.mode == mode_ || (mode_ == Command::Mode::kJointVelocity &&
                                             cmd.mode == Command::Mode::kCurrent);
  if (meas.q.size() != n || qd_est.size() != n || cmd.value.size() != n || !mode_ok ||
      (meas.has_current && meas.current.size() != n) ||
      (meas.has_joint_torque && meas.joint_torque.size() != n)) {
    trip(TripCause::kBadCommand, -1, 0.0, 0.0, t);
    return;
  }
  if (!std::isfinite(t)) {
    // Reported at the last good time stamp: the stop happened after it, and "t = 0" would
    // point at the episode's start.
    trip(TripCause::kNonFiniteMeasurement, have_last_ ? kTimeStamp : kFirstTimeStamp, t, 0.0,
         have_last_ ? last_t_ : 0.0);
    return;
  }
  // Time since the last measurement: a frame that does not advance is a frozen sensor or a
  // transport with nothing new; a gap beyond the watchdog is a communication loss.
  const double dt = have_last_ ? t - last_t_ : period_;
  if (have_last_ && !(dt > 0.0)) {
    trip(TripCause::kStaleMeasurement, kTimeStamp, dt, 0.0, t);
    return;
  }
  if (!within(dt, 0.0, lim_.watchdog_s)) {
    trip(TripCause::kMeasurementGap, kTimeStamp, dt, lim_.watchdog_s, t);
    return;
  }
  if (meas.has_wrench) {
    const double f = meas.wrench.force.norm();
    if (!std::isfinite(f) || !std::isfinite(meas.wrench.torque.norm()))
      trip(TripCause::kNonFiniteMeasurement, -1, f, 0.0, t);
    else if (ft_rail_n_ > 0.0 &&
             !within(meas.wrench.force.cwiseAbs().maxCoeff(), 0.0, ft_rail_n_ * (1.0 - 1e-9)))
      trip(TripCause::kSensorSaturation, -1, meas.wrench.force.cwiseAbs().maxCoeff(), ft_rail_n_,
           t);
    else if (max_interaction_force_ > 0.0 && !within(f, 0.0, max_interaction_force_))
      trip(TripCause::kInteractionForce, -1, f, max_interaction_force_, t);
    if (tripped()) return;
  }
  // The first command after reset() starts from the measured state where the joints measure
  // their torque (an elastic arm at rest carries its gravity in the springs, its drives holding
  // it), from zero torque elsewhere.
  if (!have_last_ && meas.has_joint_torque) last_effort_ = meas.joint_torque;
  const bool effort_cmd = cmd.mode != Command::Mode::kJointVelocity;
  // A step of effort is judged against the last command of the same kind (zero after reset).
  const bool rate_applies = effort_cmd && last_was_effort_;
  const double rate_dt = dt > period_ ? dt : period_;
  // A velocity reference is judged against the last one; the first after a reset against the
  // measured velocity. The switch from a current command back to the velocity loop is not a
  // step (the drive's loop resumes from the current).
  const bool velocity_rate_applies = !effort_cmd && (last_was_velocity_ || !have_last_);
  const bool measured_effort = mode_ == Command::Mode::kJointVelocity && meas.has_current;
  for (int j = 0; j < n; ++j) {
    const double q = meas.q[j];
    if (!std::isfinite(q))
      trip(TripCause::kNonFiniteMeasurement, j, q, 0.0, t);
    else if (meas.has_current && !std::isfinite(meas.current[j]))
      trip(TripCause::kNonFiniteMeasurement, j, meas.current[j], 0.0, t);
    else if (meas.has_joint_torque && !std::isfinite(meas.joint_torque[j]))
      trip(TripCause::kNonFiniteMeasurement, j, meas.joint_torque[j], 0.0, t);
    else if (meas.has_joint_torque && torque_sensor_rail_[j] > 0.0 &&
             !within(std::abs(meas.joint_torque[j]), 0.0, torque_sensor_rail_[j]))
      trip(TripCause::kSensorSaturation, j, meas.joint_torque[j], torque_sensor_rail_[j], t);
    else if (have_last_ &&
             !within(std::abs(q - last_q_[j]), 0.0, 2.0 * lim_.max_joint_velocity[j] * dt))
      trip(TripCause::kEncoderJump, j, q - last_q_[j], 2.0 * lim_.max_joint_velocity[j] * dt, t);
    else if (!std::isfinite(qd_est[j]))
      trip(TripCause::kNonFiniteEstimate, j, qd_est[j], 0.0, t);
    else if (!std::isfinite(cmd.value[j]))
      trip(TripCause::kNonFiniteCommand, j, cmd.value[j], 0.0, t);
    else if (!within(q, lim_.joint_position_min[j], lim_.joint_position_max[j]))
      trip(TripCause::kJointPosition, j, q,
           q < lim_.joint_position_min[j] ? lim_.joint_position_min[j] : lim_.joint_position_max[j],
           t);
    else if (!within(std::abs(qd_est[j]), 0.0, lim_.max_joint_velocity[j]))
      trip(TripCause::kJointVelocity, j, qd_est[j], lim_.max_joint_velocity[j], t);
    else if (measured_effort &&
             !within(std::abs(meas.current[j] * effort_per_command_[j]), 0.0, effort_limit_[j]))
      trip(TripCause::kMeasuredEffort, j, meas.current[j] * effort_per_command_[j],
           effort_limit_[j], t);
    else if (!effort_cmd) {
      const double from = last_was_velocity_ ? last_velocity_[j] : qd_est[j];
      const double step_limit = lim_.max_velocity_command_rate[j] * rate_dt;
      if (!within(std::abs(cmd.value[j]), 0.0, lim_.max_joint_velocity[j]))
        trip(TripCause::kVelocityCommand, j, cmd.value[j], lim_.max_joint_velocity[j], t);
      else if (velocity_rate_applies && !within(std::abs(cmd.value[j] - from), 0.0, step_limit))
        trip(TripCause::kVelocityCommandRate, j, (cmd.value[j] - from) / rate_dt,
             lim_.max_velocity_command_rate[j], t);
    } else {
      const double effort = cmd.value[j] * effort_per_command_[j];
      const double step_limit = lim_.max_effort_rate[j] * rate_dt;
      if (!within(std::abs(effort), 0.0, effort_limit_[j]))
        trip(TripCause::kEffort, j, effort, effort_limit_[j], t);
      else if (rate_applies && !within(std::abs(effort - last_effort_[j]), 0.0, step_limit))
        trip(TripCause::kEffortRate, j, (effort - last_effort_[j]) / rate_dt,
             lim_.max_effort_rate[j], t);
    }
    if (tripped()) return;
  }
  // After the raw channels (so that a sensor fault is named as such, not by the estimate it
  // corrupts): the estimate plus the bound on its error stays within the limit, and then so
  // does the truth.
  if (interaction_force) {
    const double f = interaction_force->norm();
    const double level = max_interaction_force_ - force_error_bound;
    if (!std::isfinite(f) || !std::isfinite(force_error_bound) || !(force_error_bound >= 0.0))
      trip(TripCause::kNonFiniteEstimate, kForceEstimate, f, 0.0, t);
    else if (max_interaction_force_ > 0.0 && !within(f, 0.0, level))
      trip(TripCause::kInteractionForce, kForceEstimate, f, level, t);
  }
}

void SafetySupervisor::safe_command(const Measurements& meas, const VecJ& qd_est) {
  using SafeState = model::SafetyLimits::SafeState;
  const int n = static_cast<int>(out_.value.size());
  out_.mode = mode_;
  const bool sizes_ok = qd_est.size() == n && meas.q.size() == n;
  if (lim_.safe_state == SafeState::kZeroVelocity) {
    // A controlled stop: the reference ramps to zero at the rate limit, then holds zero. It
    // starts from the last reference sent, which the drive is tracking (bumpless, and sound
    // when the encoder is what failed), or from the measured velocity when there was none
    // (after a current command); within the speed limit.
    for (int j = 0; j < n; ++j) {
      double v = out_.value[j];
      if (!stop_started_) {
        v = last_was_velocity_                     ? last_velocity_[j]
            : sizes_ok && std::isfinite(qd_est[j]) ? qd_est[j]
                                                   : 0.0;
        const double vmax = lim_.max_joint_velocity[j];
        v = std::isfinite(v) ? (v > vmax ? vmax : (v < -vmax ? -vmax : v)) : 0.0;
      }
      const double step = lim_.max_velocity_command_rate[j] * period_;
      out_.value[j] = v > step ? v - step : (v < -step ? v + step : 0.0);
    }
    stop_started_ = true;
    return;
  }
  out_.value.setZero();
  if (lim_.safe_state != SafeState::kDampedStop || !sizes_ok) return;
  // Damped stop: effort g(q) - D qd_est within 95 % of the effort limit, as the controllers'
  // own saturation (control::ActuatorMap::kTripMargin), so the stop never trips anything
  // itself. The gravity at the last finite encoder reading (a frozen or NaN encoder keeps the
  // arm's weight held where it was last seen).
  if (meas.q.allFinite()) good_q_ = meas.q, have_good_q_ = true;
  const VecJ* g = nullptr;
  if (gravity_model_ && have_good_q_) {
    gravity_model_->update(good_q_, VecJ::Zero(n));
    g = &gravity_model_->gravity();
  }
  for (int j = 0; j < n; ++j) {
    const double cap = 0.95 * effort_limit_[j];
    double effort = g ? (*g)[j] : 0.0;
    if (std::isfinite(qd_est[j])) effort -= lim_.stop_damping[j] * qd_est[j];
    effort = effort > cap ? cap : (effort < -cap ? -cap : effort);
    out_.value[j] = effort / effort_per_command_[j];
  }
}

const Command& SafetySupervisor::filter(const Measurements& meas, const VecJ& qd_est,
                                        const Command& cmd, const VecT* interaction_force,
                                        double force_error_bound) {
  if (!tripped()) check(meas, qd_est, cmd, interaction_force, force_error_bound);
  if (tripped()) {
    safe_command(meas, qd_est);  // latched
    return out_;
  }
  have_last_ = true;
  last_t_ = meas.t;
  last_q_ = meas.q;
  good_q_ = meas.q;
  have_good_q_ = true;
  last_was_effort_ = cmd.mode != Command::Mode::kJointVelocity;
  last_was_velocity_ = !last_was_effort_;
  if (last_was_effort_) last_effort_ = cmd.value.cwiseProduct(effort_per_command_);
  if (last_was_velocity_) last_velocity_ = cmd.value;
  return cmd;
}

std::string TripRecord::describe(const model::DeviceConfig& cfg) const {
  std::ostringstream s;
  const bool prismatic =
      joint >= 0 && joint < cfg.dofs && cfg.joint_types[joint] == model::JointType::kPrismatic;
  const std::string jn = joint >= 0 && joint < cfg.dofs ? cfg.joint_names[joint] : "?";
  s << "safety stop at t = " << t << " s: ";
  switch (cause) {
    case TripCause::kNone:
      return "no safety stop";
    case TripCause::kNonFiniteMeasurement:
      if (joint == kTimeStamp)
        s << "the next frame's measurement time stamp is not finite (" << value
          << "; t is the last good one)";
      else if (joint == kFirstTimeStamp)
        s << "non-finite measurement time stamp (" << value << ") in the episode's first frame";
      else if (joint < 0)
        s << "non-finite force/torque sensor reading";
      else
        s << "non-finite measurement on joint " << jn;
      break;
    case TripCause::kVelocityCommand:
      s << "commanded velocity " << value << (prismatic ? " m/s" : " rad/s") << " on joint " << jn
        << " exceeds safety.max_joint_velocity = " << limit;
      break;
    case TripCause::kInteractionForce:
      if (joint == kForceEstimate)
        s << "interaction force estimate " << value
          << " N exceeds safety.max_interaction_force_n less the estimate's error bound = " << limit
          << " N";
      else
        s << "interaction force " << value
          << " N exceeds safety.max_interaction_force_n = " << limit;
      break;
    case TripCause::kNonFiniteEstimate:
      if (joint < 0)
        s << "non-finite interaction force estimate";
      else
        s << "non-finite velocity estimate on joint " << jn;
      break;
    case TripCause::kEmergencyStop:
      s << "emergency stop pressed by the operator";
      break;
    case TripCause::kTransportFault:
      s << std::setprecision(20) << "transport fault: frame sequence number " << value << " where "
        << limit << " was expected, outside the transport's window (docs/RUNTIME.md)"
        << std::setprecision(6);
      break;
    case TripCause::kDeadlineMiss:
      s << value << " consecutive missed control deadlines (safety.max_deadline_misses = " << limit
        << ")";
      break;
    case TripCause::kWatchdog:
      s << "no command for " << value * 1e3 << " ms (safety.watchdog_s = " << limit * 1e3 << " ms)";
      break;
    case TripCause::kStaleMeasurement:
      s << "the measurement stopped advancing (time stamp not newer than the last)";
      break;
    case TripCause::kMeasurementGap:
      s << "no measurement for " << value * 1e3 << " ms (safety.watchdog_s = " << limit * 1e3
        << " ms)";
      break;
    case TripCause::kEncoderJump:
      s << "encoder jump of " << value << (prismatic ? " m" : " rad") << " on joint " << jn
        << " in one tick, beyond any motion within safety.max_joint_velocity (" << limit << ")";
      break;
    case TripCause::kSensorSaturation:
      if (joint < 0)
        s << "F/T sensor saturated: " << value << " N at its full scale " << limit << " N";
      else
        s << "joint torque sensor of joint " << jn << " saturated: " << value
          << " N m at its ADC rail " << limit << " N m";
      break;
    case TripCause::kEffortRate:
      s << "commanded " << (prismatic ? "force" : "torque") << " on joint " << jn << " changes at "
        << value << (prismatic ? " N/s" : " N m/s")
        << ", beyond safety.max_effort_rate = " << limit;
      break;
    case TripCause::kNonFiniteCommand:
      s << "non-finite command on joint " << jn;
      break;
    case TripCause::kVelocityCommandRate:
      s << "commanded velocity on joint " << jn << " changes at " << value
        << (prismatic ? " m/s^2" : " rad/s^2")
        << ", beyond safety.max_velocity_command_rate = " << limit;
      break;
    case TripCause::kMeasuredEffort:
      s << "measured " << (prismatic ? "force " : "torque ") << value
        << (prismatic ? " N on joint " : " N m on joint ") << jn << " (drive current) exceeds "
        << (prismatic ? "safety.max_force_n = " : "safety.max_torque_nm = ") << limit;
      break;
    case TripCause::kBadCommand:
      s << "command of the wrong size or mode, or a measurement of the wrong size";
      break;
    case TripCause::kJointPosition:
      s << "joint " << jn << " position " << value << (prismatic ? " m" : " rad")
        << " outside the workspace limit " << limit;
      break;
    case TripCause::kJointVelocity:
      s << "joint " << jn << " velocity " << value << (prismatic ? " m/s" : " rad/s")
        << " exceeds safety.max_joint_velocity = " << limit;
      break;
    case TripCause::kEffort:
      s << "commanded " << (prismatic ? "force " : "torque ") << value
        << (prismatic ? " N on joint " : " N m on joint ") << jn << " exceeds "
        << (prismatic ? "safety.max_force_n = " : "safety.max_torque_nm = ") << limit;
      break;
  }
  return s.str();
}

}  // namespace rehab::runtime
