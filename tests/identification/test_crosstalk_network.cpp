// The torque-sensor crosstalk network (Rehab-Exos sec. II-B): recovery of a known smooth
// pose- and load-dependent error from 414 noisy static samples split 70/20/10 %, bit-exact
// reproducibility for a seed, input validation and an allocation-free predict().
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include "../alloc_counter.hpp"
#include "rehab/core/random.hpp"
#include "rehab/identification/crosstalk_network.hpp"

namespace id = rehab::identification;

namespace {

// A synthetic sensor error shaped like the physics: a load term (non-axial moment ~ gravity
// torque, modulated by the pose) plus mounting terms that depend on the angles only.
double true_error(const std::array<double, 5>& x) {
  const double q1 = x[0], q2 = x[1], q4 = x[3], g = x[4];
  return 0.067 * g * std::sin(q2 + 0.3) + 0.4 * std::sin(q1 - 0.5) + 0.2 * std::cos(q4);
}

struct Data {
  std::vector<std::array<double, 5>> x;
  std::vector<double> y;
};

// 414 static poses in the joint ranges, gravity torque in [-40, 40] N m, 0.05 N m noise.
Data make_data(int n = 414, double noise = 0.05) {
  rehab::core::RandomStream rs(7, 99);
  const std::array<double, 4> lo = {-0.5, 0.0, -0.8, 0.0}, hi = {1.5, 1.6, 0.8, 2.0};
  Data d;
  for (int i = 0; i < n; ++i) {
    std::array<double, 5> x{};
    for (int k = 0; k < 4; ++k) x[k] = lo[k] + (hi[k] - lo[k]) * rs.uniform();
    x[4] = 40.0 * rs.symmetric();
    d.x.push_back(x);
    d.y.push_back(true_error(x) + noise * rs.normal());
  }
  return d;
}

}  // namespace

TEST(CrosstalkNetwork, RecoversASmoothPoseAndLoadError) {
  const Data d = make_data();
  const id::TrainingResult res = id::train_crosstalk_network(d.x, d.y, {});
  const id::TrainingReport& r = res.report;
  EXPECT_EQ(r.n_train, 290);
  EXPECT_EQ(r.n_validation, 83);
  EXPECT_EQ(r.n_test, 41);
  EXPECT_EQ(r.restarts_used, 5);
  EXPECT_EQ(res.network.inputs(), 5);
  EXPECT_EQ(res.network.hidden(), 7);
  // Measured (seed 1, x86-64 GCC -O2): R train/validation/test 0.99905/0.99914/0.99897; test RMS
  // 1.356 N m before, 0.0615 N m after (the noise is 0.05 N m); restart 4 kept, best iterate at
  // LM iteration 15; about 0.25 s for the 5 restarts.
  EXPECT_GT(r.r_test, 0.95);
  EXPECT_LE(r.rms_after_test, 0.5 * r.rms_before_test);
  EXPECT_GT(r.r_train, 0.95);
  EXPECT_GT(r.r_validation, 0.95);
  // Away from the samples too: a fresh noise-free set from the same ranges (measured relative
  // RMS error 0.023, 0.029 N m).
  const Data fresh = make_data(200, 0.0);
  double se = 0.0, st = 0.0;
  for (size_t i = 0; i < fresh.x.size(); ++i) {
    const double e = fresh.y[i] - res.network.predict(fresh.x[i].data());
    se += e * e;
    st += fresh.y[i] * fresh.y[i];
  }
  EXPECT_LE(std::sqrt(se / st), 0.1);
}

TEST(CrosstalkNetwork, SameSeedSameNetwork) {
  const Data d = make_data();
  id::TrainingOptions opt;
  opt.restarts = 2;
  opt.seed = 42;
  const auto a = id::train_crosstalk_network(d.x, d.y, opt);
  const auto b = id::train_crosstalk_network(d.x, d.y, opt);
  EXPECT_EQ(a.network.parameters(), b.network.parameters());
  EXPECT_EQ(a.network.input_mean(), b.network.input_mean());
  EXPECT_EQ(a.network.input_std(), b.network.input_std());
  EXPECT_EQ(a.report.test_indices, b.report.test_indices);
  EXPECT_EQ(a.report.r_test, b.report.r_test);
  for (int i = 0; i < 20; ++i)
    EXPECT_EQ(a.network.predict(d.x[i].data()), b.network.predict(d.x[i].data()));
  // Another seed draws another split.
  opt.seed = 43;
  const auto c = id::train_crosstalk_network(d.x, d.y, opt);
  EXPECT_NE(a.report.test_indices, c.report.test_indices);
}

TEST(CrosstalkNetwork, SplitIsAPartition) {
  const Data d = make_data(100);
  id::TrainingOptions opt;
  opt.restarts = 1;
  opt.max_iterations = 5;
  const auto r = id::train_crosstalk_network(d.x, d.y, opt).report;
  std::vector<int> seen(100, 0);
  for (const auto* set : {&r.train_indices, &r.validation_indices, &r.test_indices})
    for (int i : *set) ++seen[i];
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_EQ(r.n_train + r.n_validation + r.n_test, 100);
}

TEST(CrosstalkNetwork, BadInputThrows) {
  const Data d = make_data(50);
  const id::TrainingOptions opt;
  auto train = [&](const Data& dd, const id::TrainingOptions& o) {
    return id::train_crosstalk_network(dd.x, dd.y, o);
  };
  Data mismatched = d;
  mismatched.y.pop_back();
  EXPECT_THROW(train(mismatched, opt), std::invalid_argument);
  Data nan_input = d;
  nan_input.x[3][2] = std::nan("");
  EXPECT_THROW(train(nan_input, opt), std::invalid_argument);
  Data inf_target = d;
  inf_target.y[7] = INFINITY;
  EXPECT_THROW(train(inf_target, opt), std::invalid_argument);
  EXPECT_THROW(train(make_data(19), opt), std::invalid_argument);
  id::TrainingOptions no_test;
  no_test.train_fraction = 0.7;
  no_test.validation_fraction = 0.3;
  EXPECT_THROW(train(d, no_test), std::invalid_argument);
  id::TrainingOptions bad_hidden;
  bad_hidden.hidden = 0;
  EXPECT_THROW(train(d, bad_hidden), std::invalid_argument);
  bad_hidden.hidden = id::CrosstalkNetwork::kMaxHidden + 1;
  EXPECT_THROW(train(d, bad_hidden), std::invalid_argument);
  id::TrainingOptions bad_decay;
  bad_decay.weight_decay = -1.0;
  EXPECT_THROW(train(d, bad_decay), std::invalid_argument);
  EXPECT_THROW(
      id::train_crosstalk_network(Eigen::MatrixXd::Zero(30, 9), std::vector<double>(30), opt),
      std::invalid_argument);
  EXPECT_THROW(id::CrosstalkNetwork(0, 7), std::invalid_argument);
  id::CrosstalkNetwork net;
  EXPECT_THROW(net.set_parameters(std::vector<double>(3)), std::invalid_argument);
  EXPECT_THROW(net.set_standardization({0, 0, 0, 0, 0}, {1, 1, 0, 1, 1}, 0.0, 1.0),
               std::invalid_argument);
}

TEST(CrosstalkNetwork, PredictAllocatesNothing) {
  static_assert(noexcept(std::declval<const id::CrosstalkNetwork&>().predict(nullptr)));
  const Data d = make_data(60);
  id::TrainingOptions opt;
  opt.restarts = 1;
  opt.max_iterations = 20;
  const id::CrosstalkNetwork net = id::train_crosstalk_network(d.x, d.y, opt).network;
  double sum = 0.0;
  const long n = rehab::test::count_allocations([&] {
    for (int k = 0; k < 1000; ++k) sum += net.predict(d.x[k % 60].data());
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(sum));
}
