// Steady-state Kalman filters for elastic joints with a torque sensor (Rehab-Exos sec. III-B1 and
// sec. IV-A). Three layers:
//  - design-time tools (dynamic size, allocate, throw on bad input): discretize() turns the
//    continuous model x' = A x + B u + G v, E[v v'] = Qc delta(t) into its exact zero-order-hold
//    discretization x+ = Ad x + Bd u + w, E[w w'] = Qd, with Van Loan's block exponentials
//      exp([A B; 0 0] dt) = [Ad Bd; 0 I]
//      exp([-A G Qc G'; 0 A'] dt) = [. F12; 0 F22],  Ad = F22', Qd = F22' F12;
//    steady_state_kalman_gain() solves the filter DARE for the a-priori covariance
//      P = Ad P Ad' - Ad P C' (C P C' + R)^-1 C P Ad' + Qd
//    by the structured doubling algorithm (Chu, Fan, Lin 2005; quadratic convergence, no
//    eigen-decomposition) and returns P with the measurement-update gain K = P C'(C P C' + R)^-1.
//  - ElasticJointKalman: the per-joint six-state meta-system of Rehab-Exos eq. (19)-(20), the
//    torque estimate fed back by the full-state torque controller (JTFC1, eq. 23).
//  - MotorAccelerationObserver: the triple-integrator observer of Rehab-Exos eq. (15)-(17) fed
//    with the encoder and the motor-side model acceleration of eq. (13).
// Both filters compute Ad, Bd and the steady-state gain once at construction; update() is then a
// fixed-size predict + correct: no allocation, no throw. A non-finite input leaves the state
// untouched and update() returns false (the tick is reported, not hidden in a NaN state).
//
// Sign convention, used by both filters: tau_s = k_t (theta - theta_m) (Rehab-Exos eq. 11), the
// elastic torque the transmission applies ON the motor (positive when the link leads the motor).
// The motor side then reads (eq. 33, per joint, motor quantities reflected to the link side)
//   I_m theta_m'' + b_m theta_m' = tau_s + (c_t / k_t) tau_s' + tau_m + tau_d
// and the link side I_l theta'' = tau_l - tau_s - (c_t / k_t) tau_s' (eq. 7 rewritten). In eq.
// (13) the paper writes the motor's net torque as tau_m - tau_s with tau_s the torque passed to
// the link, i.e. minus ours: here eq. (13) is used as tau_m + tau_s.
#pragma once

#include <Eigen/Core>
#include <limits>

namespace rehab::estimation {

/// Value of a parameter field that was not set (every field of the parameter structs below
/// must be set; a NaN is refused at construction).
inline constexpr double kUnsetParam = std::numeric_limits<double>::quiet_NaN();

/// Zero-order-hold discretization of x' = A x + B u + G v (Van Loan).
struct Discretization {
  Eigen::MatrixXd Ad;  ///< exp(A dt) (n x n)
  Eigen::MatrixXd Bd;  ///< int_0^dt exp(A s) ds B (n x m)
  Eigen::MatrixXd Qd;  ///< int_0^dt exp(A s) G Qc G' exp(A' s) ds (n x n), symmetric
};

/// A: (n x n), B: (n x m, m >= 0), G: (n x p), Qc: (p x p) symmetric positive semi-definite
/// spectral density of v, dt > 0 [s]. Throws std::invalid_argument on bad sizes, non-finite
/// entries, a non-symmetric or indefinite Qc, or dt <= 0.
Discretization discretize(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                          const Eigen::MatrixXd& G, const Eigen::MatrixXd& Qc, double dt);

/// Steady state of the Kalman filter x+ = Ad x + w (cov Qd), y = C x + e (cov R).
struct SteadyStateKalman {
  Eigen::MatrixXd P;   ///< a-priori (predicted) error covariance, the DARE solution (n x n)
  Eigen::MatrixXd K;   ///< measurement-update gain P C' (C P C' + R)^-1 (n x r)
  int iterations = 0;  ///< doubling steps used
};

/// Ad: (n x n), C: (r x n), Qd: (n x n) symmetric positive semi-definite, R: (r x r) symmetric
/// positive definite. Throws std::invalid_argument on bad sizes, non-finite entries, a
/// non-symmetric / indefinite Qd or a non-symmetric / non-positive-definite R;
/// std::runtime_error if the doubling does not converge in `max_iterations` (e.g. a mode that C
/// does not see and that does not decay: no stabilizing solution exists).
SteadyStateKalman steady_state_kalman_gain(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& C,
                                           const Eigen::MatrixXd& Qd, const Eigen::MatrixXd& R,
                                           int max_iterations = 100);

/// max |Ad P Ad' - Ad P C' (C P C' + R)^-1 C P Ad' + Qd - P| (the DARE residual of P). Throws
/// std::invalid_argument on bad sizes.
double riccati_residual(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& C,
                        const Eigen::MatrixXd& Qd, const Eigen::MatrixXd& R,
                        const Eigen::MatrixXd& P);

/// Parameters of one elastic joint (Rehab-Exos eq. 7 and eq. 19-20), link-side units. Every
/// field must be set (NaN: not set); the constructor refuses a missing or out-of-range value.
struct ElasticJointParams {
  double k_t = kUnsetParam;      ///< transmission + sensor stiffness [N m/rad], > 0
  double c_t = kUnsetParam;      ///< transmission damping [N m s/rad], >= 0
  double I_m = kUnsetParam;      ///< motor inertia reflected to the link [kg m^2], > 0
  double I_l = kUnsetParam;      ///< (average) link inertia [kg m^2], > 0
  double b_m = kUnsetParam;      ///< motor viscous friction [N m s/rad], >= 0
  double V_l = kUnsetParam;      ///< spectral density of v_l (tau_l' = v_l) [(N m)^2 / s], > 0
  double V_d = kUnsetParam;      ///< spectral density of v_d (tau_d' = v_d) [(N m)^2 / s], > 0
  double W_tau = kUnsetParam;    ///< variance of the torque-sensor reading [(N m)^2], > 0
  double W_theta = kUnsetParam;  ///< variance of the motor-position reading [rad^2], > 0
  double dt = kUnsetParam;       ///< sample period [s], > 0
};

/// Six-state Kalman filter of one elastic joint (Rehab-Exos eq. 19-20). Meta-state
///   x = [tau_s', tau_s, theta_m', theta_m, tau_l, tau_d]
/// (sign convention: file header), input u = tau_m, measurements y = [tau_s, theta_m].
/// Continuous model, from eq. (7) with tau_s = k_t (theta - theta_m) and 1/I_i = 1/I_l + 1/I_m
/// (eq. 37); the first and third rows are eq. (8)/(12) and eq. (33):
///   tau_s''   = -(c_t/I_i) tau_s' - (k_t/I_i) tau_s + (k_t b_m/I_m) theta_m' + (k_t/I_l) tau_l
///               - (k_t/I_m) (tau_m + tau_d)
///   theta_m'' = [(c_t/k_t) tau_s' + tau_s - b_m theta_m' + tau_d + tau_m] / I_m
///   tau_l' = v_l, tau_d' = v_d (Wiener processes)
/// This is eq. (20)'s A_i and B_i rebuilt from eq. (7). The printed Gamma and C of eq. (20) are
/// garbled (Gamma places the noises on the theta_m and tau_d rows, C is printed transposed): here
/// Gamma puts v_l on the tau_l row and v_d on the tau_d row, and C picks tau_s and theta_m.
/// Per tick (period dt): x- = Ad x+ + Bd tau_m;  x+ = x- + K (y - C x-), K the steady-state gain.
class ElasticJointKalman {
 public:
  static constexpr int kStates = 6;
  static constexpr int kOutputs = 2;
  /// Indices into state().
  enum Index : int {
    kTorqueRate = 0,
    kTorque = 1,
    kMotorVelocity = 2,
    kMotorPosition = 3,
    kLinkTorque = 4,
    kDisturbance = 5
  };
  using State = Eigen::Matrix<double, kStates, 1>;
  using StateMatrix = Eigen::Matrix<double, kStates, kStates>;
  using Gain = Eigen::Matrix<double, kStates, kOutputs>;

  /// Discretizes the model and solves the DARE (design time: allocates, may throw
  /// std::invalid_argument naming the bad field, or std::runtime_error from the DARE). The
  /// state starts at reset(0, 0).
  explicit ElasticJointKalman(const ElasticJointParams& p);

  /// Link at rest: tau_s = tau_s0, theta_m = theta_m0, tau_l = tau_s0 (the link's static
  /// balance), rates and tau_d zero.
  void reset(double tau_s0, double theta_m0) noexcept;

  /// One tick. tau_m: the motor torque [N m] (link side) held over the period that ends with
  /// these measurements (the command sent at the previous tick); tau_s_measured [N m] and
  /// theta_m_measured [rad, link side]: this tick's readings. Returns false (state unchanged)
  /// if an input is not finite. Real-time safe.
  bool update(double tau_m, double tau_s_measured, double theta_m_measured) noexcept;

  const State& state() const { return x_; }
  double torque() const { return x_[kTorque]; }                   ///< tau_s^ [N m]
  double torque_rate() const { return x_[kTorqueRate]; }          ///< tau_s'^ [N m/s]
  double motor_velocity() const { return x_[kMotorVelocity]; }    ///< theta_m'^ [rad/s]
  double motor_position() const { return x_[kMotorPosition]; }    ///< theta_m^ [rad]
  double link_torque() const { return x_[kLinkTorque]; }          ///< tau_l^ [N m]
  double disturbance_torque() const { return x_[kDisturbance]; }  ///< tau_d^ [N m]

  /// Continuous model (eq. 19-20 as rebuilt above) and its discretization.
  const StateMatrix& A() const { return A_; }
  const State& B() const { return B_; }
  const StateMatrix& Ad() const { return Ad_; }
  const State& Bd() const { return Bd_; }
  const StateMatrix& Qd() const { return Qd_; }
  const Eigen::Matrix<double, kOutputs, kStates>& C() const { return C_; }
  const Eigen::Matrix2d& R() const { return R_; }
  /// Steady-state a-priori covariance (DARE solution) and measurement-update gain.
  const StateMatrix& P() const { return P_; }
  const Gain& K() const { return K_; }
  const ElasticJointParams& params() const { return p_; }

 private:
  ElasticJointParams p_;
  StateMatrix A_, Ad_, Qd_, P_;
  State B_, Bd_, x_;
  Eigen::Matrix<double, kOutputs, kStates> C_;
  Eigen::Matrix2d R_;
  Gain K_;
};

/// Parameters of the motor acceleration observer (Rehab-Exos eq. 13, 15-17), link-side units.
/// Every field must be set (NaN: not set).
struct MotorAccelerationParams {
  double J_m = kUnsetParam;               ///< motor inertia (link side) [kg m^2], > 0
  double c_m = kUnsetParam;               ///< motor viscous friction [N m s/rad], >= 0
  double tau_A = kUnsetParam;             ///< static friction band of eq. (13) [N m], >= 0
  double jerk_psd = kUnsetParam;          ///< spectral density of d (jerk) [rad^2/s^5], > 0
  double encoder_variance = kUnsetParam;  ///< theta_m reading [rad^2], > 0
  /// Variance of the eq. (13) acceleration as a measurement [(rad/s^2)^2], > 0: torque-sensor
  /// noise / J_m^2 plus the model's error (friction, inertia).
  double model_accel_variance = kUnsetParam;
  double dt = kUnsetParam;  ///< sample period [s], > 0
};

/// Kalman observer of the motor acceleration (Rehab-Exos eq. 15-17): x = [theta_m, theta_m',
/// theta_m''], x' = A x + Gamma d with A the triple integrator and d the jerk (white, density
/// jerk_psd), y = [theta_m encoder, a_model] with eq. (13) in this file's sign convention:
///   a_model = 0                                  if |tau_m + tau_s| < tau_A (static friction)
///   a_model = (tau_m + tau_s - c_m theta_m'^) / J_m   otherwise
/// where theta_m'^ is the predicted velocity. Eq. (17) is the continuous form; here it runs as
/// its discrete steady-state Kalman filter (Van Loan discretization, DARE gain): per tick
/// x- = Ad x+, x+ = x- + L (y - C x-).
class MotorAccelerationObserver {
 public:
  using State = Eigen::Vector3d;
  using Gain = Eigen::Matrix<double, 3, 2>;

  /// Design time: allocates, throws std::invalid_argument naming a bad field.
  explicit MotorAccelerationObserver(const MotorAccelerationParams& p);

  /// At rest at theta_m0 [rad].
  void reset(double theta_m0) noexcept;

  /// One tick. tau_m [N m]: motor torque acting at the time of these readings; tau_s [N m]: the
  /// elastic torque on the motor (file header; pass the torque-sensor reading or the
  /// ElasticJointKalman estimate); theta_m [rad]: the encoder. Returns false (state unchanged)
  /// on a non-finite input. Real-time safe.
  bool update(double tau_m, double tau_s, double theta_m) noexcept;

  const State& state() const { return x_; }
  double position() const { return x_[0]; }      ///< theta_m^ [rad]
  double velocity() const { return x_[1]; }      ///< theta_m'^ [rad/s]
  double acceleration() const { return x_[2]; }  ///< theta_m''^ [rad/s^2]
  /// The eq. (13) acceleration of the last tick [rad/s^2].
  double model_acceleration() const { return a_model_; }

  const Eigen::Matrix3d& Ad() const { return Ad_; }
  const Eigen::Matrix3d& Qd() const { return Qd_; }
  const Eigen::Matrix<double, 2, 3>& C() const { return C_; }
  const Eigen::Matrix2d& R() const { return R_; }
  const Eigen::Matrix3d& P() const { return P_; }
  const Gain& L() const { return L_; }
  const MotorAccelerationParams& params() const { return p_; }

 private:
  MotorAccelerationParams p_;
  Eigen::Matrix3d Ad_, Qd_, P_;
  Eigen::Matrix<double, 2, 3> C_;
  Eigen::Matrix2d R_;
  Gain L_;
  State x_;
  double a_model_ = 0.0;
};

}  // namespace rehab::estimation
