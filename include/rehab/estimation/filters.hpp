// Small discrete-time filters used by estimators: a first-order low-pass (exact discretization of
// 1/(tau s + 1)) and a filtered backward-difference differentiator (velocity from quantized
// encoder positions). Fixed sizes at reset(); real-time safe.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::estimation {

/// y+ = y + a (u - y), a = 1 - exp(-2 pi fc T).
class LowPass {
 public:
  void reset(int n, double cutoff_hz, double period_s);
  const VecJ& update(const VecJ& u);
  /// Sets the state (e.g. to the first sample) so the output starts without a transient.
  void set_state(const VecJ& y) { y_ = y; }
  const VecJ& value() const { return y_; }
  double gain() const { return a_; }

 private:
  double a_ = 1.0;
  VecJ y_;
};

/// Filtered derivative: backward difference (u_k - u_{k-1}) / T through a first-order low-pass at
/// `cutoff_hz` (velocity from encoder positions; acceleration from a velocity estimate). The first
/// call returns zero.
class FilteredDifferentiator {
 public:
  void reset(int n, double cutoff_hz, double period_s);
  const VecJ& update(const VecJ& q);
  const VecJ& value() const { return lp_.value(); }

 private:
  LowPass lp_;
  VecJ q_prev_, raw_;
  double period_ = 1.0;
  bool primed_ = false;
};

/// Velocity from positions.
using VelocityEstimator = FilteredDifferentiator;

}  // namespace rehab::estimation
