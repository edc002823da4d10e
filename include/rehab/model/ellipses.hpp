// Inertia and acceleration ellipses of a device at a configuration (Zollo 2011, sec. 3; after
// Asada's generalized inertia ellipsoid). Works for any device with a task Jacobian: for the
// planar 2-DoF devices J is 2 x 2. Analysis code, not real-time.
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::model {

struct EllipseAnalysis {
  MatT lambda;                   ///< Lambda = (J M^-1 J^T)^-1 [kg], Zollo eq. (4)
  double inertia_norm = 0;       ///< ||Lambda||_2 [kg]
  double inertia_condition = 0;  ///< k(Lambda)
  VecT inertia_axis_length;      ///< 1/sqrt(eig(Lambda)) [kg^-1/2] (GIE principal axes)
  MatT inertia_axis_dir;         ///< eigenvectors of Lambda (columns)
  MatJT Ev;                      ///< E_v = N J^T Lambda [s^2], N = diag(1/effort_bound), eq. (7)
  double accel_norm = 0;         ///< ||E_v||_2 [s^2]
  double accel_condition = 0;    ///< k(E_v)
  VecT accel_axis_length;        ///< semi-axes of {a : ||E_v a|| = 1} [m/s^2]
  MatT accel_axis_dir;           ///< their directions (columns)
  /// Largest acceleration reachable in any direction with |effort_i| <= bound_i (the corner of
  /// the effort box; Zollo's "maximum acceleration") [m/s^2].
  double max_accel = 0;
  /// Acceleration reachable in every direction (ellipse inscribed in the effort box) [m/s^2].
  double isotropic_accel = 0;
};

/// J (m x n) task Jacobian, M (n x n) joint inertia, effort_bound (n) joint effort bounds
/// ([N] for prismatic, [N m] for revolute joints), eq. (6).
EllipseAnalysis analyze_ellipses(const MatTJ& J, const MatJ& M, const VecJ& effort_bound);

}  // namespace rehab::model
