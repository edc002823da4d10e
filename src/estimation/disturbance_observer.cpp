#include "rehab/estimation/disturbance_observer.hpp"

#include <cmath>

namespace rehab::estimation {

void DisturbanceObserver::reset(const VecJ& jm, double cutoff_hz, double period_s,
                                double noise_filter_hz) {
  jm_ = jm;
  T_ = period_s;
  a_ = 1.0 - std::exp(-2.0 * kPi * cutoff_hz * period_s);
  b_ = noise_filter_hz > 0.0 ? 1.0 - std::exp(-2.0 * kPi * noise_filter_hz * period_s) : 1.0;
  const int n = static_cast<int>(jm.size());
  q1_.setZero(n);
  q2_.setZero(n);
  u2_.setZero(n);
  est_.setZero(n);
  raw_.setZero(n);
  pre_.setZero(n);
  primed_ = 0;
}

const VecJ& DisturbanceObserver::update(const VecJ& q, const VecJ& u_prev) {
  if (primed_ >= 2) {
    // Ugurlu eq. (7)-(8), discretized as in the header.
    raw_ = jm_.cwiseProduct(q - 2.0 * q1_ + q2_) / (T_ * T_) - 0.5 * (u_prev + u2_);
    pre_ += b_ * (raw_ - pre_);  // b = 1: no second pole
    est_ += a_ * (pre_ - est_);
  } else {
    ++primed_;
  }
  q2_ = q1_;
  q1_ = q;
  u2_ = u_prev;
  return est_;
}

}  // namespace rehab::estimation
