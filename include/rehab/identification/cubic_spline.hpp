// Interpolating cubic spline through (t_i, y_i), i = 0..n-1, t strictly increasing. On
// [t_i, t_i+1] with d = t - t_i:  S(t) = y_i + c1_i d + c2_i d^2 + c3_i d^3, C2 at every knot.
// End conditions: not-a-knot (S''' continuous at t_1 and t_n-2, as MATLAB's spline) when n >= 4,
// so any cubic polynomial is reproduced exactly; natural (S'' = 0 at both ends) when n = 2 or 3
// (n = 2 is the straight line). Outside [t_0, t_n-1] the end pieces are extended. Analysis code
// (allocates at construction, evaluation does not). Used to resample motion capture onto the
// force grid and to reconstruct virtual trajectories (Fortineau 2020 sec. III-C2, V-B2).
#pragma once

#include <cstddef>
#include <vector>

namespace rehab::identification {

class CubicSpline {
 public:
  /// Throws std::invalid_argument if t and y differ in size, n < 2, a value is not finite or t is
  /// not strictly increasing.
  CubicSpline(std::vector<double> t, const std::vector<double>& y);

  double value(double t) const;
  /// dS/dt [units of y per unit of t].
  double derivative(double t) const;
  /// d^2S/dt^2.
  double second_derivative(double t) const;

  const std::vector<double>& knots() const { return t_; }

 private:
  /// Index i of the piece [t_i, t_i+1] holding t (the end pieces beyond the knots).
  std::size_t piece(double t) const;

  std::vector<double> t_;
  // Per piece i (n - 1 of them): y_i and the polynomial coefficients in d = t - t_i.
  std::vector<double> c0_, c1_, c2_, c3_;
};

/// The spline through (t, y) evaluated on the uniform grid t0 + k dt, k = 0..n-1. Throws
/// std::invalid_argument on bad knots (as CubicSpline), dt <= 0, non-finite t0 or dt, or a grid
/// that leaves [t.front(), t.back()] by more than 1e-9 dt (no extrapolation).
std::vector<double> resample(const std::vector<double>& t, const std::vector<double>& y, double t0,
                             double dt, int n);

}  // namespace rehab::identification
