#include "rehab/estimation/butterworth.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rehab/core/types.hpp"

namespace rehab::estimation {

ButterworthLowPass::ButterworthLowPass(int order, double cutoff_hz, double sample_period_s) {
  design(order, cutoff_hz, sample_period_s);
}

void ButterworthLowPass::design(int order, double cutoff_hz, double sample_period_s) {
  if (order < 2 || order > kMaxOrder || order % 2 != 0)
    throw std::invalid_argument("Butterworth: the order must be even, 2 to " +
                                std::to_string(kMaxOrder) + " (got " + std::to_string(order) + ")");
  if (!std::isfinite(sample_period_s) || !(sample_period_s > 0.0))
    throw std::invalid_argument("Butterworth: the sample period must be finite and positive");
  const double nyquist_hz = 0.5 / sample_period_s;
  if (!std::isfinite(cutoff_hz) || !(cutoff_hz > 0.0) || !(cutoff_hz < nyquist_hz))
    throw std::invalid_argument("Butterworth: the cutoff must be in (0, " +
                                std::to_string(nyquist_hz) + ") Hz (got " +
                                std::to_string(cutoff_hz) + ")");
  // Prewarped cutoff in the bilinear map's units: w_c T / 2 = tan(pi f_c T).
  const double k = std::tan(kPi * cutoff_hz * sample_period_s);
  const double k2 = k * k;
  sections_ = order / 2;
  for (int i = 0; i < sections_; ++i) {
    // Section i holds the conjugate pole pair at angle (2i + 1) pi / (2N) from the imaginary
    // axis: s^2 + (w_c / Q) s + w_c^2 with 1 / Q = 2 sin((2i + 1) pi / (2N)).
    const double inv_q = 2.0 * std::sin((2.0 * i + 1.0) * kPi / (2.0 * order));
    const double norm = 1.0 / (1.0 + k * inv_q + k2);
    Biquad& s = sos_[static_cast<size_t>(i)];
    s.b0 = k2 * norm;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2.0 * (k2 - 1.0) * norm;
    s.a2 = (1.0 - k * inv_q + k2) * norm;
  }
  cutoff_hz_ = cutoff_hz;
  sample_period_s_ = sample_period_s;
  reset(0.0);
}

void ButterworthLowPass::reset(double value) {
  // Transposed direct form II at rest with x = y = value (each section has DC gain 1).
  double v = value;
  for (int i = 0; i < sections_; ++i) {
    Biquad& s = sos_[static_cast<size_t>(i)];
    s.s2 = (s.b2 - s.a2) * v;
    s.s1 = (s.b1 - s.a1) * v + s.s2;
  }
}

std::vector<double> filtfilt(const ButterworthLowPass& design, const std::vector<double>& x) {
  if (design.order() == 0)
    throw std::invalid_argument("filtfilt: the filter has not been designed");
  // MATLAB pads 3 (nfilt - 1) samples, nfilt = order + 1 coefficients.
  const size_t pad = static_cast<size_t>(3 * design.order());
  const size_t n = x.size();
  if (n <= pad)
    throw std::invalid_argument("filtfilt: needs more than " + std::to_string(pad) +
                                " samples (got " + std::to_string(n) + ")");
  // Odd reflection about the end samples keeps the value and the slope continuous at the edges,
  // so the start-up transient is small even when the record starts on a slope.
  std::vector<double> ext;
  ext.reserve(n + 2 * pad);
  for (size_t k = pad; k >= 1; --k) ext.push_back(2.0 * x.front() - x[k]);
  ext.insert(ext.end(), x.begin(), x.end());
  for (size_t k = 1; k <= pad; ++k) ext.push_back(2.0 * x.back() - x[n - 1 - k]);

  ButterworthLowPass f = design;
  f.reset(ext.front());
  for (double& v : ext) v = f.update(v);
  std::reverse(ext.begin(), ext.end());
  f.reset(ext.front());
  for (double& v : ext) v = f.update(v);
  std::reverse(ext.begin(), ext.end());
  return {ext.begin() + static_cast<std::ptrdiff_t>(pad),
          ext.begin() + static_cast<std::ptrdiff_t>(pad + n)};
}

}  // namespace rehab::estimation
