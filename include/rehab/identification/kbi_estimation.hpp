// Offline estimation of a person's vertical endpoint impedance (stiffness K, damping B, mass I)
// from brief force perturbations during a rhythmic task (Fortineau 2020 sec. II-B, III-C, IV-A,
// V-B). Analysis code: allocates, throws std::invalid_argument on bad input.
//
// Model (Fortineau 2020 eq. (3)-(4), one vertical axis). The hand holding the handle pushes on it
// with  F = K (z_v - z) + B (zd_v - zd) - I zdd,  z_v the virtual (intended) hand position. A
// perturbation changes z and F; against the motion z0, F0 the same person would have made
// without it (the virtual trajectory and force),
//   dz = z - z0 [m],  dF = F - F0 [N]:   dF = -(K dz + B dzd + I dzdd)        (eq. (7))
// with K [N/m], B [N s/m], I [kg]. Sign convention: F is the force of the hand ON the handle
// (positive up), dz the perturbed minus the virtual position. The paper writes eq. (3) with
// dx = virtual - perturbed and df = virtual - perturbed force, i.e. -dz and -dF: the same equation.
//
// Pipeline:
//  1. prepare_kbi_signals (sec. IV-A): force (1 kHz, unfiltered) and motion capture (120 Hz) onto
//     one uniform grid (force linearly, mocap by cubic spline), both through the same zero-phase
//     Butterworth low-pass. Both pass the same linear filter, so eq. (7) holds between the
//     filtered signals for any cutoff.
//  2. estimate_kbi_window (sec. III-C2/3, V-B2): for a perturbation onset t_p the reconstructed
//     interval is [t_s, t_s + T_w], t_s = t_p - delta_t. delta_t is read as starting the interval
//     BEFORE the onset mark: the zero-phase filter spreads the perturbation's onset backwards by
//     about the half-width of its impulse response, so the data used as "before" must end earlier
//     than t_p. (The paper's text, "a delay between the beginning of the reconstructed interval
//     with respect to t_p", leaves the sign open; it found delta_t = 0-5 ms gave negative
//     parameters and low R^2 and 10-20 ms good results, which this reading predicts for its
//     derivative scheme; see KbiDerivatives.) z0 and F0 over the interval are reconstructed from
//     the filtered data in two anchors, [t_s - anchor, t_s) and (t_s + T_w, t_s + T_w + anchor].
//  3. dz, dF = data - reconstruction over the interval, the velocity and acceleration deviations
//     from centred differences (sec. III-C3), least squares for xi = [K B I]^T in
//     dF = -[dz dzd dzdd] xi + rho (eq. (7)), R^2 = 1 - sum(rho^2) / sum((dF - mean(dF))^2).
//  4. The same on unperturbed control windows gives the "unperturbed R^2" (sec. V-B2: 0.96
//     perturbed against < 0.6 unperturbed); control_onsets places them midway between pulses
//     (the ball game places them in its pulses' phase band instead, experiments/fortineau/
//     bounce.cpp); summarize_kbi averages windows.
//
// Where the defaults depart from the paper, and why (numbers measured by tests/identification/
// test_kbi_estimation.cpp: a simulated hand, K = 400-1200 N/m, B = 15 N s/m, I = 1.5 kg, on a
// 2.5 kg / 20 N s/m admittance-controlled robot, +-4 N 40 ms pulses, 2 cm 1.2 Hz rhythm, 0.08 N
// force and 0.1 mm motion capture noise). KbiOptions::paper() gives the paper's choices.
//  - Derivatives (KbiDerivatives): the person-robot response to a 40 ms pulse lasts several hundred
//    ms, longer than T_w = 200 ms, so the "after" anchor holds part of it. Differentiating dz (the
//    paper) then reconstructs z and F inconsistently: without noise or rhythm K comes out at
//    2.5 x the truth for delta_t = 20 ms and negative for delta_t = 0. Reconstructing the
//    centred-difference velocity and acceleration with the same linear operator as z and F
//    leaves in dF + K dz + B dzd + I dzdd only the reconstruction error of the perturbation-free
//    G = F + K z + B zd + I zdd = K z_v + B zd_v: the tail cancels (with the other defaults K, B
//    and I within 1 % for either delta_t, which hardly matters any more).
//  - Reconstruction (KbiVirtual): the interpolating spline goes through the anchors' noise and
//    its one cubic piece across the gap extrapolates it (with 0.1 mm mocap noise: K scattered
//    by more than 100 % per window, and unperturbed windows fitted as well as perturbed ones);
//    it also misses the rhythm's curvature by up to 0.41 mm without noise. A least-squares
//    polynomial over both anchors averages the noise and leaves 0.12 mm of the rhythm.
//  - Cutoff: 0.1 mm of mocap noise at 120 Hz is 0.64 m/s^2 of acceleration noise after a 25 Hz
//    zero-phase filter, as large as the perturbation's own (~1 m/s^2), and the fit explains
//    nothing (R^2 0.05); after 8 Hz it is 0.04 m/s^2.
// With these defaults the test recovers K, B and I within ~2 % (mean over ~240 windows), R^2
// 0.96-0.98 perturbed against below 0.4 unperturbed. The per-window scatter of K stays large for
// soft hands (relative SD 43 % at K = 400, 10 % at 1200): a 200 ms window sees little of a slow
// response. With 0.2 mm mocap noise K = 400 comes out 10 % low (noise in the regressors biases
// least squares towards zero).
#pragma once

#include <string>
#include <vector>

namespace rehab::identification {

/// How z0 and F0 are reconstructed over the interval from the two anchors.
enum class KbiVirtual {
  kPolynomial,   ///< least-squares polynomial over both anchors (all their samples)
  kCubicSpline,  ///< interpolating not-a-knot cubic spline through knots in the anchors (paper)
};

/// How dzd and dzdd are formed.
enum class KbiDerivatives {
  /// Centred differences of the measured z, each minus its reconstruction from the anchors by the
  /// same operator as z and F (consistent with eq. (7) by linearity, whatever the anchors hold).
  kDetrended,
  /// Centred differences of dz = z - z0 (the paper; exact only if the response has died out in
  /// the "after" anchor).
  kOfDeviation,
};

struct KbiOptions {
  double sample_period_s = 0.001;  ///< common grid [s] (sec. IV-A: 1 kHz)
  double filter_hz = 8.0;          ///< zero-phase low-pass cutoff [Hz] (paper: 25, see above)
  int filter_order = 4;            ///< Butterworth order of one pass (sec. IV-A)
  double window_s = 0.2;           ///< T_w, reconstructed and fitted interval [s] (sec. V-B1)
  double delay_s = 0.02;           ///< delta_t: the interval starts this long before t_p [s]
  double anchor_s = 0.5;           ///< length of each anchor [s] (paper: data "immediately" around)
  KbiVirtual virtual_fit = KbiVirtual::kPolynomial;
  /// kPolynomial: degree over the whole reconstructed span (2 x anchor + T_w = 1.2 s). Degree 8
  /// leaves 0.6 % of a 2 cm 1.2 Hz rhythm; the anchors' ~1000 samples per 9 coefficients average
  /// the noise (degree 6 over 0.3 s anchors: K scatter 70 % instead of 46 % at K = 400; degree 12
  /// over 0.5 s follows the rhythm 400 x better but scatters K 111 %).
  int polynomial_degree = 8;
  /// kCubicSpline: knot spacing in the anchors [s], the knots starting at the samples next to
  /// the interval.
  double knot_spacing_s = 0.02;
  KbiDerivatives derivatives = KbiDerivatives::kDetrended;

  /// The paper's processing: 25 Hz, cubic spline through knots every 20 ms in 100 ms anchors,
  /// derivatives of dz.
  static KbiOptions paper();
};

/// Filtered signals on the uniform grid t[k] = t.front() + k sample_period_s.
struct KbiSignals {
  std::vector<double> t;      ///< [s]
  std::vector<double> force;  ///< F, hand on handle, vertical [N]
  std::vector<double> z;      ///< handle (hand) vertical position [m]
};

/// Step 1. force_t/force: the F/T samples (strictly increasing times [s], force [N], debiased,
/// in the base frame, handle weight removed, unfiltered); mocap_t/mocap_z: motion capture (times
/// [s], position [m]). The grid covers the time span both records cover. Throws
/// std::invalid_argument on mismatched sizes, non-increasing or non-finite samples, bad options
/// or a common span too short to filter. The filter's edge effects reach a few hundred ms into
/// the record at 8 Hz: keep perturbations (and their anchors) away from its ends.
KbiSignals prepare_kbi_signals(const std::vector<double>& force_t, const std::vector<double>& force,
                               const std::vector<double>& mocap_t,
                               const std::vector<double>& mocap_z, const KbiOptions& options = {});

struct KbiWindow {
  double onset_s = 0.0;            ///< t_p [s]
  double start_s = 0.0;            ///< t_s = t_p - delta_t, first sample of the interval [s]
  double stiffness_n_per_m = 0.0;  ///< K
  double damping_ns_per_m = 0.0;   ///< B
  double mass_kg = 0.0;            ///< I
  double r2 = 0.0;                 ///< coefficient of determination of the fit of dF
  bool valid = false;
  std::string reason;  ///< why the window is not valid (empty when valid)
  // Over the interval, one entry per grid sample (for plots, Fortineau 2020 Fig. 6-7):
  std::vector<double> t;              ///< [s]
  std::vector<double> dz;             ///< z - z0 [m]
  std::vector<double> df;             ///< F - F0 [N]
  std::vector<double> df_fit;         ///< -(K dz + B dzd + I dzdd) [N]
  std::vector<double> z_virtual;      ///< z0, the reconstruction [m]
  std::vector<double> force_virtual;  ///< F0, the reconstruction [N]
};

/// Steps 2-3 for one onset t_p [s]. Not valid (with a reason) when the interval or its anchors
/// leave the data or the regressor is rank deficient; throws std::invalid_argument on bad
/// options or signals.
KbiWindow estimate_kbi_window(const KbiSignals& signals, double onset_s,
                              const KbiOptions& options = {});

/// Onsets for unperturbed control windows: the midpoint of each gap between consecutive
/// perturbation onsets (sorted here) that lies at least `min_separation_s` [s] from both.
std::vector<double> control_onsets(std::vector<double> perturbation_onsets_s,
                                   double min_separation_s);

/// The deviation's RMS over the window, sqrt(mean dz^2) [m]; NaN for a window without samples.
double deviation_rms(const KbiWindow& window);

/// Detection test (ours): the `quantile` (linear interpolation, in [0, 1]) of the valid control
/// windows' deviation RMS, i.e. what the reconstruction leaves with no perturbation [m]; 0 when
/// `quantile` is 0 or no control window is valid. A perturbed window below it does not stand
/// out from an unperturbed one at a false-alarm rate of 1 - quantile. Throws
/// std::invalid_argument for a quantile outside [0, 1].
double detection_threshold(const std::vector<KbiWindow>& control_windows, double quantile);

/// Marks the valid windows whose deviation RMS is below `threshold_m` invalid (with a reason);
/// returns how many.
int reject_undetected(std::vector<KbiWindow>& windows, double threshold_m);

struct KbiSummary {
  int windows = 0;  ///< valid windows averaged
  double stiffness_mean = 0.0, damping_mean = 0.0, mass_mean = 0.0;
  /// 100 x sample standard deviation / |mean| [%] (NaN with fewer than 2 windows).
  double stiffness_rsd_pct = 0.0, damping_rsd_pct = 0.0, mass_rsd_pct = 0.0;
  double r2_mean = 0.0;
};

/// Means over the valid windows (sec. V-B3: mean stiffness and its relative standard deviation).
/// All NaN when no window is valid.
KbiSummary summarize_kbi(const std::vector<KbiWindow>& windows);

}  // namespace rehab::identification
