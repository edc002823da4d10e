// Friction compensation from a friction model the controller was given (datasheet or calibration):
// f = Fc ssign(v) + Fv v, Zollo 2011 eq. (2), (18). The velocity it uses is the reference velocity
// while the reference moves (a 10 ms encoder difference is late and has no sign at rest, where
// Coulomb friction matters most) and the estimated velocity otherwise (a person moving the handle).
// On the reference velocity ssign is a linear ramp over +-band. On the estimated velocity it is
// zero inside a dead band and ramps to full over the next dead band: a stationary axis whose
// velocity estimate is encoder noise gets no Coulomb push, which would otherwise set up a limit
// cycle (the compensation itself breaks the axis loose, which flips the sign, and so on).
#pragma once

#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"

namespace rehab::control {

class FrictionCompensation {
 public:
  FrictionCompensation(const model::FrictionModel& f, double sign_band, double deadband)
      : f_(f), band_(sign_band), dead_(deadband) {}
  /// Effort to add [N] / [N m]. qd_ref: reference joint velocity, qd_est: estimated velocity.
  const VecJ& compute(const VecJ& qd_ref, const VecJ& qd_est);
  const model::FrictionModel& model() const { return f_; }

 private:
  model::FrictionModel f_;
  double band_;
  double dead_;
  VecJ out_;
};

}  // namespace rehab::control
