// The damped modes of a free response: a sampled free response of a linear system of order p is
// x[k] = sum_j c_j z_j^k with z_j = exp(s_j dt). The poles z_j come from the matrix pencil method
// (Hua and Sarkar, IEEE Trans. ASSP 38(5), 1990: the Hankel matrix of the samples, truncated to
// rank p by its SVD, which is what keeps noise out, unlike Prony's plain linear prediction),
// s_j = ln(z_j) / dt, and the amplitudes c_j from least squares on the Vandermonde matrix z_j^k.
// For a pair s = -zeta w_n +- j w_n sqrt(1 - zeta^2): frequency |Im s| / 2 pi (the damped one),
// zeta = -Re s / |s| (negative when the mode grows).
// Analysis code (the stability map reads the closed loop's response to a pulse with it), not
// real-time.
#pragma once

#include <vector>

namespace rehab::identification {

struct DampedMode {
  double frequency_hz = 0.0;   ///< damped frequency |Im s| / (2 pi) [Hz]; 0 for a real pole
  double damping_ratio = 1.0;  ///< zeta = -Re s / |s|; < 0 grows; 1 for a decaying real pole
  double amplitude = 0.0;      ///< the mode's envelope at the window's start (2 |c| for a pair)
};

/// The modes of `x` (uniformly sampled at `dt` [s]) for a model of order `order` (1 to 12: the
/// number of poles, two per oscillatory mode), one entry per complex pair or real pole, largest
/// amplitude first. Poles on the negative real axis (an oscillation at the Nyquist frequency, the
/// noise's) are left out. Throws std::invalid_argument for an order outside [1, 12], dt <= 0, fewer
/// than 3 x order samples, or a non-finite sample.
std::vector<DampedMode> fit_damped_modes(const std::vector<double>& x, double dt, int order);

}  // namespace rehab::identification
