// Ramp friction identification of a torque-controlled joint (Ugurlu 2015 sec. III-D, eq. (9)-(12),
// Fig. 5): each joint is driven alone at a series of constant speeds in both directions; at
// steady speed the commanded torque minus the model's gravity is the joint friction plus the
// model's gravity error. Per joint and direction the fit is
//   r = sgn(v) [F_c + (F_s - F_c) exp(-(v/v_s)^2)] + F_v v + kappa G_model(q)
// (Stribeck part only where the low-speed data need it; kappa = plant/model gravity - 1, one
// scale because the model's mass distribution is right up to a common factor), solved with
// Ceres. The reported stiction of eq. (9)-(10) is the line's intercept F_c and the viscous
// coefficient F_v. IdentifiedFriction is what the TTI-Exo controllers are given, with the sign
// logic of eq. (11)-(12). Used by control/joint_control and experiments/ugurlu/exo.
#pragma once

#include <vector>

#include "rehab/core/types.hpp"

namespace rehab::identification {

/// Identified friction per joint and direction (magnitudes) and the gravity scale error.
struct IdentifiedFriction {
  VecJ stiction_pos, viscous_pos;                 ///< [N m], [N m s/rad] for v > 0
  VecJ stiction_neg, viscous_neg;                 ///< magnitudes for v < 0
  VecJ stribeck_excess_pos, stribeck_excess_neg;  ///< F_s - F_c [N m] (fit only, not compensated)
  VecJ stribeck_velocity_pos, stribeck_velocity_neg;  ///< [rad/s]
  VecJ gravity_error;  ///< kappa: true gravity = (1 + kappa) x the model's [-]

  /// Zero friction, zero gravity error for n joints.
  static IdentifiedFriction zero(int n);
  /// Eq. (9)-(12): mu1 = lambda (1 + sgn v)/2, mu2 = lambda (1 - sgn v)/2, lambda = |sgn v|.
  /// Zero velocity: the velocity comes from quantized, filtered encoders, so |v| <= deadband
  /// counts as v = 0 (lambda = 0, no compensation); lambda ramps linearly to 1 over
  /// (deadband, 2 deadband] so that the compensation does not chatter at reversals.
  double torque(int j, double v, double deadband) const;
  /// The fitted steady sliding friction including the Stribeck part (for plots) [N m].
  double fitted(int j, double v) const;
};

/// One steady-speed sample of the swept joint.
struct RampSample {
  double v = 0;         ///< measured (filtered) velocity [rad/s]
  double residual = 0;  ///< commanded torque minus the model's gravity [N m]
  double g_model = 0;   ///< the model's gravity torque on this joint at q [N m]
};

struct JointFit {
  double stiction_pos = 0, viscous_pos = 0, stiction_neg = 0, viscous_neg = 0;
  double excess_pos = 0, excess_neg = 0, vs_pos = 0.05, vs_neg = 0.05;
  double gravity_error = 0;
  double rms_residual = 0;  ///< [N m] of the fit
};

/// Nonlinear least-squares fit (Ceres) of one joint's samples. Throws RunFailure when the data
/// do not cover both directions.
JointFit fit_ramp_friction(const std::vector<RampSample>& samples);

/// Assembles IdentifiedFriction from per-joint fits.
IdentifiedFriction to_identified(const std::vector<JointFit>& fits);

}  // namespace rehab::identification
