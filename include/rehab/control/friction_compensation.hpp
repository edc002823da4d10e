// Friction compensation from a friction model the controller was given (datasheet or calibration):
// f = Fc ssign(v) + Fv v, Zollo 2011 eq. (2), (18). The velocity it uses is the reference velocity
// while the reference moves (a 10 ms encoder difference is late and has no sign at rest, where
// Coulomb friction matters most) and the estimated velocity otherwise (a person moving the handle).
// ssign is a linear ramp over +-band, so that noise around zero does not chatter the motor.
#pragma once

#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"

namespace rehab::control {

class FrictionCompensation {
 public:
  FrictionCompensation(const model::FrictionModel& f, double sign_band) : f_(f), band_(sign_band) {}
  /// Effort to add [N] / [N m]. qd_ref: reference joint velocity, qd_est: estimated velocity.
  const VecJ& compute(const VecJ& qd_ref, const VecJ& qd_est);
  const model::FrictionModel& model() const { return f_; }

 private:
  model::FrictionModel f_;
  double band_;
  VecJ out_;
};

}  // namespace rehab::control
