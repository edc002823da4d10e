// Linear least squares tau = Y pi for parameter identification (Zollo 2011 eq. 12-15). Solved with
// a column-pivoting Householder QR of Y (never the normal equations Y^T Y, whose condition number
// is the square of Y's), with the rank, the residuals and the standard errors of the parameters.
// Analysis code, not real-time. Used by the friction identification in
// experiments/zollo/calibration.
#pragma once

#include <Eigen/Dense>

namespace rehab::identification {

struct LeastSquaresResult {
  Eigen::VectorXd params;     ///< pi (p x 1)
  Eigen::VectorXd residuals;  ///< tau - Y pi (m x 1)
  Eigen::VectorXd std_error;  ///< standard error of each parameter, s (R^T R)^-1/2 (p x 1)
  double residual_rms = 0.0;  ///< sqrt(mean(residual^2))
  int rank = 0;
};

/// Solves min |Y pi - tau|. Throws RunFailure when Y has fewer rows than columns or is rank
/// deficient (the trials do not excite every parameter).
LeastSquaresResult solve_least_squares(const Eigen::MatrixXd& Y, const Eigen::VectorXd& tau);

}  // namespace rehab::identification
