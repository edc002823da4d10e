#include "rehab/estimation/force_from_current.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace rehab::estimation {

CurrentForceEstimator::CurrentForceEstimator(model::RobotModel& model, const CurrentForceModel& m,
                                             double period_s, double velocity_filter_hz)
    : model_(model), p_(m), period_(period_s), velocity_filter_hz_(velocity_filter_hz) {
  const auto& cfg = model.config();
  effort_per_amp_ = cfg.torque_constant.cwiseProduct(cfg.transmission_ratio);
  reset();
}

void CurrentForceEstimator::reset() {
  const int n = model_.dofs();
  ic_.reset(n, p_.current_filter_hz, period_);
  current_match_.reset(n, velocity_filter_hz_, period_);
  current_prev_.setZero(n);
  qd_prev_.setZero(n);
  raw_acc_.setZero(n);
  raw_ic_.setZero(n);
  tau_dyn_.setZero(n);
  tau_h_.setZero(n);
  hold_.setZero(n);
  for (bool& h : held_) h = false;
  for (int& c : moving_ticks_) c = 0;
  for (int& c : over_ticks_) c = 0;
  // Three time constants of the current filter: its output has forgotten the rest by then.
  settle_ticks_ =
      std::max(1, static_cast<int>(std::ceil(3.0 / (2.0 * kPi * p_.current_filter_hz * period_))));
  primed_ = false;
  h_.setZero(model_.task_dims());
}

const VecT& CurrentForceEstimator::update(const VecJ& q, const VecJ& qd, const VecJ& current) {
  const int n = model_.dofs();
  // Acceleration from the velocity estimate (backward difference); it is low-passed with the
  // current below, as part of I_c (filtering it here as well would put it a filter lag behind).
  if (primed_) raw_acc_ = (qd - qd_prev_) / period_;
  qd_prev_ = qd;
  model_.update(q, qd);
  // The current the model attributes to the joints' own motion: M qdd + c + g + F_v qd.
  tau_dyn_.noalias() = model_.mass_matrix() * raw_acc_;
  tau_dyn_ += model_.bias();
  tau_dyn_ += p_.viscous.cwiseProduct(qd);
  // Delay matching: qdd_est is (v_k - v_{k-1}) / T of v = LP((q_k - q_{k-1}) / T), one tick plus
  // the velocity filter behind; so is the current used with it.
  if (!primed_) {
    current_prev_ = current;
    current_match_.set_state(current);
  }
  const VecJ& current_matched = current_match_.update(current_prev_);
  current_prev_ = current;
  raw_ic_ = current_matched;
  if (p_.dynamics_correction) raw_ic_ -= tau_dyn_.cwiseQuotient(effort_per_amp_);
  if (!primed_) ic_.set_state(raw_ic_);  // start without a filter transient
  primed_ = true;
  const VecJ& ic = ic_.update(raw_ic_);

  for (int j = 0; j < n; ++j) {
    const double v = qd[j], i = ic[j];
    int& c = moving_ticks_[j];
    if (v > p_.motion_band)
      c = c > 0 ? c + 1 : 1;
    else if (v < -p_.motion_band)
      c = c < 0 ? c - 1 : -1;
    else
      c = 0;
    if (std::abs(c) >= settle_ticks_) {
      const bool pos = v > 0.0;
      const double lo = pos ? p_.free_lo_pos[j] : p_.free_lo_neg[j];
      const double hi = pos ? p_.free_hi_pos[j] : p_.free_hi_neg[j];
      if (i >= lo && i <= hi) {
        tau_h_[j] = 0.0;  // what moving alone needs: free motion
        held_[j] = false;
      } else {
        // Eq. (22) of the motion direction.
        tau_h_[j] = pos ? p_.slope_pos[j] * i + p_.intercept_pos[j]
                        : p_.slope_neg[j] * i + p_.intercept_neg[j];
        held_[j] = true;
      }
      hold_[j] = tau_h_[j];
    } else if (held_[j] || c != 0) {
      // Sec. 6.2: maintained while the load holds the handle in place, and through motion onset
      // (the filtered current still shows the rest).
      tau_h_[j] = hold_[j];
    } else if (std::abs(i) > p_.threshold_a[j] && ++over_ticks_[j] >= settle_ticks_) {
      // Only a sustained excess: when the handle stops, static friction takes up its
      // deceleration within a tick, and the acceleration estimate shows that impulse as a
      // one- or two-tick excursion of I_c, not a load.
      tau_h_[j] = 0.5 * (p_.slope_pos[j] + p_.slope_neg[j]) * i +
                  0.5 * (p_.intercept_pos[j] + p_.intercept_neg[j]);
      hold_[j] = tau_h_[j];  // followed, not latched: only a sliding estimate is maintained
    } else {
      tau_h_[j] = 0.0;
      hold_[j] = 0.0;
    }
    if (c != 0 || held_[j] || std::abs(i) <= p_.threshold_a[j]) over_ticks_[j] = 0;
    if (!std::isfinite(tau_h_[j])) {  // a NaN current must not reach h
      tau_h_[j] = 0.0;
      hold_[j] = 0.0;
      held_[j] = false;
    }
  }
  // Task force from joint effort: J^T h = tau_h, h = (J J^T)^-1 J tau_h.
  const MatTJ& J = model_.jacobian();
  const MatT JJt = J * J.transpose();
  h_ = JJt.partialPivLu().solve(J * tau_h_);
  return h_;
}

const VecT& CurrentForceSource::force(const control::RobotState& s) {
  if (s.meas == nullptr || !s.meas->has_current) return est_.force();
  return est_.update(s.q, s.qd, s.meas->current);
}

}  // namespace rehab::estimation
