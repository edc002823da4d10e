// Small statistics for calibration procedures (Zollo 2011 sec. 4 and 6.1): Student's t
// distribution (CDF through the regularized incomplete beta function, quantile by bisection on
// it), the t confidence interval of a mean (eq. 10), the paired t-test (Rehab-Exos sec. V-A2),
// the Pearson correlation coefficient and straight-line fits (eq. 22, 23). Analysis code, not
// real-time. Used by experiments/zollo/calibration and experiments/rehab_exos/transparency.
#pragma once

#include <vector>

namespace rehab::identification {

/// Regularized incomplete beta function I_x(a, b), a, b > 0, x in [0, 1].
double incomplete_beta(double a, double b, double x);
/// Student's t CDF P(T <= t) with `dof` > 0 degrees of freedom.
double student_t_cdf(double t, double dof);
/// Quantile: the t with P(T <= t) = p, p in (0, 1). Accurate to ~1e-10.
double student_t_quantile(double p, double dof);

/// Mean, sample standard deviation (n - 1) and the Student-t half width of a two-sided
/// interval at `confidence`: mean +- t_{(1+c)/2, n-1} s / sqrt(n) (Zollo eq. 10).
struct MeanInterval {
  double mean = 0.0;
  double std_dev = 0.0;
  double half_width = 0.0;
  int n = 0;
};
/// Needs n >= 2 finite samples; throws std::invalid_argument otherwise.
MeanInterval t_interval(const std::vector<double>& x, double confidence = 0.95);

/// Paired two-sided t-test of the mean difference a - b (the same subjects under two conditions):
/// t = mean(d) / (s_d / sqrt(n)) with n - 1 degrees of freedom, p = P(|T| >= |t|). All
/// differences equal: t is +-inf (p 0) unless they are all zero (t 0, p 1). Needs n >= 2 finite
/// pairs of equal count; throws std::invalid_argument otherwise.
struct PairedTTest {
  double mean_difference = 0.0;  ///< mean(a - b)
  double t = 0.0;
  int dof = 0;
  double p_value = 1.0;  ///< two-sided
};
PairedTTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b);

/// Pearson correlation coefficient of paired samples (n >= 2, neither constant).
double pearson_r(const std::vector<double>& x, const std::vector<double>& y);

/// y = slope x + intercept by least squares, with the Pearson R of the data.
struct LineFit {
  double slope = 0.0;
  double intercept = 0.0;
  double r = 0.0;
  int n = 0;
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y);
/// y = slope x (a line through the origin, Zollo eq. 23).
double fit_through_origin(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace rehab::identification
