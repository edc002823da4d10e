// The interpolating cubic spline (virtual trajectories, Fortineau 2020 sec. III-C2; motion
// capture resampling, sec. IV-A) against polynomials it must reproduce exactly, a hand-computed
// natural spline, its own continuity, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "../test_util.hpp"
#include "rehab/core/random.hpp"
#include "rehab/identification/cubic_spline.hpp"

using rehab::identification::CubicSpline;
using rehab::identification::resample;
using rehab::test::near;

namespace {

struct Cubic {
  double a, b, c, d;  // a + b t + c t^2 + d t^3
  double value(double t) const { return a + t * (b + t * (c + t * d)); }
  double derivative(double t) const { return b + t * (2.0 * c + 3.0 * d * t); }
  double second(double t) const { return 2.0 * c + 6.0 * d * t; }
};

/// n strictly increasing, unevenly spaced knots on about [-1, 2].
std::vector<double> uneven_knots(int n, rehab::core::RandomStream& rng) {
  std::vector<double> t{-1.0};
  for (int i = 1; i < n; ++i) t.push_back(t.back() + 0.05 + 0.6 * rng.uniform());
  return t;
}

}  // namespace

TEST(CubicSpline, NotAKnotReproducesAnyCubic) {
  rehab::core::RandomStream rng(11, 1);
  for (int n : {4, 5, 7, 12, 40}) {
    for (int trial = 0; trial < 5; ++trial) {
      const Cubic p{rng.normal(), rng.normal(), rng.normal(), rng.normal()};
      const std::vector<double> t = uneven_knots(n, rng);
      std::vector<double> y;
      for (double ti : t) y.push_back(p.value(ti));
      const CubicSpline s(t, y);
      // Between and on the knots, and 10 % beyond both ends (the end pieces extend).
      const double lo = t.front() - 0.1 * (t.back() - t.front());
      const double hi = t.back() + 0.1 * (t.back() - t.front());
      for (int k = 0; k <= 500; ++k) {
        const double x = lo + (hi - lo) * k / 500.0;
        EXPECT_TRUE(near(s.value(x), p.value(x), 1e-9, 1e-9)) << "n " << n << " t " << x;
        EXPECT_TRUE(near(s.derivative(x), p.derivative(x), 1e-9, 1e-9)) << "n " << n;
        EXPECT_TRUE(near(s.second_derivative(x), p.second(x), 1e-9, 1e-9)) << "n " << n;
      }
    }
  }
}

TEST(CubicSpline, InterpolatesAndIsTwiceContinuouslyDifferentiable) {
  rehab::core::RandomStream rng(12, 1);
  const std::vector<double> t = uneven_knots(15, rng);
  std::vector<double> y;
  for (size_t i = 0; i < t.size(); ++i) y.push_back(rng.normal());
  const CubicSpline s(t, y);
  for (size_t i = 0; i < t.size(); ++i) EXPECT_TRUE(near(s.value(t[i]), y[i], 1e-12));
  // At every interior knot the pieces on either side agree in value, slope and curvature.
  const double eps = 1e-7;
  for (size_t i = 1; i + 1 < t.size(); ++i) {
    EXPECT_TRUE(near(s.value(t[i] - eps), s.value(t[i] + eps), 1e-5));
    EXPECT_TRUE(near(s.derivative(t[i] - eps), s.derivative(t[i] + eps), 1e-4));
    EXPECT_TRUE(near(s.second_derivative(t[i] - eps), s.second_derivative(t[i] + eps), 1e-4));
  }
  // Not-a-knot: the third derivative does not jump at the second and the second-last knot.
  auto third = [&](double x) {
    return (s.second_derivative(x + eps) - s.second_derivative(x)) / eps;
  };
  EXPECT_TRUE(near(third(t[1] - 2 * eps), third(t[1] + eps), 1e-3, 1e-6));
  EXPECT_TRUE(near(third(t[13] - 2 * eps), third(t[13] + eps), 1e-3, 1e-6));
}

TEST(CubicSpline, NaturalSplineOnThreePoints) {
  // (0, 0), (1, 1), (2, 0), S'' = 0 at both ends. Continuity of S' at t = 1:
  // 2 (h0 + h1) M1 = 6 ((y2 - y1) / h1 - (y1 - y0) / h0) gives M1 = -3, so on [0, 1]
  // S(t) = 1.5 t - 0.5 t^3: S(0.5) = 0.6875, S'(0.5) = 1.125, S''(0.5) = -1.5, and the mirror
  // image on [1, 2].
  const CubicSpline s({0.0, 1.0, 2.0}, {0.0, 1.0, 0.0});
  EXPECT_TRUE(near(s.value(0.5), 0.6875, 1e-14));
  EXPECT_TRUE(near(s.derivative(0.5), 1.125, 1e-14));
  EXPECT_TRUE(near(s.second_derivative(0.5), -1.5, 1e-14));
  EXPECT_TRUE(near(s.value(1.5), 0.6875, 1e-14));
  EXPECT_TRUE(near(s.derivative(1.5), -1.125, 1e-14));
  EXPECT_TRUE(near(s.second_derivative(0.0), 0.0, 1e-14));
  EXPECT_TRUE(near(s.second_derivative(2.0), 0.0, 1e-14));
  EXPECT_TRUE(near(s.second_derivative(1.0), -3.0, 1e-14));
  // Uneven spacing, (0, 0), (1, 1), (3, 0): 6 M1 = 6 (-0.5 - 1), M1 = -1.5; on [0, 1]
  // S(t) = -0.25 t^3 + (1 + 0.25) t, so S(0.5) = 0.59375.
  const CubicSpline u({0.0, 1.0, 3.0}, {0.0, 1.0, 0.0});
  EXPECT_TRUE(near(u.value(0.5), 0.59375, 1e-14));
  EXPECT_TRUE(near(u.second_derivative(1.0), -1.5, 1e-14));
}

TEST(CubicSpline, TwoPointsGiveTheLine) {
  const CubicSpline s({1.0, 3.0}, {2.0, -2.0});
  EXPECT_TRUE(near(s.value(1.5), 1.0, 1e-14));
  EXPECT_TRUE(near(s.value(4.0), -4.0, 1e-14));  // extended
  EXPECT_TRUE(near(s.derivative(2.0), -2.0, 1e-14));
  EXPECT_TRUE(near(s.second_derivative(2.0), 0.0, 1e-14));
}

TEST(CubicSpline, BadInputThrows) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  using V = std::vector<double>;
  EXPECT_THROW(CubicSpline(V{0, 1, 2}, V{0, 1}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0}, V{0}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{}, V{}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0, 1, 1, 2}, V{0, 1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0, 2, 1, 3}, V{0, 1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0, nan, 2}, V{0, 1, 2}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0, 1, 2}, V{0, inf, 2}), std::invalid_argument);
  EXPECT_THROW(CubicSpline(V{0, 1, 2}, V{0, 1, nan}), std::invalid_argument);
}

TEST(CubicSpline, ResampleOntoAUniformGrid) {
  // 120 Hz samples of a cubic onto a 1 kHz grid inside them: exact (not-a-knot).
  const Cubic p{0.3, -1.0, 0.5, 2.0};
  std::vector<double> t, y;
  for (int k = 0; k <= 120; ++k) {
    t.push_back(0.002 + k / 120.0);
    y.push_back(p.value(t.back()));
  }
  const std::vector<double> g = resample(t, y, 0.005, 0.001, 995);
  ASSERT_EQ(g.size(), 995u);
  for (size_t k = 0; k < g.size(); ++k)
    EXPECT_TRUE(near(g[k], p.value(0.005 + 0.001 * static_cast<double>(k)), 1e-12));
  EXPECT_TRUE(resample(t, y, 0.005, 0.001, 0).empty());
  // The grid may not leave the knots; dt must be positive and finite.
  EXPECT_THROW(resample(t, y, 0.0, 0.001, 10), std::invalid_argument);
  EXPECT_THROW(resample(t, y, 0.005, 0.001, 1000), std::invalid_argument);
  EXPECT_THROW(resample(t, y, 0.005, 0.0, 10), std::invalid_argument);
  EXPECT_THROW(resample(t, y, 0.005, -0.001, 10), std::invalid_argument);
  EXPECT_THROW(resample(t, y, std::numeric_limits<double>::quiet_NaN(), 0.001, 10),
               std::invalid_argument);
  EXPECT_THROW(resample(t, y, 0.005, 0.001, -1), std::invalid_argument);
}
