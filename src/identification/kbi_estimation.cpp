#include "rehab/identification/kbi_estimation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "rehab/core/error.hpp"
#include "rehab/estimation/butterworth.hpp"
#include "rehab/identification/cubic_spline.hpp"
#include "rehab/identification/least_squares.hpp"
#include "rehab/io/sweep.hpp"

namespace rehab::identification {

namespace {

constexpr int kMaxPolynomialDegree = 12;

void check_options(const KbiOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(o.sample_period_s) || !positive(o.filter_hz) || !positive(o.window_s) ||
      !positive(o.anchor_s) || !positive(o.knot_spacing_s) || !std::isfinite(o.delay_s))
    throw std::invalid_argument(
        "KBI options: the period, cutoff, window, anchor and knot spacing must be finite and "
        "positive, the delay finite");
  if (o.knot_spacing_s > o.anchor_s)
    throw std::invalid_argument("KBI options: the knot spacing is longer than the anchor");
  if (o.window_s < 4.0 * o.sample_period_s)
    throw std::invalid_argument("KBI options: the window holds fewer than 4 samples");
  if (o.virtual_fit != KbiVirtual::kPolynomial && o.virtual_fit != KbiVirtual::kCubicSpline)
    throw std::invalid_argument("KBI options: unknown reconstruction");
  if (o.derivatives != KbiDerivatives::kDetrended && o.derivatives != KbiDerivatives::kOfDeviation)
    throw std::invalid_argument("KBI options: unknown derivative scheme");
  if (o.virtual_fit == KbiVirtual::kPolynomial &&
      (o.polynomial_degree < 1 || o.polynomial_degree > kMaxPolynomialDegree ||
       2.0 * o.anchor_s / o.sample_period_s < 2.0 * (o.polynomial_degree + 1)))
    throw std::invalid_argument("KBI options: the polynomial degree must be 1 to " +
                                std::to_string(kMaxPolynomialDegree) +
                                " with at least twice as many anchor samples as coefficients");
}

/// Chebyshev polynomials T_0..T_degree at x in [-1, 1] (a well-conditioned basis for the
/// least-squares fit, unlike monomials of degree 8).
template <typename Row>
void chebyshev_row(double x, int degree, Row&& row) {
  row[0] = 1.0;
  if (degree >= 1) row[1] = x;
  for (int d = 2; d <= degree; ++d) row[d] = 2.0 * x * row[d - 1] - row[d - 2];
}

void check_record(const std::vector<double>& t, const std::vector<double>& v, const char* what) {
  if (t.size() != v.size())
    throw std::invalid_argument(std::string("KBI: ") + what + " times and values differ in size");
  if (t.size() < 2) throw std::invalid_argument(std::string("KBI: ") + what + " has < 2 samples");
  for (size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(v[i]))
      throw std::invalid_argument(std::string("KBI: ") + what + " has a non-finite sample at " +
                                  std::to_string(i));
    if (i > 0 && !(t[i] > t[i - 1]))
      throw std::invalid_argument(std::string("KBI: ") + what +
                                  " times are not strictly increasing at " + std::to_string(i));
  }
}

/// Linear interpolation of (t, v) at `query` (t strictly increasing, query within it).
double interpolate_linear(const std::vector<double>& t, const std::vector<double>& v,
                          double query) {
  const auto it = std::upper_bound(t.begin(), t.end(), query);
  const auto hi = static_cast<size_t>(
      std::clamp<std::ptrdiff_t>(it - t.begin(), 1, static_cast<std::ptrdiff_t>(t.size()) - 1));
  const double w = (query - t[hi - 1]) / (t[hi] - t[hi - 1]);
  return v[hi - 1] + w * (v[hi] - v[hi - 1]);
}

long to_samples(double duration_s, double period_s) {
  return std::lround(duration_s / period_s);
}

}  // namespace

KbiSignals prepare_kbi_signals(const std::vector<double>& force_t, const std::vector<double>& force,
                               const std::vector<double>& mocap_t,
                               const std::vector<double>& mocap_z, const KbiOptions& options) {
  check_options(options);
  check_record(force_t, force, "force");
  check_record(mocap_t, mocap_z, "motion capture");
  const double period = options.sample_period_s;
  const double begin = std::max(force_t.front(), mocap_t.front());
  const double end = std::min(force_t.back(), mocap_t.back());
  if (!(end > begin)) throw std::invalid_argument("KBI: force and motion capture do not overlap");
  // The 1e-9 absorbs the rounding of (end - begin) / period when the records end on the grid.
  const auto n = static_cast<size_t>(std::floor((end - begin) / period + 1e-9)) + 1;

  KbiSignals s;
  s.t.resize(n);
  for (size_t k = 0; k < n; ++k) s.t[k] = begin + static_cast<double>(k) * period;
  // Force: already at the grid rate, so linear interpolation (a resampling to the common time
  // base) suffices and, unlike a spline through noisy samples, never overshoots.
  std::vector<double> force_grid(n);
  for (size_t k = 0; k < n; ++k) force_grid[k] = interpolate_linear(force_t, force, s.t[k]);
  // Motion capture: 120 Hz onto 1 kHz by cubic spline (sec. IV-A).
  const CubicSpline mocap(mocap_t, mocap_z);
  std::vector<double> z_grid(n);
  for (size_t k = 0; k < n; ++k) z_grid[k] = mocap.value(std::min(s.t[k], mocap_t.back()));

  // Sec. IV-A: the same zero-phase Butterworth on both signals, so eq. (7) still holds between
  // them (the paper's 4th order at 25 Hz; the default cutoff is lower, see the header).
  const estimation::ButterworthLowPass design(options.filter_order, options.filter_hz, period);
  if (n <= static_cast<size_t>(3 * options.filter_order))
    throw std::invalid_argument("KBI: the common span of force and motion capture is too short");
  s.force = estimation::filtfilt(design, force_grid);
  s.z = estimation::filtfilt(design, z_grid);
  return s;
}

KbiOptions KbiOptions::paper() {
  KbiOptions o;
  o.filter_hz = 25.0;
  o.anchor_s = 0.1;
  o.virtual_fit = KbiVirtual::kCubicSpline;
  o.knot_spacing_s = 0.02;
  o.derivatives = KbiDerivatives::kOfDeviation;
  return o;
}

KbiWindow estimate_kbi_window(const KbiSignals& signals, double onset_s,
                              const KbiOptions& options) {
  check_options(options);
  const size_t n = signals.t.size();
  if (n < 2 || signals.force.size() != n || signals.z.size() != n)
    throw std::invalid_argument("KBI: signals of different sizes or fewer than 2 samples");
  if (!std::isfinite(onset_s)) throw std::invalid_argument("KBI: non-finite onset");
  const double period = options.sample_period_s;

  KbiWindow w;
  w.onset_s = onset_s;
  w.start_s = onset_s - options.delay_s;
  const long start = to_samples(w.start_s - signals.t.front(), period);
  const long length = to_samples(options.window_s, period);
  const long anchor = to_samples(options.anchor_s, period);
  // Interval: samples [start, start + length). Anchors: [first, start) and
  // [start + length, last]. One more sample either side for the centred differences.
  const long first = start - anchor, last = start + length + anchor - 1;
  if (first < 1 || last + 1 >= static_cast<long>(n)) {
    w.reason = "the interval or its anchors leave the data";
    return w;
  }
  w.start_s = signals.t[static_cast<size_t>(start)];

  // Sec. III-C3: centred differences (the grid is uniform).
  auto zd = [&](long i) {
    const auto k = static_cast<size_t>(i);
    return (signals.z[k + 1] - signals.z[k - 1]) / (2.0 * period);
  };
  auto zdd = [&](long i) {
    const auto k = static_cast<size_t>(i);
    return (signals.z[k + 1] - 2.0 * signals.z[k] + signals.z[k - 1]) / (period * period);
  };
  const bool detrended = options.derivatives == KbiDerivatives::kDetrended;
  // The series to reconstruct: z, F and, for kDetrended, zd and zdd.
  const int series = detrended ? 4 : 2;
  auto sample = [&](long i, int s) {
    const auto k = static_cast<size_t>(i);
    switch (s) {
      case 0:
        return signals.z[k];
      case 1:
        return signals.force[k];
      case 2:
        return zd(i);
      default:
        return zdd(i);
    }
  };

  // Reconstructions over [start - 1, start + length] (the interval and one sample either side),
  // column s for series s. Sec. III-C2, V-B2: from the data before and after the interval only.
  const long span = length + 2;
  Eigen::MatrixXd virt(span, series);
  std::vector<long> anchor_samples;
  for (long k = first; k < start; ++k) anchor_samples.push_back(k);
  for (long k = start + length; k <= last; ++k) anchor_samples.push_back(k);
  if (options.virtual_fit == KbiVirtual::kPolynomial) {
    // Least squares over every anchor sample, time mapped onto [-1, 1] over [first, last].
    const double t_mid =
        0.5 * (signals.t[static_cast<size_t>(first)] + signals.t[static_cast<size_t>(last)]);
    const double half =
        0.5 * (signals.t[static_cast<size_t>(last)] - signals.t[static_cast<size_t>(first)]);
    const int degree = options.polynomial_degree;
    const auto rows = static_cast<Eigen::Index>(anchor_samples.size());
    Eigen::MatrixXd basis(rows, degree + 1), data(rows, series);
    for (Eigen::Index r = 0; r < rows; ++r) {
      const long i = anchor_samples[static_cast<size_t>(r)];
      chebyshev_row((signals.t[static_cast<size_t>(i)] - t_mid) / half, degree, basis.row(r));
      for (int s = 0; s < series; ++s) data(r, s) = sample(i, s);
    }
    const Eigen::MatrixXd coeff = basis.colPivHouseholderQr().solve(data);
    Eigen::RowVectorXd row(degree + 1);
    for (long j = 0; j < span; ++j) {
      chebyshev_row((signals.t[static_cast<size_t>(start - 1 + j)] - t_mid) / half, degree, row);
      virt.row(j) = row * coeff;
    }
  } else {
    // Knots every knot_step samples, starting next to the interval so that the spline meets
    // the data where the deviations start and end.
    const long knot_step = std::max(1L, to_samples(options.knot_spacing_s, period));
    std::vector<long> knots;
    for (long k = start - 1; k >= first; k -= knot_step) knots.push_back(k);
    std::reverse(knots.begin(), knots.end());
    for (long k = start + length; k <= last; k += knot_step) knots.push_back(k);
    std::vector<double> knot_t;
    for (long k : knots) knot_t.push_back(signals.t[static_cast<size_t>(k)]);
    for (int s = 0; s < series; ++s) {
      std::vector<double> knot_y;
      for (long k : knots) knot_y.push_back(sample(k, s));
      const CubicSpline spline(knot_t, knot_y);
      for (long j = 0; j < span; ++j)
        virt(j, s) = spline.value(signals.t[static_cast<size_t>(start - 1 + j)]);
    }
  }

  const auto m = static_cast<size_t>(length);
  w.t.resize(m);
  w.dz.resize(m);
  w.df.resize(m);
  w.z_virtual.resize(m);
  w.force_virtual.resize(m);
  // Eq. (7): dF = -[dz dzd dzdd] [K B I]^T + rho.
  Eigen::MatrixXd regressor(length, 3);
  Eigen::VectorXd df(length);
  auto dz_at = [&](long j) { return sample(start - 1 + j, 0) - virt(j, 0); };  // j in [0, span)
  for (long j = 1; j <= length; ++j) {
    const long i = start - 1 + j;
    const auto r = static_cast<Eigen::Index>(j - 1);
    const auto o = static_cast<size_t>(j - 1);
    w.t[o] = signals.t[static_cast<size_t>(i)];
    w.z_virtual[o] = virt(j, 0);
    w.force_virtual[o] = virt(j, 1);
    w.dz[o] = dz_at(j);
    w.df[o] = signals.force[static_cast<size_t>(i)] - virt(j, 1);
    double dzd, dzdd;
    if (detrended) {
      // With R the (linear) reconstruction, dF + K dz + B dzd + I dzdd = G - R[G] for
      // G = F + K z + B zd + I zdd = K z_v + B zd_v, which no perturbation changes.
      dzd = zd(i) - virt(j, 2);
      dzdd = zdd(i) - virt(j, 3);
    } else {
      dzd = (dz_at(j + 1) - dz_at(j - 1)) / (2.0 * period);
      dzdd = (dz_at(j + 1) - 2.0 * dz_at(j) + dz_at(j - 1)) / (period * period);
    }
    regressor(r, 0) = -w.dz[o];
    regressor(r, 1) = -dzd;
    regressor(r, 2) = -dzdd;
    df[r] = w.df[o];
  }
  LeastSquaresResult fit;
  try {
    fit = solve_least_squares(regressor, df);
  } catch (const RunFailure& e) {
    w.reason = e.what();
    return w;
  }
  w.stiffness_n_per_m = fit.params[0];
  w.damping_ns_per_m = fit.params[1];
  w.mass_kg = fit.params[2];
  const Eigen::VectorXd fitted = regressor * fit.params;
  w.df_fit.assign(fitted.data(), fitted.data() + fitted.size());
  const double ss_tot = (df.array() - df.mean()).matrix().squaredNorm();
  w.r2 = ss_tot > 0.0 ? 1.0 - fit.residuals.squaredNorm() / ss_tot
                      : std::numeric_limits<double>::quiet_NaN();
  w.valid = true;
  return w;
}

std::vector<double> control_onsets(std::vector<double> perturbation_onsets_s,
                                   double min_separation_s) {
  std::sort(perturbation_onsets_s.begin(), perturbation_onsets_s.end());
  std::vector<double> out;
  for (size_t i = 0; i + 1 < perturbation_onsets_s.size(); ++i) {
    const double gap = perturbation_onsets_s[i + 1] - perturbation_onsets_s[i];
    if (gap >= 2.0 * min_separation_s)
      out.push_back(0.5 * (perturbation_onsets_s[i] + perturbation_onsets_s[i + 1]));
  }
  return out;
}

double deviation_rms(const KbiWindow& w) {
  if (w.dz.empty()) return std::numeric_limits<double>::quiet_NaN();
  double ss = 0.0;
  for (double v : w.dz) ss += v * v;
  return std::sqrt(ss / static_cast<double>(w.dz.size()));
}

double detection_threshold(const std::vector<KbiWindow>& control, double quantile) {
  if (!(quantile >= 0.0 && quantile <= 1.0))
    throw std::invalid_argument("KBI: detection quantile outside [0, 1]");
  std::vector<double> rms;
  for (const KbiWindow& w : control) {
    const double r = w.valid ? deviation_rms(w) : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(r)) rms.push_back(r);
  }
  if (quantile == 0.0 || rms.empty()) return 0.0;
  std::sort(rms.begin(), rms.end());
  return io::quantile_sorted(rms, quantile);
}

int reject_undetected(std::vector<KbiWindow>& windows, double threshold_m) {
  int rejected = 0;
  for (KbiWindow& w : windows) {
    // A NaN deviation fails the test too (!(x >= t)).
    if (!w.valid || deviation_rms(w) >= threshold_m) continue;
    w.valid = false;
    w.reason = "the deviation does not stand out from the unperturbed windows' (detection test)";
    ++rejected;
  }
  return rejected;
}

KbiSummary summarize_kbi(const std::vector<KbiWindow>& windows) {
  std::vector<double> k, b, i, r2;
  for (const KbiWindow& w : windows) {
    if (!w.valid) continue;
    k.push_back(w.stiffness_n_per_m);
    b.push_back(w.damping_ns_per_m);
    i.push_back(w.mass_kg);
    r2.push_back(w.r2);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto mean = [&](const std::vector<double>& v) {
    if (v.empty()) return nan;
    double s = 0.0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  auto rsd_pct = [&](const std::vector<double>& v) {
    if (v.size() < 2) return nan;
    const double mu = mean(v);
    double ss = 0.0;
    for (double x : v) ss += (x - mu) * (x - mu);
    return 100.0 * std::sqrt(ss / static_cast<double>(v.size() - 1)) / std::abs(mu);
  };
  KbiSummary s;
  s.windows = static_cast<int>(k.size());
  s.stiffness_mean = mean(k);
  s.damping_mean = mean(b);
  s.mass_mean = mean(i);
  s.stiffness_rsd_pct = rsd_pct(k);
  s.damping_rsd_pct = rsd_pct(b);
  s.mass_rsd_pct = rsd_pct(i);
  s.r2_mean = mean(r2);
  return s;
}

}  // namespace rehab::identification
