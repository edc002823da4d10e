// Friction compensation from a friction model the controller was given (datasheet or calibration):
// f = Fc ssign(v) + Fv v, Zollo 2011 eq. (2), (18). The velocity it uses is the reference velocity
// while the reference moves (a 10 ms encoder difference is late and has no sign at rest, where
// Coulomb friction matters most) and the estimated velocity otherwise (a person moving the handle).
// On the reference velocity ssign is a linear ramp over +-band. On the estimated velocity it is
// zero inside a dead band and ramps to full over the next dead band: a stationary axis whose
// velocity estimate is encoder noise gets no Coulomb push, which would otherwise set up a limit
// cycle (the compensation itself breaks the axis loose, which flips the sign, and so on).
#pragma once

#include "rehab/core/params.hpp"
#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"

namespace rehab::control {

/// Online adaptation of the compensated levels (ours, beyond both papers): a gradient law on the
/// force the tracking loop spends correcting the error, f_pd = K_D e' + K_P e (mapped to the
/// joints), while the reference moves (|v_ref| above the sign band, so the direction is known):
///   dFc(dir)/dt = gamma_c f_pd sgn(v),   dFv(dir)/dt = gamma_v f_pd v,
/// each rate limited and each level kept within [min_factor, max_factor] x its calibrated value
/// (projection). With f_pd = K_D s, s = e' + (K_P/K_D) e, this is the Slotine-Li adaptive law for
/// a friction error linear in (sgn v, v): V = 1/2 s' M s + 1/2 dtheta' (Gamma K_D)^-1 dtheta
/// has dV/dt = -s' K_D s <= 0, the projection keeps the levels bounded (docs/FRICTION.md).
struct FrictionAdaptation {
  bool enabled = false;
  double coulomb_per_s = 0.0;   ///< gamma_c [1/s]: a steady f_pd moves Fc at f_pd x gamma_c
  double viscous_per_m2 = 0.0;  ///< gamma_v [1/m^2] or [1/rad^2]
  double coulomb_slew = 0.0;    ///< |dFc/dt| at most [N/s] or [N m/s]
  double viscous_slew = 0.0;    ///< |dFv/dt| at most [N s/m /s] or [N m s/rad /s]
  double min_factor = 0.5;      ///< levels stay within [min, max] x the calibration's
  double max_factor = 2.0;
  /// Reads controller.friction_adaptation and controller.friction_adaptation_gains.*.
  static FrictionAdaptation from_params(const core::ParamTree& p);
};

/// Which velocity gives the compensation its sign and its viscous term.
enum class FrictionVelocity {
  kReference,  ///< the reference velocity while it moves, else the estimate (feed-forward)
  kMeasured,   ///< the velocity estimate always, as Zollo eq. (18) writes f_s(q, q')
};

class FrictionCompensation {
 public:
  FrictionCompensation(const model::FrictionModel& f, double sign_band, double deadband,
                       const FrictionAdaptation& adaptation = {},
                       FrictionVelocity velocity = FrictionVelocity::kReference)
      : f0_(f), f_(f), band_(sign_band), dead_(deadband), ad_(adaptation), vel_(velocity) {}
  /// Effort to add [N] / [N m]. qd_ref: reference joint velocity, qd_est: estimated velocity.
  const VecJ& compute(const VecJ& qd_ref, const VecJ& qd_est);
  /// One step of the adaptation after compute(): `pd_effort` is the joint effort of the tracking
  /// loop's correction (K_D e' + K_P e through J^T) [N] / [N m], `dt` the control period [s].
  /// Does nothing unless the adaptation is enabled. Real-time safe.
  void adapt(const VecJ& pd_effort, double dt);
  /// Back to the calibrated levels.
  void reset() { f_ = f0_; }
  /// The levels in use (the calibrated ones unless adapted).
  const model::FrictionModel& model() const { return f_; }
  const FrictionAdaptation& adaptation() const { return ad_; }

 private:
  model::FrictionModel f0_, f_;
  double band_;
  double dead_;
  FrictionAdaptation ad_;
  FrictionVelocity vel_;
  VecJ out_, sign_, v_;  ///< of the last compute(): effort, ssign and velocity used
};

}  // namespace rehab::control
