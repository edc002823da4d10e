#include "rehab/identification/least_squares.hpp"

#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::identification {

LeastSquaresResult solve_least_squares(const Eigen::MatrixXd& Y, const Eigen::VectorXd& tau) {
  const auto m = Y.rows(), p = Y.cols();
  if (tau.size() != m) throw RunFailure("least squares: regressor and data sizes differ");
  if (m <= p) throw RunFailure("least squares: fewer samples than parameters");
  if (!Y.allFinite() || !tau.allFinite()) throw RunFailure("least squares: non-finite data");
  // Zollo eq. (15) writes the left pseudo-inverse (Y^T Y)^-1 Y^T; QR computes the same minimizer
  // without squaring the condition number.
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Y);
  LeastSquaresResult r;
  r.rank = static_cast<int>(qr.rank());
  if (r.rank < p)
    throw RunFailure("least squares: the regressor is rank deficient (rank " +
                     std::to_string(r.rank) + " of " + std::to_string(p) +
                     "): the trials do not excite every parameter");
  r.params = qr.solve(tau);
  r.residuals = tau - Y * r.params;
  r.residual_rms = std::sqrt(r.residuals.squaredNorm() / static_cast<double>(m));
  // Cov(pi) = s^2 (Y^T Y)^-1 = s^2 P R^-1 R^-T P^T with s^2 = |res|^2 / (m - p).
  const double s2 = r.residuals.squaredNorm() / static_cast<double>(m - p);
  const Eigen::MatrixXd R =
      qr.matrixQR().topLeftCorner(p, p).template triangularView<Eigen::Upper>();
  const Eigen::MatrixXd Rinv =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::VectorXd var_perm = (Rinv * Rinv.transpose()).diagonal() * s2;
  r.std_error.resize(p);
  for (Eigen::Index i = 0; i < p; ++i)
    r.std_error[qr.colsPermutation().indices()[i]] = std::sqrt(var_perm[i]);
  return r;
}

}  // namespace rehab::identification
