// Neural compensation of a joint torque sensor's pose- and load-dependent error (Rehab-Exos
// sec. II-B): a strain-gauge sensor reads tau_s_hat = k_v v + delta_tau, where
// delta_tau comes from the mounting misalignment (a function of the pose) and from non-axial
// moments (a function of the load). Per joint, a one-hidden-layer perceptron maps the 4 joint
// angles and the model's gravity torque on that joint to the residual target
//   delta_tau_hat = G_i(theta_m) - k_v v
// measured in static poses; the compensated reading is tau_s_bar = k_v v + delta_tau(theta, G_i).
// The paper uses 7 logistic-sigmoid hidden units, 414 static poses split 70/20/10 % into
// training, validation and test sets, and reports the regression R of network output against
// the test targets. Here: logistic sigmoid hidden units, a linear output, inputs and output
// standardized with the training set's mean and standard deviation, weights fitted by
// Levenberg-Marquardt (Ceres) with a small L2 ridge, several random restarts and early stopping
// on the validation RMS. Training is analysis code; CrosstalkNetwork::predict is real-time safe
// (no heap allocation, no throw). No consumer wired yet.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace rehab::identification {

/// inputs x hidden logistic-sigmoid units x 1 linear output, with internal standardization:
///   z_k = (x_k - mu_k) / s_k,  h_j = 1 / (1 + exp(-(W_j . z + b_j))),  y = s_y (v . h + c) + mu_y.
/// Storage is inline (fixed maximum sizes), so copies and predict() never touch the heap.
class CrosstalkNetwork {
 public:
  static constexpr int kMaxInputs = 8;
  static constexpr int kMaxHidden = 32;
  /// Weights and biases of an inputs x hidden x 1 network.
  static constexpr int parameter_count(int inputs, int hidden) { return hidden * (inputs + 2) + 1; }
  static constexpr int kMaxParameters = kMaxHidden * (kMaxInputs + 2) + 1;

  /// 5 inputs (4 joint angles, the joint's gravity torque), 7 hidden units, all weights zero.
  CrosstalkNetwork() : CrosstalkNetwork(5, 7) {}
  /// Zero weights, identity standardization. Throws std::invalid_argument unless
  /// 1 <= inputs <= kMaxInputs and 1 <= hidden <= kMaxHidden.
  CrosstalkNetwork(int inputs, int hidden);

  int inputs() const { return inputs_; }
  int hidden() const { return hidden_; }
  int num_parameters() const { return parameter_count(inputs_, hidden_); }

  /// The network output delta_tau [N m] for x[0 .. inputs()-1] (raw units: rad, N m). No heap
  /// allocation, no throw; a non-finite input gives a non-finite output.
  double predict(const double* x) const noexcept;

  /// Flat parameters, in standardized units: for each hidden unit j its inputs() input weights
  /// then its bias b_j; then the hidden() output weights v_j; last the output bias c.
  std::vector<double> parameters() const;
  /// Throws std::invalid_argument on a wrong size or a non-finite value.
  void set_parameters(const std::vector<double>& p);

  /// Input means and standard deviations (size inputs(), std > 0) and the output's.
  /// Throws std::invalid_argument on a wrong size, a non-finite value or a std <= 0.
  void set_standardization(const std::vector<double>& input_mean,
                           const std::vector<double>& input_std, double output_mean,
                           double output_std);
  std::vector<double> input_mean() const;
  std::vector<double> input_std() const;
  double output_mean() const { return y_mean_; }
  double output_std() const { return y_std_; }

 private:
  int inputs_ = 5, hidden_ = 7;
  std::array<double, kMaxParameters> p_{};
  std::array<double, kMaxInputs> x_mean_{}, x_inv_std_{};
  double y_mean_ = 0.0, y_std_ = 1.0;
};

struct TrainingOptions {
  /// Hidden units (the paper: 7), at most CrosstalkNetwork::kMaxHidden.
  int hidden = 7;
  /// Random initializations; the one with the lowest validation RMS is kept.
  int restarts = 5;
  /// Levenberg-Marquardt iterations per restart.
  int max_iterations = 200;
  /// L2 ridge on the weights (not the biases), in standardized units: the cost is
  /// sum_i e_i^2 + weight_decay * n_train * sum w^2, i.e. mean squared error + weight_decay |w|^2.
  double weight_decay = 1e-4;
  /// Drives the split shuffle and the initial weights.
  uint64_t seed = 1;
  /// Shares of the samples for training and validation; the test set is the rest.
  double train_fraction = 0.7, validation_fraction = 0.2;
  /// Early stopping: a restart stops after this many successful steps without a new lowest
  /// validation RMS and returns to its best iterate (only with a validation set).
  int validation_patience = 6;
};

struct TrainingReport {
  int n_train = 0, n_validation = 0, n_test = 0;
  /// Pearson R of network output against targets per set (NaN when undefined: fewer than 2
  /// samples or constant data).
  double r_train = 0.0, r_validation = 0.0, r_test = 0.0;
  /// RMS of target - prediction [N m] (NaN for an empty set).
  double rms_train = 0.0, rms_validation = 0.0;
  /// RMS of the raw residual target (no compensation) and of target - prediction on the test
  /// set [N m].
  double rms_before_test = 0.0, rms_after_test = 0.0;
  int restarts_used = 0;  ///< restarts run
  int best_restart = 0;   ///< index of the kept one
  int iterations = 0;     ///< LM iteration of the kept restart's best iterate
  /// Per restart, its lowest validation RMS [N m] (training RMS without a validation set).
  std::vector<double> restart_validation_rms;
  /// Row indices of the input matrix in each set (in shuffled order).
  std::vector<int> train_indices, validation_indices, test_indices;
};

struct TrainingResult {
  CrosstalkNetwork network;
  TrainingReport report;
};

/// Trains on rows of `inputs` (n x inputs, 1 <= inputs <= kMaxInputs) against `targets` (n).
/// The split is a Fisher-Yates shuffle driven by std::mt19937_64(seed) (implemented here, so
/// it does not depend on the standard library); n_train = round(train_fraction n),
/// n_validation = round(validation_fraction n), n_test = the rest. Deterministic for a seed.
/// Throws std::invalid_argument on mismatched sizes, non-finite data, fewer than 20 samples,
/// bad options, or a split that leaves no test sample or fewer than 2 training samples.
TrainingResult train_crosstalk_network(const Eigen::MatrixXd& inputs,
                                       const std::vector<double>& targets,
                                       const TrainingOptions& options = {});
/// The paper's layout: rows (q1, q2, q3, q4, G_i).
TrainingResult train_crosstalk_network(const std::vector<std::array<double, 5>>& inputs,
                                       const std::vector<double>& targets,
                                       const TrainingOptions& options = {});

}  // namespace rehab::identification
