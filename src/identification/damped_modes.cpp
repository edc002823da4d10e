#include "rehab/identification/damped_modes.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>

#include "rehab/core/types.hpp"

namespace rehab::identification {

std::vector<DampedMode> fit_damped_modes(const std::vector<double>& x, double dt, int order) {
  if (order < 1 || order > 12) throw std::invalid_argument("fit_damped_modes: order in [1, 12]");
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("fit_damped_modes: dt > 0");
  const int n = static_cast<int>(x.size());
  if (n < 3 * order) throw std::invalid_argument("fit_damped_modes: fewer than 3 x order samples");
  for (double v : x)
    if (!std::isfinite(v)) throw std::invalid_argument("fit_damped_modes: non-finite sample");
  const int p = order;
  // Matrix pencil: the Hankel matrix of the samples, pencil parameter L = n / 3 (the noise is
  // least in the estimates for L between n / 3 and n / 2); its p dominant right singular vectors
  // span the signal's poles, and with V1 (V2) those rows without the last (first) one, the poles
  // are the eigenvalues of V1^+ V2. The truncation to rank p is what keeps noise out of them.
  const int L = std::max(p, n / 3);
  Eigen::MatrixXd H(n - L, L + 1);
  for (int i = 0; i < n - L; ++i)
    for (int j = 0; j <= L; ++j) H(i, j) = x[i + j];
  // H's right singular vectors are the eigenvectors of H^T H (ascending eigenvalues, so the p
  // dominant ones are the last columns). The Gram matrix squares H's condition number, which
  // harms only the small, noise singular vectors that the truncation discards; it also compiles
  // in a fraction of the time of Eigen's SVDs (BDCSVD alone cost CI 100 s).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> gram(H.transpose() * H);
  const Eigen::MatrixXd Vs = gram.eigenvectors().rightCols(p);
  const Eigen::MatrixXd V1 = Vs.topRows(L), V2 = Vs.bottomRows(L);
  const Eigen::MatrixXd A = V1.householderQr().solve(V2);  // V1 has full column rank p
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  // Amplitudes: x[k] = sum_j c_j z_j^k over the whole window, the complex least squares written
  // as a real one on [Re V, -Im V; Im V, Re V] [Re c; Im c] = [x; 0].
  Eigen::MatrixXd V(2 * n, 2 * p);
  for (int j = 0; j < p; ++j) {
    std::complex<double> zk(1.0, 0.0);
    for (int k = 0; k < n; ++k) {
      V(k, j) = zk.real();
      V(k, p + j) = -zk.imag();
      V(n + k, j) = zk.imag();
      V(n + k, p + j) = zk.real();
      zk *= z(j);
    }
  }
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * n);
  rhs.head(n) = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
  const Eigen::VectorXd c_re_im = V.colPivHouseholderQr().solve(rhs);
  Eigen::VectorXcd c(p);
  for (int j = 0; j < p; ++j) c(j) = {c_re_im(j), c_re_im(p + j)};
  std::vector<DampedMode> modes;
  constexpr double kImagTol = 1e-9;
  for (int j = 0; j < p; ++j) {
    const std::complex<double> zj = z(j);
    if (zj.imag() < -kImagTol) continue;                                // the pair's other half
    if (std::abs(zj.imag()) <= kImagTol && zj.real() <= 0.0) continue;  // Nyquist or zero
    const std::complex<double> s = std::log(zj) / dt;
    DampedMode m;
    const bool pair = zj.imag() > kImagTol;
    m.frequency_hz = pair ? std::abs(s.imag()) / (2.0 * kPi) : 0.0;
    m.damping_ratio = std::abs(s) > 0.0 ? -s.real() / std::abs(s) : 0.0;
    m.amplitude = (pair ? 2.0 : 1.0) * std::abs(c(j));
    modes.push_back(m);
  }
  std::sort(modes.begin(), modes.end(),
            [](const DampedMode& l, const DampedMode& r) { return l.amplitude > r.amplitude; });
  return modes;
}

}  // namespace rehab::identification
