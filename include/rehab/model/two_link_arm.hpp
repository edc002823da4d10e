// TwoLinkArm: the rigid-body model of a person's upper arm and forearm + hand that a
// controller assumes (gravity and inverse dynamics of the segments it compensates). It is a model,
// not the person: the simulated wearer (human/wearer.hpp) builds one from the population table
// and draws its own individual, which controllers never see.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::model {

/// Closed-form rigid-body dynamics of two segments on a planar 2R chain in the vertical
/// (sagittal) plane. Angles as in devices/tti-exo/model.xml: q1 from the downward vertical,
/// q2 relative to the upper segment, both positive in flexion. With s1 = sin q1,
/// s12 = sin(q1 + q2), h = m2 L1 c2 sin q2:
///   M11 = I1 + m1 c1^2 + I2 + m2 (L1^2 + c2^2 + 2 L1 c2 cos q2)
///   M12 = I2 + m2 (c2^2 + L1 c2 cos q2),  M22 = I2 + m2 c2^2
///   C qd = [-h (2 qd1 qd2 + qd2^2), h qd1^2]
///   G = g [(m1 c1 + m2 L1) s1 + m2 c2 s12, m2 c2 s12]
struct TwoLinkArm {
  double m1 = 0, c1 = 0,
         I1 = 0;  ///< upper segment: mass [kg], CoM from shoulder [m], I about CoM [kg m^2]
  double m2 = 0, c2 = 0, I2 = 0;  ///< lower segment: CoM from elbow
  double L1 = 0;                  ///< shoulder-elbow [m]

  /// Adds a point mass on the lower segment at distance r from the elbow (exact combination).
  void add_point_mass_lower(double mass_kg, double r);
  /// Inertia, Coriolis/centrifugal and gravity torques (each 2 x 1) [N m]. Real-time safe.
  void terms(const VecJ& q, const VecJ& qd, const VecJ& qdd, VecJ& inertia, VecJ& coriolis,
             VecJ& gravity) const;
  /// M(q) qdd + C(q, qd) qd + G(q) [N m].
  VecJ inverse_dynamics(const VecJ& q, const VecJ& qd, const VecJ& qdd) const;
  VecJ gravity(const VecJ& q) const;
};

}  // namespace rehab::model
