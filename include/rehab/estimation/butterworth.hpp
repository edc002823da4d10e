// Digital Butterworth low-pass filter of even order (2 to 8) as a cascade of second-order sections
// (biquads), designed by the bilinear transform with the cutoff prewarped so that the digital
// filter is exactly -3.01 dB at `cutoff_hz`:
//   analog prototype  |H(j w)|^2 = 1 / (1 + (w / w_c)^(2N)),  w_c = (2 / T) tan(pi f_c T)
//   poles of section k = 1..N/2:  quality factor Q_k = 1 / (2 sin((2k - 1) pi / (2N)))
//   s = (2 / T) (1 - z^-1) / (1 + z^-1)   (bilinear map; its frequency warping is what the
//   prewarp undoes at f_c, so away from f_c the digital response is the prototype's at the warped
//   frequency (2 / T) tan(pi f T)).
// `update()` is real-time safe (fixed arrays, no allocation, no throw): the admittance controller
// uses it on the F/T force (Fortineau 2020 sec. IV-A: 4th order at 30 Hz). `filtfilt()` is the
// offline zero-phase version used for impedance estimation (sec. IV-A: 4th order at 25 Hz).
#pragma once

#include <array>
#include <vector>

namespace rehab::estimation {

class ButterworthLowPass {
 public:
  static constexpr int kMaxOrder = 8;

  /// A pass-through filter (order 0) until design() is called.
  ButterworthLowPass() = default;
  /// Same as design().
  ButterworthLowPass(int order, double cutoff_hz, double sample_period_s);

  /// Sets the coefficients and zeroes the state. `order` even in [2, 8]; 0 < cutoff_hz < Nyquist
  /// (1 / (2 sample_period_s)); sample_period_s > 0 [s]. Throws std::invalid_argument otherwise
  /// (and on non-finite arguments).
  void design(int order, double cutoff_hz, double sample_period_s);

  /// Sets the state to the steady state of a constant input `value`: the next update(value)
  /// returns `value` (the DC gain is 1). Starts a filter without a transient.
  void reset(double value = 0.0);

  /// One sample in, one filtered sample out. Real-time safe; a non-finite input propagates.
  double update(double x) {
    for (int k = 0; k < sections_; ++k) x = sos_[k].update(x);
    return x;
  }

  int order() const { return 2 * sections_; }
  double cutoff_hz() const { return cutoff_hz_; }
  double sample_period_s() const { return sample_period_s_; }

 private:
  /// y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) x, transposed direct form II (two
  /// states, well conditioned for low cutoffs in double precision).
  struct Biquad {
    double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
    double s1 = 0.0, s2 = 0.0;
    double update(double x) {
      const double y = b0 * x + s1;
      s1 = b1 * x - a1 * y + s2;
      s2 = b2 * x - a2 * y;
      return y;
    }
  };

  std::array<Biquad, kMaxOrder / 2> sos_{};
  int sections_ = 0;
  double cutoff_hz_ = 0.0;
  double sample_period_s_ = 0.0;
};

/// Zero-phase filtering of a whole record, as MATLAB's filtfilt does: the record is extended at
/// both ends by odd reflection (2 x[0] - x[k], 3 x order samples), filtered forward from the
/// steady state of its first sample, then backward from the steady state of the last output, and
/// the extension removed. The result has no phase lag and |H|^2 as magnitude: the forward-backward
/// pass doubles the attenuation order (a 4th-order design rolls off like an 8th order one and is
/// -6.02 dB at its cutoff). `design` supplies the coefficients only (its state is not used).
/// Needs x.size() > 3 x order; throws std::invalid_argument otherwise, or if `design` is a
/// pass-through (never designed). Offline: allocates.
std::vector<double> filtfilt(const ButterworthLowPass& design, const std::vector<double>& x);

}  // namespace rehab::estimation
