// Statistics and least squares of the calibration (Zollo 2011 eq. 10, 12-15, 22) against closed
// forms and recovered ground truth.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/identification/least_squares.hpp"
#include "rehab/identification/statistics.hpp"

namespace id = rehab::identification;
using rehab::test::near;

TEST(StudentT, QuantileMatchesClosedForms) {
  // nu = 1 (Cauchy): t_p = tan(pi (p - 1/2)); nu = 2: t_p = (2p - 1) / sqrt(2 p (1 - p)).
  for (double p : {0.6, 0.9, 0.975, 0.995}) {
    EXPECT_TRUE(near(id::student_t_quantile(p, 1.0), std::tan(rehab::kPi * (p - 0.5)), 1e-8, 1e-9));
    EXPECT_TRUE(
        near(id::student_t_quantile(p, 2.0), (2 * p - 1) / std::sqrt(2 * p * (1 - p)), 1e-9, 1e-9));
  }
  // Large nu tends to the normal quantile 1.959963985.
  EXPECT_TRUE(near(id::student_t_quantile(0.975, 1e7), 1.959963985, 1e-5));
  // The value Zollo eq. (10) uses: N = 10 trials, alpha = 0.05 (tabulated 2.262157).
  EXPECT_TRUE(near(id::student_t_quantile(0.975, 9.0), 2.2621571628, 1e-8));
  EXPECT_TRUE(near(id::student_t_quantile(0.025, 9.0), -2.2621571628, 1e-8));
}

TEST(StudentT, CdfIsTheInverseAndSymmetric) {
  for (double nu : {1.0, 3.0, 9.0, 30.0})
    for (double t : {-3.0, -0.5, 0.0, 1.2, 4.0}) {
      EXPECT_TRUE(near(id::student_t_cdf(t, nu) + id::student_t_cdf(-t, nu), 1.0, 1e-13));
      EXPECT_TRUE(near(id::student_t_quantile(id::student_t_cdf(t, nu), nu), t, 1e-8));
    }
  // nu = 1: F(t) = 1/2 + atan(t)/pi.
  EXPECT_TRUE(near(id::student_t_cdf(2.0, 1.0), 0.5 + std::atan(2.0) / rehab::kPi, 1e-13));
}

TEST(PairedTTest, MatchesAHandComputedCase) {
  // d = a - b = {1, 2, 3}: mean 2, s_d = 1, t = 2 / (1 / sqrt 3) = 2 sqrt 3 with 2 degrees of
  // freedom, whose CDF is 1/2 + t / (2 sqrt(2 + t^2)): p = 1 - t / sqrt(2 + t^2).
  const auto r = id::paired_t_test({4.0, 6.0, 8.0}, {3.0, 4.0, 5.0});
  const double t = 2.0 * std::sqrt(3.0);
  EXPECT_TRUE(near(r.mean_difference, 2.0, 1e-14));
  EXPECT_TRUE(near(r.t, t, 1e-12));
  EXPECT_EQ(r.dof, 2);
  EXPECT_TRUE(near(r.p_value, 1.0 - t / std::sqrt(2.0 + t * t), 1e-12));
  // Swapping the conditions flips t, not p.
  const auto s = id::paired_t_test({3.0, 4.0, 5.0}, {4.0, 6.0, 8.0});
  EXPECT_TRUE(near(s.t, -t, 1e-12));
  EXPECT_TRUE(near(s.p_value, r.p_value, 1e-14));
  // Equal differences: no spread, the difference is certain; none at all: p 1.
  EXPECT_EQ(id::paired_t_test({2.0, 3.0}, {1.0, 2.0}).p_value, 0.0);
  EXPECT_EQ(id::paired_t_test({2.0, 3.0}, {2.0, 3.0}).p_value, 1.0);
  EXPECT_THROW(id::paired_t_test({1.0}, {2.0}), std::invalid_argument);
  EXPECT_THROW(id::paired_t_test({1.0, 2.0}, {2.0}), std::invalid_argument);
  EXPECT_THROW(id::paired_t_test({1.0, NAN}, {2.0, 1.0}), std::invalid_argument);
}

TEST(PairedTTest, RejectsATrueNullAtTheStatedRate) {
  // Ten subjects whose two conditions differ by noise only, between-subject spread large: p < 0.05
  // in about 5 % of 4000 experiments (binomial sd 0.34 %), while a shift of one noise sd is
  // found nearly always (power for n = 10, d = 1: 0.80).
  rehab::core::RandomStream rng(7, 0);
  int false_rejections = 0, detections = 0;
  const int experiments = 4000;
  for (int e = 0; e < experiments; ++e) {
    std::vector<double> a(10), b(10), c(10);
    for (int i = 0; i < 10; ++i) {
      const double subject = 5.0 * rng.normal();
      a[i] = subject + rng.normal();
      b[i] = subject + rng.normal();
      c[i] = b[i] + std::sqrt(2.0);  // a shift of one sd of the difference a - b
    }
    false_rejections += id::paired_t_test(a, b).p_value < 0.05;
    detections += id::paired_t_test(c, a).p_value < 0.05;
  }
  EXPECT_NEAR(static_cast<double>(false_rejections) / experiments, 0.05, 0.012);
  EXPECT_NEAR(static_cast<double>(detections) / experiments, 0.80, 0.03);
}

TEST(StudentT, IntervalCoversTheTruthAtTheStatedRate) {
  // N = 10 normal samples (mean 2.43, sd 0.3) per experiment, 4000 experiments: the 95 % interval
  // of eq. (10) must cover the true mean in 95 % of them (binomial sd 0.34 %).
  const int runs = 4000;
  for (double conf : {0.95, 0.80}) {
    int covered = 0;
    for (int s = 0; s < runs; ++s) {
      rehab::core::RandomStream rng(1000 + s, 99);
      std::vector<double> x;
      for (int i = 0; i < 10; ++i) x.push_back(2.43 + 0.3 * rng.normal());
      const auto ci = id::t_interval(x, conf);
      if (std::abs(ci.mean - 2.43) <= ci.half_width) ++covered;
    }
    const double rate = static_cast<double>(covered) / runs;
    const double sd = std::sqrt(conf * (1 - conf) / runs);
    EXPECT_NEAR(rate, conf, 3.5 * sd) << "confidence " << conf;
  }
  // The normal quantile (1.96) instead of t would under-cover with N = 10: the test can fail.
  EXPECT_GT(id::student_t_quantile(0.975, 9.0), 1.96 * 1.1);
}

TEST(StudentT, IntervalNeedsTwoFiniteSamples) {
  EXPECT_THROW(id::t_interval({1.0}), std::invalid_argument);
  EXPECT_THROW(id::t_interval({1.0, std::nan("")}), std::invalid_argument);
}

TEST(Pearson, MatchesAClosedFormExample) {
  // x = 1..5, y = 2,4,5,4,5: Sxy = 6, Sxx = 10, Syy = 6, so R = 6 / sqrt(60) = sqrt(0.6).
  const std::vector<double> x{1, 2, 3, 4, 5}, y{2, 4, 5, 4, 5};
  EXPECT_TRUE(near(id::pearson_r(x, y), std::sqrt(0.6), 1e-14));
  const auto f = id::fit_line(x, y);
  EXPECT_TRUE(near(f.slope, 0.6, 1e-14));      // Sxy / Sxx
  EXPECT_TRUE(near(f.intercept, 2.2, 1e-14));  // 4 - 0.6 * 3
  EXPECT_TRUE(near(f.r, std::sqrt(0.6), 1e-14));
  // A falling exact line: R = -1, and the line through the origin of y = -7.6 x.
  const std::vector<double> i{0.1, 0.4, 0.9, 1.3}, h{-0.76, -3.04, -6.84, -9.88};
  EXPECT_TRUE(near(id::pearson_r(i, h), -1.0, 1e-12));
  EXPECT_TRUE(near(id::fit_through_origin(i, h), -7.6, 1e-12));
  EXPECT_THROW(id::pearson_r({1, 1, 1}, {1, 2, 3}), std::invalid_argument);
}

TEST(LeastSquares, RecoversKnownParametersFromNoisyData) {
  // The friction regressor of the calibration: tau = Fv v + a Fv |v| + Fc sgn(v) + c.
  rehab::core::RandomStream rng(7, 5);
  const int m = 2000;
  const double sigma = 0.05;
  Eigen::Vector4d truth(3.42, -0.1, 2.02, -0.06);
  Eigen::MatrixXd Y(m, 4);
  Eigen::VectorXd tau(m);
  for (int r = 0; r < m; ++r) {
    const double v = (rng.uniform() - 0.5) * 0.5;
    Y.row(r) << v, std::abs(v), v > 0 ? 1.0 : -1.0, 1.0;
    tau[r] = Y.row(r).dot(truth) + sigma * rng.normal();
  }
  const auto ls = id::solve_least_squares(Y, tau);
  EXPECT_EQ(ls.rank, 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(ls.params[i], truth[i], 4.0 * ls.std_error[i]) << i;
    EXPECT_GT(ls.std_error[i], 0.0);
    EXPECT_LT(ls.std_error[i], 0.05);
  }
  EXPECT_NEAR(ls.residual_rms, sigma, 0.1 * sigma);
  // Noise-free data: exact to rounding.
  const auto exact = id::solve_least_squares(Y, Y * truth);
  EXPECT_TRUE(rehab::test::all_near(exact.params, truth, 1e-12));
}

TEST(LeastSquares, RefusesRankDeficientRegressors) {
  Eigen::MatrixXd Y(10, 2);
  for (int r = 0; r < 10; ++r) Y.row(r) << r, 2.0 * r;  // second column = 2 x first
  EXPECT_THROW(id::solve_least_squares(Y, Eigen::VectorXd::Ones(10)), rehab::RunFailure);
  EXPECT_THROW(id::solve_least_squares(Eigen::MatrixXd::Ones(2, 3), Eigen::VectorXd::Ones(2)),
               rehab::RunFailure);
}
