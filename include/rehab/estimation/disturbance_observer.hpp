// Disturbance observer (DOB) per joint (Ohnishi; Ugurlu 2015 sec. III-C, eq. (6)-(8), Fig. 4).
// After full dynamics and friction compensation each joint is the nominal plant J_m q'' = T_u + T_d
// (eq. 5); the DOB inverts it and low-passes the result:
//   T^_d = f/(s + f) (J_m s^2 q - T_u)                                          (7), (8)
// i.e. eq. (6): T^_d = f J_m s q - f/(s + f) (T_u + f J_m s q). Discretization (period T, input
// held between ticks): the second difference of the encoder positions is the mean acceleration
// over the last two periods, during which the inputs u_{k-2} and u_{k-1} were held, so
//   d_k = J_m (q_k - 2 q_{k-1} + q_{k-2}) / T^2 - (u_{k-1} + u_{k-2}) / 2
// is exact for a pure inertia with a constant disturbance; T^_d is d through the exact
// discretization of f/(s + f). Optionally (noise_filter_hz > 0, our addition to eq. 6 for the
// estimator) d first passes a second first-order low-pass far above f: the encoder's
// quantization noise through J_m s^2 f/(s + f) grows with frequency up to Nyquist, and a pole at
// F >> f removes most of it while adding only a lag of about 1/F. Used by the TTI-Exo controllers
// (feedback in position control, estimate of the wearer's torque in force control, eq. 14).
// Real-time safe after reset().
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::estimation {

class DisturbanceObserver {
 public:
  /// jm: nominal inertia per joint [kg m^2]; cutoff_hz: the filter f / (2 pi); period_s: T.
  /// noise_filter_hz: the optional second pole F (0: none, the plain eq. 6-7 observer).
  void reset(const VecJ& jm, double cutoff_hz, double period_s, double noise_filter_hz = 0.0);
  /// q: encoder positions of this tick; u_prev: the plant input T_u held since the last tick
  /// (the value passed to the plant at the previous tick). Returns T^_d [N m].
  const VecJ& update(const VecJ& q, const VecJ& u_prev);
  const VecJ& estimate() const { return est_; }
  double filter_gain() const { return a_; }

 private:
  VecJ jm_, q1_, q2_, u2_, est_, raw_, pre_;
  double a_ = 1.0, T_ = 1e-3, b_ = 1.0;
  int primed_ = 0;
};

}  // namespace rehab::estimation
