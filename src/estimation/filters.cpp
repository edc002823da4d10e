#include "rehab/estimation/filters.hpp"

#include <cmath>

namespace rehab::estimation {

void LowPass::reset(int n, double cutoff_hz, double period_s) {
  a_ = 1.0 - std::exp(-2.0 * kPi * cutoff_hz * period_s);
  y_.setZero(n);
}

const VecJ& LowPass::update(const VecJ& u) {
  y_ += a_ * (u - y_);
  return y_;
}

void FilteredDifferentiator::reset(int n, double cutoff_hz, double period_s) {
  lp_.reset(n, cutoff_hz, period_s);
  q_prev_.setZero(n);
  raw_.setZero(n);
  period_ = period_s;
  primed_ = false;
}

const VecJ& FilteredDifferentiator::update(const VecJ& q) {
  if (primed_) {
    raw_ = (q - q_prev_) / period_;
    lp_.update(raw_);
  }
  q_prev_ = q;
  primed_ = true;
  return lp_.value();
}

}  // namespace rehab::estimation
