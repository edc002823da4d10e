#include "rehab/model/ellipses.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rehab::model {
namespace {

// Directions sampled on the unit circle (m = 2) or sphere (m = 3) for the effort-box search.
template <typename F>
void for_each_direction(int m, F&& f) {
  if (m == 2) {
    const int k = 7200;
    for (int i = 0; i < k; ++i) {
      const double a = kPi * i / k;  // half circle: the box is symmetric
      VecT u(2);
      u << std::cos(a), std::sin(a);
      f(u);
    }
  } else {
    const int k = 360;
    for (int i = 0; i <= k / 2; ++i) {
      const double el = kPi * i / (k / 2) - kPi / 2;
      for (int j = 0; j < k; ++j) {
        const double az = 2 * kPi * j / k;
        VecT u(3);
        u << std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el);
        f(u);
      }
    }
  }
}

}  // namespace

EllipseAnalysis analyze_ellipses(const MatTJ& J, const MatJ& M, const VecJ& effort_bound) {
  EllipseAnalysis e;
  const int m = static_cast<int>(J.rows());
  const MatJ Minv = M.inverse();
  const MatT JMJt = J * Minv * J.transpose();
  e.lambda = JMJt.inverse();  // Zollo eq. (4)
  e.lambda = 0.5 * (e.lambda + e.lambda.transpose());

  Eigen::SelfAdjointEigenSolver<MatT> eig(e.lambda);
  const VecT lam = eig.eigenvalues();
  e.inertia_norm = lam.maxCoeff();
  e.inertia_condition = lam.maxCoeff() / lam.minCoeff();
  e.inertia_axis_length = lam.cwiseSqrt().cwiseInverse();
  e.inertia_axis_dir = eig.eigenvectors();

  // Zollo sec. 3.2: E_v = N J^T Lambda with N = diag(1 / tau_bound_i).
  const VecJ N = effort_bound.cwiseInverse();
  e.Ev = N.asDiagonal() * J.transpose() * e.lambda;
  // E_v's singular values and right singular vectors from the eigen-decomposition of the m x m
  // Gram matrix E_v^T E_v (m <= 3, so squaring the condition number costs nothing that matters;
  // Eigen's JacobiSVD here took 100 s to compile). Eigenvalues ascend; the SVD's order descends.
  const Eigen::SelfAdjointEigenSolver<MatT> gram(e.Ev.transpose() * e.Ev);
  VecT s(m);
  e.accel_axis_dir.resize(m, m);
  for (int i = 0; i < m; ++i) {
    s(i) = std::sqrt(std::max(gram.eigenvalues()(m - 1 - i), 0.0));
    e.accel_axis_dir.col(i) = gram.eigenvectors().col(m - 1 - i);
  }
  e.accel_norm = s(0);
  e.accel_condition = s(0) / s(m - 1);
  e.accel_axis_length = s.cwiseInverse();

  // a(u) = 1 / ||E_v u||_inf: the acceleration along u at which the first actuator saturates.
  double amax = 0.0, amin = std::numeric_limits<double>::infinity();
  for_each_direction(m, [&](const VecT& u) {
    const double a = 1.0 / (e.Ev * u).cwiseAbs().maxCoeff();
    amax = std::max(amax, a);
    amin = std::min(amin, a);
  });
  e.max_accel = amax;
  e.isotropic_accel = amin;
  return e;
}

}  // namespace rehab::model
