#include "rehab/identification/cubic_spline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace rehab::identification {

CubicSpline::CubicSpline(std::vector<double> t, const std::vector<double>& y) : t_(std::move(t)) {
  const size_t n = t_.size();
  if (y.size() != n) throw std::invalid_argument("cubic spline: t and y differ in size");
  if (n < 2) throw std::invalid_argument("cubic spline: needs at least 2 points");
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_[i]) || !std::isfinite(y[i]))
      throw std::invalid_argument("cubic spline: non-finite point at index " + std::to_string(i));
    if (i > 0 && !(t_[i] > t_[i - 1]))
      throw std::invalid_argument("cubic spline: t is not strictly increasing at index " +
                                  std::to_string(i));
  }
  std::vector<double> h(n - 1), slope(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    h[i] = t_[i + 1] - t_[i];
    slope[i] = (y[i + 1] - y[i]) / h[i];
  }
  // Second derivatives M_i at the knots. Continuity of S' at the interior knots gives
  //   h_i-1 M_i-1 + 2 (h_i-1 + h_i) M_i + h_i M_i+1 = 6 (slope_i - slope_i-1),  i = 1..n-2.
  std::vector<double> m(n, 0.0);
  const size_t unknowns = n >= 3 ? n - 2 : 0;
  if (unknowns > 0) {
    std::vector<double> sub(unknowns), diag(unknowns), sup(unknowns), rhs(unknowns);
    for (size_t j = 0; j < unknowns; ++j) {
      const size_t i = j + 1;
      sub[j] = h[i - 1];
      diag[j] = 2.0 * (h[i - 1] + h[i]);
      sup[j] = h[i];
      rhs[j] = 6.0 * (slope[i] - slope[i - 1]);
    }
    const bool not_a_knot = n >= 4;
    if (not_a_knot) {
      // S''' continuous at t_1: (M_1 - M_0) / h_0 = (M_2 - M_1) / h_1, so
      // M_0 = ((h_0 + h_1) M_1 - h_0 M_2) / h_1, substituted into the first row (likewise M_n-1
      // into the last); the system stays tridiagonal and diagonally dominant.
      const double h0 = h[0], h1 = h[1];
      diag[0] = (h0 + h1) * (h0 + 2.0 * h1) / h1;
      sup[0] = (h1 * h1 - h0 * h0) / h1;
      const double a = h[n - 3], b = h[n - 2];
      diag[unknowns - 1] = (a + b) * (2.0 * a + b) / a;
      sub[unknowns - 1] = (a * a - b * b) / a;
    }
    // Thomas algorithm (no pivoting needed: diagonally dominant).
    for (size_t j = 1; j < unknowns; ++j) {
      const double w = sub[j] / diag[j - 1];
      diag[j] -= w * sup[j - 1];
      rhs[j] -= w * rhs[j - 1];
    }
    m[unknowns] = rhs[unknowns - 1] / diag[unknowns - 1];
    for (size_t j = unknowns - 1; j-- > 0;) m[j + 1] = (rhs[j] - sup[j] * m[j + 2]) / diag[j];
    if (not_a_knot) {
      m[0] = ((h[0] + h[1]) * m[1] - h[0] * m[2]) / h[1];
      const double a = h[n - 3], b = h[n - 2];
      m[n - 1] = ((a + b) * m[n - 2] - b * m[n - 3]) / a;
    }
  }
  c0_.resize(n - 1);
  c1_.resize(n - 1);
  c2_.resize(n - 1);
  c3_.resize(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    c0_[i] = y[i];
    c1_[i] = slope[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
    c2_[i] = 0.5 * m[i];
    c3_[i] = (m[i + 1] - m[i]) / (6.0 * h[i]);
  }
}

size_t CubicSpline::piece(double t) const {
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  const auto i = static_cast<size_t>(std::max<std::ptrdiff_t>(it - t_.begin() - 1, 0));
  return std::min(i, t_.size() - 2);
}

double CubicSpline::value(double t) const {
  const size_t i = piece(t);
  const double d = t - t_[i];
  return ((c3_[i] * d + c2_[i]) * d + c1_[i]) * d + c0_[i];
}

double CubicSpline::derivative(double t) const {
  const size_t i = piece(t);
  const double d = t - t_[i];
  return (3.0 * c3_[i] * d + 2.0 * c2_[i]) * d + c1_[i];
}

double CubicSpline::second_derivative(double t) const {
  const size_t i = piece(t);
  const double d = t - t_[i];
  return 6.0 * c3_[i] * d + 2.0 * c2_[i];
}

std::vector<double> resample(const std::vector<double>& t, const std::vector<double>& y, double t0,
                             double dt, int n) {
  if (!std::isfinite(t0) || !std::isfinite(dt) || !(dt > 0.0))
    throw std::invalid_argument("resample: t0 and dt must be finite and dt positive");
  if (n < 0) throw std::invalid_argument("resample: negative sample count");
  const CubicSpline spline(t, y);
  std::vector<double> out(static_cast<size_t>(n));
  if (n == 0) return out;
  const double tolerance = 1e-9 * dt;
  const double t_last = t0 + (n - 1) * dt;
  if (t0 < t.front() - tolerance || t_last > t.back() + tolerance)
    throw std::invalid_argument("resample: the grid [" + std::to_string(t0) + ", " +
                                std::to_string(t_last) + "] leaves the knots [" +
                                std::to_string(t.front()) + ", " + std::to_string(t.back()) + "]");
  for (int k = 0; k < n; ++k) out[static_cast<size_t>(k)] = spline.value(t0 + k * dt);
  return out;
}

}  // namespace rehab::identification
