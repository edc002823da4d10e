#include "rehab/runtime/safety.hpp"

#include <cmath>
#include <sstream>

namespace rehab::runtime {
namespace {

// True only for a finite value within [lo, hi]; NaN fails every comparison and so fails here.
bool within(double v, double lo, double hi) {
  return v >= lo && v <= hi;
}

// TripRecord::joint for a cause that is no joint's: the F/T sensor (-1), the time stamp.
constexpr int kTimeStamp = -2;

}  // namespace

SafetySupervisor::SafetySupervisor(const model::DeviceConfig& cfg) : lim_(cfg.safety) {
  const int n = cfg.dofs;
  mode_ = cfg.native_command_mode();
  // Effort per unit of command: a current (current and velocity drives) or a joint effort.
  effort_per_command_ = mode_ != Command::Mode::kJointTorque
                            ? VecJ(cfg.torque_constant.cwiseProduct(cfg.transmission_ratio))
                            : VecJ(VecJ::Ones(n));
  max_interaction_force_ = cfg.safety.max_interaction_force_n;
  effort_limit_ = cfg.effort_trip_level();
  out_.mode = mode_;
  out_.value.setZero(n);
}

void SafetySupervisor::reset() {
  record_ = TripRecord{};
  out_.value.setZero();
}

bool SafetySupervisor::trip(TripCause cause, int joint, double value, double limit, double t) {
  if (record_.cause == TripCause::kNone) record_ = TripRecord{cause, joint, value, limit, t};
  return true;
}

const Command& SafetySupervisor::filter(const Measurements& meas, const VecJ& qd_est,
                                        const Command& cmd) {
  if (!tripped()) {
    const int n = static_cast<int>(effort_limit_.size());
    const double t = meas.t;
    const bool mode_ok = cmd.mode == mode_ || (mode_ == Command::Mode::kJointVelocity &&
                                               cmd.mode == Command::Mode::kCurrent);
    if (meas.q.size() != n || qd_est.size() != n || cmd.value.size() != n || !mode_ok ||
        (meas.has_current && meas.current.size() != n) ||
        (meas.has_joint_torque && meas.joint_torque.size() != n))
      trip(TripCause::kBadCommand, -1, 0.0, 0.0, t);
    if (!std::isfinite(t) && !tripped())
      trip(TripCause::kNonFiniteMeasurement, kTimeStamp, t, 0.0, 0.0);
    if (meas.has_wrench && !tripped()) {
      const double f = meas.wrench.force.norm();
      if (!std::isfinite(f) || !std::isfinite(meas.wrench.torque.norm()))
        trip(TripCause::kNonFiniteMeasurement, -1, f, 0.0, t);
      else if (max_interaction_force_ > 0.0 && !within(f, 0.0, max_interaction_force_))
        trip(TripCause::kInteractionForce, -1, f, max_interaction_force_, t);
    }
    for (int j = 0; j < n && !tripped(); ++j) {
      const double q = meas.q[j];
      if (!std::isfinite(q))
        trip(TripCause::kNonFiniteMeasurement, j, q, 0.0, t);
      else if (meas.has_current && !std::isfinite(meas.current[j]))
        trip(TripCause::kNonFiniteMeasurement, j, meas.current[j], 0.0, t);
      else if (meas.has_joint_torque && !std::isfinite(meas.joint_torque[j]))
        trip(TripCause::kNonFiniteMeasurement, j, meas.joint_torque[j], 0.0, t);
      else if (!std::isfinite(qd_est[j]))
        trip(TripCause::kNonFiniteEstimate, j, qd_est[j], 0.0, t);
      else if (!std::isfinite(cmd.value[j]))
        trip(TripCause::kNonFiniteCommand, j, cmd.value[j], 0.0, t);
      else if (!within(q, lim_.joint_position_min[j], lim_.joint_position_max[j]))
        trip(TripCause::kJointPosition, j, q,
             q < lim_.joint_position_min[j] ? lim_.joint_position_min[j]
                                            : lim_.joint_position_max[j],
             t);
      else if (!within(std::abs(qd_est[j]), 0.0, lim_.max_joint_velocity[j]))
        trip(TripCause::kJointVelocity, j, qd_est[j], lim_.max_joint_velocity[j], t);
      else if (cmd.mode == Command::Mode::kJointVelocity) {
        if (!within(std::abs(cmd.value[j]), 0.0, lim_.max_joint_velocity[j]))
          trip(TripCause::kVelocityCommand, j, cmd.value[j], lim_.max_joint_velocity[j], t);
      } else {
        const double effort = cmd.value[j] * effort_per_command_[j];
        if (!within(std::abs(effort), 0.0, effort_limit_[j]))
          trip(TripCause::kEffort, j, effort, effort_limit_[j], t);
      }
    }
  }
  if (tripped()) {
    out_.value.setZero();  // latched: torque off (a velocity drive: zero velocity, held)
    return out_;
  }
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
        s << "non-finite measurement time stamp";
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
      s << "interaction force " << value << " N exceeds safety.max_interaction_force_n = " << limit;
      break;
    case TripCause::kNonFiniteEstimate:
      s << "non-finite velocity estimate on joint " << jn;
      break;
    case TripCause::kNonFiniteCommand:
      s << "non-finite command on joint " << jn;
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
