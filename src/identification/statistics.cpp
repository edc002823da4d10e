#include "rehab/identification/statistics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace rehab::identification {
namespace {

// Continued fraction of I_x(a, b) (the classical expansion with coefficients d_m, evaluated by the
// modified Lentz method):
//   I_x(a,b) = x^a (1-x)^b / (a B(a,b)) * 1 / (1 + d_1 / (1 + d_2 / (1 + ...)))
//   d_{2m+1} = -(a+m)(a+b+m) x / ((a+2m)(a+2m+1)),  d_{2m} = m (b-m) x / ((a+2m-1)(a+2m)).
// It converges fast for x < (a+1)/(a+b+2); the caller uses the symmetry otherwise.
double beta_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  constexpr double kEps = 1e-15;
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double f = d;
  for (int m = 1; m <= 1000; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 + num * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    f *= d * c;
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 + num * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    f *= delta;
    if (std::abs(delta - 1.0) < kEps) break;
  }
  return f;
}

double mean_of(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

void check_pairs(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.size() < 2)
    throw std::invalid_argument("need at least two paired samples");
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
  if (!(a > 0.0) || !(b > 0.0) || !(x >= 0.0 && x <= 1.0))
    throw std::invalid_argument("incomplete_beta: a, b > 0 and x in [0, 1]");
  if (x == 0.0 || x == 1.0) return x;
  const double log_front =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * beta_fraction(a, b, x) / a;
  return 1.0 - front * beta_fraction(b, a, 1.0 - x) / b;
}

double student_t_cdf(double t, double dof) {
  if (!(dof > 0.0)) throw std::invalid_argument("student_t_cdf: dof must be > 0");
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  // P(|T| > |t|) = I_{nu/(nu+t^2)}(nu/2, 1/2).
  const double tail = incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
  return t >= 0.0 ? 1.0 - 0.5 * tail : 0.5 * tail;
}

double student_t_quantile(double p, double dof) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("student_t_quantile: p in (0, 1)");
  if (p < 0.5) return -student_t_quantile(1.0 - p, dof);
  if (p == 0.5) return 0.0;
  // The CDF is monotone: bracket, then bisect to machine precision.
  double lo = 0.0, hi = 1.0;
  while (student_t_cdf(hi, dof) < p) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e12) return hi;
  }
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (student_t_cdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

PairedTTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("paired_t_test: unequal sample counts");
  if (a.size() < 2) throw std::invalid_argument("paired_t_test: need at least 2 pairs");
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || !std::isfinite(b[i]))
      throw std::invalid_argument("paired_t_test: non-finite sample");
    d[i] = a[i] - b[i];
  }
  PairedTTest r;
  const int n = static_cast<int>(d.size());
  r.dof = n - 1;
  r.mean_difference = mean_of(d);
  double ss = 0.0;
  for (double v : d) ss += (v - r.mean_difference) * (v - r.mean_difference);
  const double se = std::sqrt(ss / (n - 1)) / std::sqrt(static_cast<double>(n));
  if (!(se > 0.0)) {
    r.t = r.mean_difference == 0.0 ? 0.0 : std::copysign(INFINITY, r.mean_difference);
    r.p_value = r.mean_difference == 0.0 ? 1.0 : 0.0;
    return r;
  }
  r.t = r.mean_difference / se;
  r.p_value = 2.0 * student_t_cdf(-std::abs(r.t), r.dof);
  return r;
}

MeanInterval t_interval(const std::vector<double>& x, double confidence) {
  if (x.size() < 2) throw std::invalid_argument("t_interval: need at least 2 samples");
  if (!(confidence > 0.0 && confidence < 1.0))
    throw std::invalid_argument("t_interval: confidence in (0, 1)");
  for (double v : x)
    if (!std::isfinite(v)) throw std::invalid_argument("t_interval: non-finite sample");
  MeanInterval r;
  r.n = static_cast<int>(x.size());
  r.mean = mean_of(x);
  double ss = 0.0;
  for (double v : x) ss += (v - r.mean) * (v - r.mean);
  r.std_dev = std::sqrt(ss / (r.n - 1));
  // Zollo eq. (10): two-sided, so the (1 + c)/2 quantile with n - 1 degrees of freedom.
  r.half_width =
      student_t_quantile(0.5 * (1.0 + confidence), r.n - 1.0) * r.std_dev / std::sqrt(r.n);
  return r;
}

double pearson_r(const std::vector<double>& x, const std::vector<double>& y) {
  check_pairs(x, y);
  const double mx = mean_of(x), my = mean_of(y);
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (!(sxx > 0.0) || !(syy > 0.0)) throw std::invalid_argument("pearson_r: constant data");
  return sxy / std::sqrt(sxx * syy);
}

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  check_pairs(x, y);
  const double mx = mean_of(x), my = mean_of(y);
  double sxy = 0.0, sxx = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  if (!(sxx > 0.0)) throw std::invalid_argument("fit_line: x is constant");
  LineFit f;
  f.n = static_cast<int>(x.size());
  f.slope = sxy / sxx;  // centred sums: no cancellation for data far from the origin
  f.intercept = my - f.slope * mx;
  f.r = pearson_r(x, y);
  return f;
}

double fit_through_origin(const std::vector<double>& x, const std::vector<double>& y) {
  check_pairs(x, y);
  double sxy = 0.0, sxx = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += x[i] * y[i];
    sxx += x[i] * x[i];
  }
  if (!(sxx > 0.0)) throw std::invalid_argument("fit_through_origin: x is zero");
  return sxy / sxx;
}

}  // namespace rehab::identification
