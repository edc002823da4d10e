// The Butterworth low-pass and its zero-phase use (Fortineau 2020 sec. IV-A) against closed forms:
// the magnitude of the bilinear-transformed prototype measured by filtering long sines, DC gain,
// zero phase of filtfilt, bad designs, and no allocation in update().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/estimation/butterworth.hpp"

using rehab::kPi;
using rehab::estimation::ButterworthLowPass;
using rehab::estimation::filtfilt;
using rehab::test::near;

namespace {

constexpr double kPeriod = 0.001;  // 1 kHz, the F/T rate

std::vector<double> sine(double hz, int samples) {
  std::vector<double> x(static_cast<size_t>(samples));
  for (int k = 0; k < samples; ++k)
    x[static_cast<size_t>(k)] = std::sin(2.0 * kPi * hz * k * kPeriod);
  return x;
}

/// Amplitude of the `hz` component of y[first..] by least squares on sin and cos (exact for a
/// pure sinusoid, insensitive to where the record starts in the cycle).
double amplitude(const std::vector<double>& y, double hz, size_t first, size_t last) {
  double ss = 0, sc = 0, cc = 0, ys = 0, yc = 0;
  for (size_t k = first; k < last; ++k) {
    const double s = std::sin(2.0 * kPi * hz * static_cast<double>(k) * kPeriod);
    const double c = std::cos(2.0 * kPi * hz * static_cast<double>(k) * kPeriod);
    ss += s * s;
    sc += s * c;
    cc += c * c;
    ys += y[k] * s;
    yc += y[k] * c;
  }
  const double det = ss * cc - sc * sc;
  const double a = (ys * cc - yc * sc) / det, b = (yc * ss - ys * sc) / det;
  return std::hypot(a, b);
}

/// Steady-state gain [dB] of one forward pass at `hz`: 10 s of sine, the first 2 s dropped.
double measured_gain_db(int order, double cutoff_hz, double hz) {
  ButterworthLowPass f(order, cutoff_hz, kPeriod);
  std::vector<double> y = sine(hz, 10000);
  for (double& v : y) v = f.update(v);
  return 20.0 * std::log10(amplitude(y, hz, 2000, y.size()));
}

/// Digital Butterworth magnitude with the prewarped cutoff: the analog prototype at the warped
/// frequency tan(pi f T) / tan(pi f_c T) (in units of the cutoff).
double warped_gain_db(int order, double cutoff_hz, double hz) {
  const double ratio = std::tan(kPi * hz * kPeriod) / std::tan(kPi * cutoff_hz * kPeriod);
  return -10.0 * std::log10(1.0 + std::pow(ratio, 2.0 * order));
}

}  // namespace

TEST(Butterworth, UnitDcGainAndSteadyStateReset) {
  for (int order : {2, 4, 6, 8}) {
    ButterworthLowPass f(order, 30.0, kPeriod);
    double y = 0.0;
    for (int k = 0; k < 2000; ++k) y = f.update(1.0);
    EXPECT_TRUE(near(y, 1.0, 1e-12)) << "order " << order;
    // reset(v) is the rest state under a constant v: no transient at all.
    f.reset(-3.5);
    for (int k = 0; k < 50; ++k) EXPECT_TRUE(near(f.update(-3.5), -3.5, 1e-12));
  }
}

TEST(Butterworth, MinusThreeDecibelsAtTheCutoff) {
  // The prewarp puts the digital -3.01 dB point exactly at the cutoff, whatever the order.
  for (int order : {2, 4, 6, 8})
    for (double cutoff : {25.0, 30.0, 100.0})
      EXPECT_TRUE(near(measured_gain_db(order, cutoff, cutoff), -3.0103, 0.05))
          << "order " << order << ", cutoff " << cutoff;
}

TEST(Butterworth, RollOffAtTwiceTheCutoff) {
  for (int order : {2, 4, 6, 8}) {
    const double cutoff = 30.0;
    const double measured = measured_gain_db(order, cutoff, 2.0 * cutoff);
    // Against the digital design's closed form: only the measurement error.
    EXPECT_TRUE(near(measured, warped_gain_db(order, cutoff, 2.0 * cutoff), 0.05));
    // Against the analog prototype 1 / sqrt(1 + 2^(2N)): the bilinear map sends 60 Hz to the
    // prototype's 2.018 f_c (tan ratio at 1 kHz), i.e. 10 log10 of (2.018 / 2)^(2N) more
    // attenuation where the prototype is already steep: 0.16 dB at N = 2, 0.31 at 4, 0.62 at 8.
    // The tolerance is that warping plus the measurement's 0.05 dB.
    const double analog = -10.0 * std::log10(1.0 + std::pow(2.0, 2.0 * order));
    const double warping = std::abs(warped_gain_db(order, cutoff, 2.0 * cutoff) - analog);
    EXPECT_LT(warping, 0.08 * order);
    EXPECT_TRUE(near(measured, analog, warping + 0.05)) << "order " << order;
    EXPECT_LT(measured, analog + 0.05);  // warping only ever adds attenuation below Nyquist
  }
}

TEST(Butterworth, FiltfiltHasZeroPhaseAndSquaredMagnitude) {
  const ButterworthLowPass design(4, 25.0, kPeriod);
  // 2 Hz, well inside the pass band: the zero-phase output's peaks sit on the input's.
  const std::vector<double> x = sine(2.0, 4000);
  const std::vector<double> y = filtfilt(design, x);
  ASSERT_EQ(y.size(), x.size());
  std::vector<double> one_pass = x;
  ButterworthLowPass f = design;
  for (double& v : one_pass) v = f.update(v);
  auto peak_index = [](const std::vector<double>& v, size_t first, size_t last) {
    size_t best = first;
    for (size_t k = first; k < last; ++k)
      if (v[k] > v[best]) best = k;
    return best;
  };
  // Peaks of sin(2 pi 2 t) at 125 ms + n 500 ms; look around the one at 2125 ms.
  const size_t true_peak = peak_index(x, 1900, 2350);
  EXPECT_LE(std::abs(static_cast<long>(peak_index(y, 1900, 2350)) - static_cast<long>(true_peak)),
            1);
  // The single pass lags by its group delay (~17 ms at DC for 4th order at 25 Hz): the check
  // above would see it.
  EXPECT_GT(static_cast<long>(peak_index(one_pass, 1900, 2350)) - static_cast<long>(true_peak), 10);
  // Forward and backward: |H|^2, so -6.02 dB at the cutoff (the attenuation order doubles).
  const std::vector<double> at_cutoff = filtfilt(design, sine(25.0, 4000));
  EXPECT_TRUE(near(20.0 * std::log10(amplitude(at_cutoff, 25.0, 500, 3500)), -6.0206, 0.05));
}

TEST(Butterworth, FiltfiltOfAConstantIsTheConstant) {
  const ButterworthLowPass design(4, 25.0, kPeriod);
  for (size_t n : {13u, 100u, 5000u}) {
    const std::vector<double> y = filtfilt(design, std::vector<double>(n, 2.75));
    ASSERT_EQ(y.size(), n);
    for (double v : y) EXPECT_TRUE(near(v, 2.75, 1e-12));
  }
}

TEST(Butterworth, BadDesignsThrow) {
  ButterworthLowPass f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int order : {-2, 0, 1, 3, 7, 10})
    EXPECT_THROW(f.design(order, 30.0, kPeriod), std::invalid_argument) << order;
  for (double cutoff : {0.0, -5.0, 500.0, 600.0, nan, inf})
    EXPECT_THROW(f.design(4, cutoff, kPeriod), std::invalid_argument) << cutoff;
  for (double period : {0.0, -0.001, nan, inf})
    EXPECT_THROW(f.design(4, 30.0, period), std::invalid_argument) << period;
  // Never designed: filtfilt refuses; too short a record for the padding (3 x order) too.
  EXPECT_THROW(filtfilt(f, std::vector<double>(100, 1.0)), std::invalid_argument);
  EXPECT_THROW(filtfilt(ButterworthLowPass(4, 30.0, kPeriod), std::vector<double>(12, 1.0)),
               std::invalid_argument);
  // A failed design leaves a working filter as it was.
  ButterworthLowPass g(4, 30.0, kPeriod);
  EXPECT_THROW(g.design(3, 30.0, kPeriod), std::invalid_argument);
  EXPECT_EQ(g.order(), 4);
}

TEST(Butterworth, UpdateDoesNotAllocate) {
  ButterworthLowPass f(4, 30.0, kPeriod);
  f.reset(1.0);
  double sum = 0.0;
  const long n = rehab::test::count_allocations([&] {
    for (int k = 0; k < 1000; ++k) sum += f.update(std::sin(0.01 * k));
    f.reset(0.0);
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(sum));
}
