#include "rehab/identification/crosstalk_network.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "rehab/identification/statistics.hpp"

namespace rehab::identification {
namespace {

constexpr int kMinSamples = 20;

// The logistic sigmoid 1 / (1 + exp(-a)) written as 0.5 + 0.5 tanh(a / 2): the same function,
// but bounded for any a, also in the derivative parts of ceres::Jet (1 / (1 + exp(-a)) gives
// inf / inf in the Jet for a << 0).
template <typename T>
T logistic(const T& a) {
  using std::tanh;
  return T(0.5) + T(0.5) * tanh(T(0.5) * a);
}

// The network in standardized units on the flat layout of CrosstalkNetwork::parameters().
template <typename T>
T forward(const T* p, const double* z, int n_in, int n_hid) {
  const int stride = n_in + 1;
  const T* v = p + n_hid * stride;
  T y = v[n_hid];
  for (int j = 0; j < n_hid; ++j) {
    const T* w = p + j * stride;
    T a = w[n_in];
    for (int k = 0; k < n_in; ++k) a += w[k] * z[k];
    y += v[j] * logistic(a);
  }
  return y;
}

// One training sample: standardized target minus the network output.
struct SampleResidual {
  const double* z;
  double y;
  int n_in, n_hid;
  template <typename T>
  bool operator()(T const* const* params, T* r) const {
    r[0] = T(y) - forward(params[0], z, n_in, n_hid);
    return true;
  }
};

// The L2 ridge as extra residuals sqrt(weight_decay n_train) w on the weights (not the biases).
struct RidgeResidual {
  std::vector<int> index;
  double scale;
  template <typename T>
  bool operator()(T const* const* params, T* r) const {
    for (size_t k = 0; k < index.size(); ++k) r[k] = T(scale) * params[0][index[k]];
    return true;
  }
};

// Stride of the dynamic auto-diff (derivatives per pass).
constexpr int kJetStride = 10;
using SampleCost = ceres::DynamicAutoDiffCostFunction<SampleResidual, kJetStride>;
using RidgeCost = ceres::DynamicAutoDiffCostFunction<RidgeResidual, kJetStride>;

// Uniform in [0, n) by rejection (no modulo bias), n >= 1.
uint64_t below(std::mt19937_64& g, uint64_t n) {
  const uint64_t limit = (0 - n) % n;  // 2^64 mod n
  for (;;) {
    const uint64_t r = g();
    if (r >= limit) return r % n;
  }
}
// Uniform in [0, 1).
double unit(std::mt19937_64& g) {
  return static_cast<double>(g() >> 11) * 0x1.0p-53;
}
double symmetric(std::mt19937_64& g) {
  return 2.0 * unit(g) - 1.0;
}

// Standardized samples of one set, row-major.
struct Set {
  std::vector<double> z;  // n x n_in
  std::vector<double> y;  // standardized targets
  int n = 0;
};

double rms_standardized(const std::vector<double>& p, const Set& s, int n_in, int n_hid) {
  if (s.n == 0) return 0.0;
  double sum = 0.0;
  for (int i = 0; i < s.n; ++i) {
    const double e = s.y[i] - forward(p.data(), &s.z[static_cast<size_t>(i) * n_in], n_in, n_hid);
    sum += e * e;
  }
  return std::sqrt(sum / s.n);
}

// Keeps the iterate with the lowest RMS on the monitored set; stops after `patience`
// successful steps without a new best. Needs update_state_every_iteration.
class EarlyStopping : public ceres::IterationCallback {
 public:
  EarlyStopping(const std::vector<double>* params, const Set* monitor, int n_in, int n_hid,
                int patience)
      : params_(params), monitor_(monitor), n_in_(n_in), n_hid_(n_hid), patience_(patience) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration > 0 && !s.step_is_successful) return ceres::SOLVER_CONTINUE;
    const double rms = rms_standardized(*params_, *monitor_, n_in_, n_hid_);
    if (rms < best_rms_) {
      best_rms_ = rms;
      best_ = *params_;
      best_iteration_ = s.iteration;
      since_best_ = 0;
    } else if (++since_best_ >= patience_) {
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }

  double best_rms() const { return best_rms_; }
  const std::vector<double>& best() const { return best_; }
  int best_iteration() const { return best_iteration_; }

 private:
  const std::vector<double>* params_;
  const Set* monitor_;
  int n_in_, n_hid_, patience_;
  double best_rms_ = std::numeric_limits<double>::infinity();
  std::vector<double> best_;
  int best_iteration_ = 0;
  int since_best_ = 0;
};

// Nguyen-Widrow initialization adapted to the standardized inputs and the logistic unit: each
// hidden unit's input weights have norm 2 beta / sqrt(3), beta = 0.7 H^(1/n) (a standardized
// uniform input spans about +-sqrt(3); the logistic unit is tanh(a / 2)), biases uniform in
// +-2 beta, output weights uniform in +-0.5, output bias 0.
void initialize(std::vector<double>& p, int n_in, int n_hid, std::mt19937_64& g) {
  const double beta = 0.7 * std::pow(static_cast<double>(n_hid), 1.0 / n_in);
  const int stride = n_in + 1;
  for (int j = 0; j < n_hid; ++j) {
    double* w = &p[static_cast<size_t>(j) * stride];
    double norm = 0.0;
    for (int k = 0; k < n_in; ++k) {
      w[k] = symmetric(g);
      norm += w[k] * w[k];
    }
    norm = std::sqrt(norm);
    const double scale = norm > 1e-12 ? 2.0 * beta / (std::sqrt(3.0) * norm) : 0.0;
    for (int k = 0; k < n_in; ++k) w[k] *= scale;
    w[n_in] = 2.0 * beta * symmetric(g);
  }
  double* v = &p[static_cast<size_t>(n_hid) * stride];
  for (int j = 0; j < n_hid; ++j) v[j] = 0.5 * symmetric(g);
  v[n_hid] = 0.0;
}

// Pearson R, NaN where it is undefined.
double safe_r(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  try {
    return pearson_r(a, b);
  } catch (const std::invalid_argument&) {
    return std::numeric_limits<double>::quiet_NaN();
  }
}

double rms(const std::vector<double>& e) {
  if (e.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0.0;
  for (double x : e) s += x * x;
  return std::sqrt(s / static_cast<double>(e.size()));
}

void fail(const std::string& what) {
  throw std::invalid_argument("train_crosstalk_network: " + what);
}

}  // namespace

CrosstalkNetwork::CrosstalkNetwork(int inputs, int hidden) : inputs_(inputs), hidden_(hidden) {
  if (inputs < 1 || inputs > kMaxInputs || hidden < 1 || hidden > kMaxHidden)
    throw std::invalid_argument("CrosstalkNetwork: sizes out of range");
  x_inv_std_.fill(1.0);
}

double CrosstalkNetwork::predict(const double* x) const noexcept {
  std::array<double, kMaxInputs> z;
  for (int k = 0; k < inputs_; ++k) z[k] = (x[k] - x_mean_[k]) * x_inv_std_[k];
  return y_std_ * forward(p_.data(), z.data(), inputs_, hidden_) + y_mean_;
}

std::vector<double> CrosstalkNetwork::parameters() const {
  return std::vector<double>(p_.begin(), p_.begin() + num_parameters());
}

void CrosstalkNetwork::set_parameters(const std::vector<double>& p) {
  if (static_cast<int>(p.size()) != num_parameters())
    throw std::invalid_argument("CrosstalkNetwork::set_parameters: wrong size");
  for (double v : p)
    if (!std::isfinite(v))
      throw std::invalid_argument("CrosstalkNetwork::set_parameters: non-finite value");
  std::copy(p.begin(), p.end(), p_.begin());
}

void CrosstalkNetwork::set_standardization(const std::vector<double>& input_mean,
                                           const std::vector<double>& input_std, double output_mean,
                                           double output_std) {
  if (static_cast<int>(input_mean.size()) != inputs_ ||
      static_cast<int>(input_std.size()) != inputs_)
    throw std::invalid_argument("CrosstalkNetwork::set_standardization: wrong size");
  auto good_std = [](double s) { return std::isfinite(s) && s > 0.0; };
  for (int k = 0; k < inputs_; ++k)
    if (!std::isfinite(input_mean[k]) || !good_std(input_std[k]))
      throw std::invalid_argument("CrosstalkNetwork::set_standardization: bad input scaling");
  if (!std::isfinite(output_mean) || !good_std(output_std))
    throw std::invalid_argument("CrosstalkNetwork::set_standardization: bad output scaling");
  for (int k = 0; k < inputs_; ++k) {
    x_mean_[k] = input_mean[k];
    x_inv_std_[k] = 1.0 / input_std[k];
  }
  y_mean_ = output_mean;
  y_std_ = output_std;
}

std::vector<double> CrosstalkNetwork::input_mean() const {
  return std::vector<double>(x_mean_.begin(), x_mean_.begin() + inputs_);
}

std::vector<double> CrosstalkNetwork::input_std() const {
  std::vector<double> s(inputs_);
  for (int k = 0; k < inputs_; ++k) s[k] = 1.0 / x_inv_std_[k];
  return s;
}

TrainingResult train_crosstalk_network(const Eigen::MatrixXd& inputs,
                                       const std::vector<double>& targets,
                                       const TrainingOptions& opt) {
  const int n = static_cast<int>(inputs.rows());
  const int n_in = static_cast<int>(inputs.cols());
  if (static_cast<size_t>(n) != targets.size()) fail("inputs and targets differ in length");
  if (n_in < 1 || n_in > CrosstalkNetwork::kMaxInputs) fail("number of inputs out of range");
  if (n < kMinSamples) fail("fewer than 20 samples");
  if (!inputs.allFinite()) fail("non-finite input");
  for (double t : targets)
    if (!std::isfinite(t)) fail("non-finite target");
  if (opt.hidden < 1 || opt.hidden > CrosstalkNetwork::kMaxHidden) fail("hidden out of range");
  if (opt.restarts < 1 || opt.max_iterations < 1 || opt.validation_patience < 1)
    fail("restarts, max_iterations and validation_patience must be >= 1");
  if (!std::isfinite(opt.weight_decay) || opt.weight_decay < 0.0) fail("weight_decay < 0");
  if (!(opt.train_fraction > 0.0 && opt.train_fraction < 1.0) ||
      !(opt.validation_fraction >= 0.0 && opt.validation_fraction < 1.0))
    fail("fractions out of range");
  const int n_train = static_cast<int>(std::lround(opt.train_fraction * n));
  const int n_val = static_cast<int>(std::lround(opt.validation_fraction * n));
  const int n_test = n - n_train - n_val;
  if (n_test < 1) fail("the fractions leave no test sample");
  if (n_train < 2) fail("the fractions leave fewer than 2 training samples");
  const int n_hid = opt.hidden;

  // Split: Fisher-Yates on 0..n-1 with the seeded engine.
  std::mt19937_64 rng(opt.seed);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  for (int i = n - 1; i > 0; --i)
    std::swap(order[i], order[below(rng, static_cast<uint64_t>(i) + 1)]);
  TrainingReport rep;
  rep.n_train = n_train;
  rep.n_validation = n_val;
  rep.n_test = n_test;
  rep.train_indices.assign(order.begin(), order.begin() + n_train);
  rep.validation_indices.assign(order.begin() + n_train, order.begin() + n_train + n_val);
  rep.test_indices.assign(order.begin() + n_train + n_val, order.end());

  // Standardization from the training set (sample std; a constant column keeps scale 1).
  std::vector<double> mean(n_in, 0.0), sd(n_in, 0.0);
  double y_mean = 0.0, y_sd = 0.0;
  for (int i : rep.train_indices) {
    for (int k = 0; k < n_in; ++k) mean[k] += inputs(i, k);
    y_mean += targets[i];
  }
  for (int k = 0; k < n_in; ++k) mean[k] /= n_train;
  y_mean /= n_train;
  for (int i : rep.train_indices) {
    for (int k = 0; k < n_in; ++k) sd[k] += (inputs(i, k) - mean[k]) * (inputs(i, k) - mean[k]);
    y_sd += (targets[i] - y_mean) * (targets[i] - y_mean);
  }
  auto finish_sd = [&](double ss, double m) {
    const double s = std::sqrt(ss / (n_train - 1));
    return s > 1e-12 * std::max(1.0, std::abs(m)) ? s : 1.0;
  };
  for (int k = 0; k < n_in; ++k) sd[k] = finish_sd(sd[k], mean[k]);
  y_sd = finish_sd(y_sd, y_mean);

  auto make_set = [&](const std::vector<int>& idx) {
    Set s;
    s.n = static_cast<int>(idx.size());
    s.z.reserve(idx.size() * n_in);
    for (int i : idx) {
      for (int k = 0; k < n_in; ++k) s.z.push_back((inputs(i, k) - mean[k]) / sd[k]);
      s.y.push_back((targets[i] - y_mean) / y_sd);
    }
    return s;
  };
  const Set train = make_set(rep.train_indices);
  const Set val = make_set(rep.validation_indices);
  // Without a validation set the restarts are ranked by training RMS and run to convergence.
  const Set& monitor = n_val > 0 ? val : train;
  const int patience = n_val > 0 ? opt.validation_patience : opt.max_iterations + 1;

  const int n_par = CrosstalkNetwork::parameter_count(n_in, n_hid);
  std::vector<int> weight_index;
  for (int j = 0; j < n_hid; ++j)
    for (int k = 0; k < n_in; ++k) weight_index.push_back(j * (n_in + 1) + k);
  for (int j = 0; j < n_hid; ++j) weight_index.push_back(n_hid * (n_in + 1) + j);

  std::vector<double> best_p;
  double best_rms = std::numeric_limits<double>::infinity();
  for (int restart = 0; restart < opt.restarts; ++restart) {
    std::vector<double> p(n_par, 0.0);
    initialize(p, n_in, n_hid, rng);

    ceres::Problem problem;
    for (int i = 0; i < train.n; ++i) {
      auto* cost = new SampleCost(
          new SampleResidual{&train.z[static_cast<size_t>(i) * n_in], train.y[i], n_in, n_hid});
      cost->AddParameterBlock(n_par);
      cost->SetNumResiduals(1);
      problem.AddResidualBlock(cost, nullptr, p.data());
    }
    if (opt.weight_decay > 0.0) {
      auto* ridge =
          new RidgeCost(new RidgeResidual{weight_index, std::sqrt(opt.weight_decay * n_train)});
      ridge->AddParameterBlock(n_par);
      ridge->SetNumResiduals(static_cast<int>(weight_index.size()));
      problem.AddResidualBlock(ridge, nullptr, p.data());
    }
    EarlyStopping stop(&p, &monitor, n_in, n_hid, patience);
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = opt.max_iterations;
    so.function_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    so.parameter_tolerance = 1e-10;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.update_state_every_iteration = true;
    so.callbacks.push_back(&stop);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);

    // A failed solve still leaves the best iterate seen by the callback (at least the start).
    const double r =
        stop.best().empty() ? rms_standardized(p, monitor, n_in, n_hid) : stop.best_rms();
    rep.restart_validation_rms.push_back(r * y_sd);
    ++rep.restarts_used;
    if (r < best_rms) {
      best_rms = r;
      best_p = stop.best().empty() ? p : stop.best();
      rep.best_restart = restart;
      rep.iterations = stop.best().empty() ? summary.num_successful_steps : stop.best_iteration();
    }
  }
  if (best_p.empty()) throw std::runtime_error("train_crosstalk_network: no finite fit");

  TrainingResult out{CrosstalkNetwork(n_in, n_hid), std::move(rep)};
  out.network.set_standardization(mean, sd, y_mean, y_sd);
  out.network.set_parameters(best_p);

  // Report in raw units through predict().
  auto evaluate = [&](const std::vector<int>& idx, double* r_out, double* rms_out,
                      double* rms_raw) {
    std::vector<double> pred, tgt, err;
    std::array<double, CrosstalkNetwork::kMaxInputs> x{};
    for (int i : idx) {
      for (int k = 0; k < n_in; ++k) x[k] = inputs(i, k);
      pred.push_back(out.network.predict(x.data()));
      tgt.push_back(targets[i]);
      err.push_back(tgt.back() - pred.back());
    }
    *r_out = safe_r(pred, tgt);
    *rms_out = rms(err);
    if (rms_raw) *rms_raw = rms(tgt);
  };
  TrainingReport& r = out.report;
  evaluate(r.train_indices, &r.r_train, &r.rms_train, nullptr);
  evaluate(r.validation_indices, &r.r_validation, &r.rms_validation, nullptr);
  evaluate(r.test_indices, &r.r_test, &r.rms_after_test, &r.rms_before_test);
  return out;
}

TrainingResult train_crosstalk_network(const std::vector<std::array<double, 5>>& inputs,
                                       const std::vector<double>& targets,
                                       const TrainingOptions& options) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(inputs.size()), 5);
  for (size_t i = 0; i < inputs.size(); ++i)
    for (int k = 0; k < 5; ++k) m(static_cast<Eigen::Index>(i), k) = inputs[i][k];
  return train_crosstalk_network(m, targets, options);
}

}  // namespace rehab::identification
