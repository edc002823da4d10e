// The matrix pencil fit against free responses written in closed form: sums of exponentially damped
// sinusoids with known frequency, damping ratio and amplitude, with and without noise.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "rehab/core/random.hpp"
#include "rehab/core/types.hpp"
#include "rehab/identification/damped_modes.hpp"

namespace id = rehab::identification;
using rehab::kPi;

namespace {

struct Mode {
  double f_n, zeta, amplitude, phase;  // natural frequency [Hz], damping, envelope at t = 0
};

// x(t) = sum A exp(-zeta w_n t) cos(w_d t + phase), w_d = w_n sqrt(1 - zeta^2).
std::vector<double> free_response(const std::vector<Mode>& modes, double dt, int n) {
  std::vector<double> x(n, 0.0);
  for (const auto& m : modes) {
    const double wn = 2 * kPi * m.f_n, wd = wn * std::sqrt(1 - m.zeta * m.zeta);
    for (int k = 0; k < n; ++k)
      x[k] += m.amplitude * std::exp(-m.zeta * wn * k * dt) * std::cos(wd * k * dt + m.phase);
  }
  return x;
}

}  // namespace

TEST(DampedModes, RecoversOneModeExactly) {
  for (double zeta : {-0.05, 0.02, 0.1, 0.3, 0.6}) {
    const double dt = 0.01, fn = 1.5;
    const auto x = free_response({{fn, zeta, 2.0, 0.4}}, dt, 200);
    const auto m = id::fit_damped_modes(x, dt, 2);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_NEAR(m[0].frequency_hz, fn * std::sqrt(1 - zeta * zeta), 1e-9) << zeta;
    EXPECT_NEAR(m[0].damping_ratio, zeta, 1e-9);
    EXPECT_NEAR(m[0].amplitude, 2.0, 1e-9);
  }
}

TEST(DampedModes, SeparatesASlowAndAFastMode) {
  // A 1.8 Hz mode at zeta 0.25 under a 25 Hz ringing at zeta 0.04, at 1 kHz: both found.
  const double dt = 0.001;
  const auto x = free_response({{1.8, 0.25, 1.0, -0.3}, {25.0, 0.04, 0.3, 1.0}}, dt, 1000);
  const auto m = id::fit_damped_modes(x, dt, 4);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(m[0].amplitude, 1.0, 1e-6);
  EXPECT_NEAR(m[0].damping_ratio, 0.25, 1e-6);
  EXPECT_NEAR(m[1].damping_ratio, 0.04, 1e-6);
  EXPECT_NEAR(m[1].frequency_hz, 25.0 * std::sqrt(1 - 0.04 * 0.04), 1e-6);
}

TEST(DampedModes, NoisyResponseWithAnOverSizedModel) {
  // White noise at 2 % of the mode's amplitude; order 8 leaves the extra poles to the noise, and
  // the largest mode is the true one within a few percent.
  rehab::core::RandomStream rng(3, 1);
  const double dt = 0.01;
  auto x = free_response({{2.0, 0.15, 1.0, 0.0}}, dt, 300);
  for (auto& v : x) v += 0.02 * rng.normal();
  const auto m = id::fit_damped_modes(x, dt, 8);
  ASSERT_FALSE(m.empty());
  EXPECT_NEAR(m[0].frequency_hz, 2.0 * std::sqrt(1 - 0.15 * 0.15), 0.02);
  EXPECT_NEAR(m[0].damping_ratio, 0.15, 0.02);
  EXPECT_NEAR(m[0].amplitude, 1.0, 0.05);
}

TEST(DampedModes, DecayingRealPoleAndBadArguments) {
  std::vector<double> x(100);
  for (int k = 0; k < 100; ++k) x[k] = 3.0 * std::exp(-5.0 * k * 0.01);
  const auto m = id::fit_damped_modes(x, 0.01, 1);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].frequency_hz, 0.0);
  EXPECT_NEAR(m[0].damping_ratio, 1.0, 1e-12);
  EXPECT_NEAR(m[0].amplitude, 3.0, 1e-9);
  EXPECT_THROW(id::fit_damped_modes(x, 0.01, 0), std::invalid_argument);
  EXPECT_THROW(id::fit_damped_modes(x, 0.0, 2), std::invalid_argument);
  EXPECT_THROW(id::fit_damped_modes(std::vector<double>(5, 1.0), 0.01, 2), std::invalid_argument);
  x[10] = std::nan("");
  EXPECT_THROW(id::fit_damped_modes(x, 0.01, 2), std::invalid_argument);
}
