// Joint friction of the simulated plant: a LuGre model per joint (Canudas de Wit et al. 1995),
// with direction-dependent Coulomb, Stribeck and viscous levels. LuGre is chosen over a smooth
// tanh(v) law because it sticks: below breakaway the joint deflects elastically by F/sigma0 (a
// fraction of a millimetre) and does not creep, so a current ramp finds a true breakaway current,
// and stick-slip at motion reversals is real. Plant side only; controllers never see it.
#pragma once

#include "rehab/core/types.hpp"
#include "rehab/sim/plant_truth.hpp"

namespace rehab::sim {

class LuGreFriction {
 public:
  explicit LuGreFriction(const FrictionTruth& p) : p_(p) {
    z_.setZero(p.coulomb.size());
    coulomb_factor_.setOnes(p.coulomb.size());
    viscous_factor_.setOnes(p.coulomb.size());
  }

  /// Scales the Coulomb (and breakaway) and viscous levels of every joint from the next step on:
  /// the plant's position ripple and warm-up drift (sim/plant_truth.hpp). Real-time safe.
  void set_level_factors(const VecJ& coulomb_factor, const VecJ& viscous_factor) {
    coulomb_factor_ = coulomb_factor;
    viscous_factor_ = viscous_factor;
  }

  /// Advances the bristle state by dt at joint velocities v and returns the friction effort
  /// (opposing motion) on each joint [N] or [N m]. Real-time safe.
  ///   g(v)  = Fc + (Fs - Fc) exp(-(v/vs)^2)            (Stribeck curve, direction-dependent)
  ///   dz/dt = v - sigma0 |v| z / g(v)
  ///   F     = sigma0 z + sigma1 dz/dt + sigma2 v
  /// z is integrated implicitly: z+ = (z + v dt) / (1 + sigma0 |v| dt / g), stable for any dt.
  const VecJ& step(const VecJ& v, double dt);

  /// Steady sliding friction at constant velocity v (> 0 or < 0) of joint j: g(v) sign(v) + Fv v.
  double steady_state(int j, double v) const;

  /// Direction-resolved levels of joint j (sign > 0: positive motion), with the level factors.
  double coulomb(int j, double sign) const;
  double viscous(int j, double sign) const;
  double breakaway(int j, double sign) const { return coulomb(j, sign) * p_.stribeck_ratio[j]; }

  void reset() { z_.setZero(); }
  const VecJ& effort() const { return f_; }
  const FrictionTruth& params() const { return p_; }

 private:
  double stribeck(int j, double v) const;
  FrictionTruth p_;
  VecJ z_;
  VecJ f_;
  VecJ coulomb_factor_, viscous_factor_;
};

}  // namespace rehab::sim
