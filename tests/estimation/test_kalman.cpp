// The steady-state Kalman tools and the Rehab-Exos filters (sec. III-B1 eq. 13, 15-17; sec. IV-A
// eq. 19-20) against independent references: closed-form discretizations and scalar DARE
// solutions, the Riccati recursion iterated to its fixed point, the meta-state model rebuilt by a
// change of coordinates from the two-mass model eq. (7), and an inline simulation of the true
// two-mass joint (RK4 at a tenth of the filter period) with a noisy, quantized torque sensor and
// encoder. Deterministic (fixed seeds).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "../alloc_counter.hpp"
#include "../test_util.hpp"
#include "rehab/estimation/kalman.hpp"

using Eigen::MatrixXd;
using rehab::kPi;
using rehab::estimation::discretize;
using rehab::estimation::ElasticJointKalman;
using rehab::estimation::ElasticJointParams;
using rehab::estimation::MotorAccelerationObserver;
using rehab::estimation::MotorAccelerationParams;
using rehab::estimation::riccati_residual;
using rehab::estimation::steady_state_kalman_gain;
using rehab::test::all_near;
using rehab::test::near;

namespace {

constexpr double kDt = 0.5e-3;                                  // 2 kHz (Rehab-Exos sec. II-C)
constexpr double kTorqueLsb = 300.0 / 16384.0;                  // 14-bit ADC over +-150 N m
constexpr double kEncoderLsb = 2.0 * kPi / (131072.0 * 100.0);  // 2^17 counts/rev, 100:1
constexpr double kTorqueNoise = 0.05;                           // sensor noise std [N m]

/// Rehab-Exos joint 1: k_t, c_t (sec. III-A), I_l (Table V), I_m (sec. III-A). b_m is not given
/// in the paper: 3 N m s/rad.
struct Joint {
  double k = 11380.0, c = 11.8, Im = 3.742, Il = 0.9639, bm = 3.0;
};

/// The filter's noise model. Measurement variances from the sensors: W_tau = sensor noise plus
/// uniform quantization, 0.05^2 + lsb^2/12 [(N m)^2]; W_theta = encoder quantization lsb^2/12
/// [rad^2]. Process densities (tuning): V_l = 10 (N m)^2/s, V_d = 1 (N m)^2/s. A sweep of V_l
/// (V_d = 1 or 10) on the two runs below, as torque RMS of the multisine run (settling, tau_l
/// RMS noise of the step run): V_l = 0.1: 0.049 N m (the slow human torque is no longer
/// followed); 1: 0.0232 (77 ms, 0.035 N m); 10: 0.0231 (74 ms, 0.094 N m); 100: 0.0275 (118 ms,
/// 0.25 N m); ~1e4: ~0.037 (the raw reading passes through). V_l = 10 keeps a decade of margin
/// from the low end, where the filter stops following the wearer. (A white rate of density V
/// over a band B has variance 2 V B: V_l = 10 is a torque rate of ~4.5 N m/s RMS within 1 Hz;
/// the encoder makes the link's acceleration, hence tau_l, observable enough that faster
/// changes are followed too.)
constexpr double kVl = 10.0, kVd = 1.0;
ElasticJointParams filter_params(const Joint& j) {
  ElasticJointParams p;
  p.k_t = j.k;
  p.c_t = j.c;
  p.I_m = j.Im;
  p.I_l = j.Il;
  p.b_m = j.bm;
  p.V_l = kVl;
  p.V_d = kVd;
  p.W_tau = kTorqueNoise * kTorqueNoise + kTorqueLsb * kTorqueLsb / 12.0;
  p.W_theta = kEncoderLsb * kEncoderLsb / 12.0;
  p.dt = kDt;
  return p;
}

double quantize(double v, double lsb) {
  return lsb * std::round(v / lsb);
}

/// The true joint of eq. (7): z = [theta_m, theta_m', theta, theta'], integrated by RK4 with
/// tau_m held over each filter period; tau_l(t) and tau_d(z) evaluated at every stage.
class TwoMassJoint {
 public:
  explicit TwoMassJoint(const Joint& j) : j_(j) {}

  template <typename TauL, typename TauD>
  void advance(double tau_m, const TauL& tau_l, const TauD& tau_d, double period, int substeps) {
    const double h = period / substeps;
    auto f = [&](double t, const Eigen::Vector4d& z) {
      const double elastic = j_.k * (z[2] - z[0]) + j_.c * (z[3] - z[1]);  // on the motor
      Eigen::Vector4d d;
      d << z[1], (tau_m + tau_d(z) + elastic - j_.bm * z[1]) / j_.Im, z[3],
          (tau_l(t) - elastic) / j_.Il;
      return d;
    };
    for (int s = 0; s < substeps; ++s) {
      const Eigen::Vector4d k1 = f(t_, z_);
      const Eigen::Vector4d k2 = f(t_ + h / 2, z_ + h / 2 * k1);
      const Eigen::Vector4d k3 = f(t_ + h / 2, z_ + h / 2 * k2);
      const Eigen::Vector4d k4 = f(t_ + h, z_ + h * k3);
      z_ += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t_ += h;
    }
  }
  double time() const { return t_; }
  double motor_position() const { return z_[0]; }
  double sensor_torque() const { return j_.k * (z_[2] - z_[0]); }  // tau_s = k_t (theta - theta_m)

 private:
  Joint j_;
  Eigen::Vector4d z_ = Eigen::Vector4d::Zero();
  double t_ = 0.0;
};

/// Reading of the torque sensor: noise, 14-bit quantization, +-150 N m range.
struct TorqueSensor {
  std::mt19937_64 rng{20240611};
  std::normal_distribution<double> noise{0.0, kTorqueNoise};
  double read(double tau) {
    return std::clamp(quantize(tau + noise(rng), kTorqueLsb), -150.0, 150.0);
  }
};

/// Solution of the scalar DARE p = a^2 p - a^2 p^2 c^2 / (c^2 p + r) + q: the positive root of
/// c^2 p^2 + (r - q c^2 - a^2 r) p - q r = 0.
double scalar_dare(double a, double c, double q, double r) {
  const double b = r - q * c * c - a * a * r;
  return (-b + std::sqrt(b * b + 4.0 * c * c * q * r)) / (2.0 * c * c);
}

MatrixXd mat1(double v) {
  return MatrixXd::Constant(1, 1, v);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// discretize

TEST(KalmanDiscretize, DoubleIntegratorClosedForm) {
  // x = [p, v], p' = v, v' = u + w, E[w w'] = q delta: Ad = [1 dt; 0 1], Bd = [dt^2/2; dt],
  // Qd = q [dt^3/3 dt^2/2; dt^2/2 dt].
  MatrixXd A(2, 2), B(2, 1), G(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  G << 0, 1;
  for (double dt : {kDt, 0.01, 0.3}) {
    const double q = 7.5;
    const auto d = discretize(A, B, G, mat1(q), dt);
    MatrixXd Ad(2, 2), Bd(2, 1), Qd(2, 2);
    Ad << 1, dt, 0, 1;
    Bd << dt * dt / 2, dt;
    Qd << dt * dt * dt / 3, dt * dt / 2, dt * dt / 2, dt;
    Qd *= q;
    EXPECT_TRUE(all_near(d.Ad, Ad, 1e-12)) << "dt " << dt;
    EXPECT_TRUE(all_near(d.Bd, Bd, 1e-12)) << "dt " << dt;
    EXPECT_TRUE(all_near(d.Qd, Qd, 1e-12)) << "dt " << dt;
  }
}

TEST(KalmanDiscretize, FirstOrderLagClosedForm) {
  // x' = -l x + b u + w: Ad = e^(-l dt), Bd = b (1 - e^(-l dt)) / l, Qd = q (1 - e^(-2 l dt)) / 2l.
  const double l = 40.0, b = 3.0, q = 2.0, dt = 0.01;
  const auto d = discretize(mat1(-l), mat1(b), mat1(1.0), mat1(q), dt);
  EXPECT_TRUE(near(d.Ad(0, 0), std::exp(-l * dt), 1e-14));
  EXPECT_TRUE(near(d.Bd(0, 0), b * (1 - std::exp(-l * dt)) / l, 1e-14));
  EXPECT_TRUE(near(d.Qd(0, 0), q * (1 - std::exp(-2 * l * dt)) / (2 * l), 1e-14));
}

TEST(KalmanDiscretize, RejectsBadInput) {
  const MatrixXd A = MatrixXd::Zero(2, 2), B = MatrixXd::Zero(2, 1), G = MatrixXd::Identity(2, 2);
  const MatrixXd Q = MatrixXd::Identity(2, 2);
  EXPECT_NO_THROW(discretize(A, B, G, Q, kDt));
  EXPECT_THROW(discretize(MatrixXd::Zero(2, 3), B, G, Q, kDt), std::invalid_argument);
  EXPECT_THROW(discretize(A, MatrixXd::Zero(3, 1), G, Q, kDt), std::invalid_argument);
  EXPECT_THROW(discretize(A, B, MatrixXd::Zero(3, 2), Q, kDt), std::invalid_argument);
  EXPECT_THROW(discretize(A, B, G, MatrixXd::Identity(3, 3), kDt), std::invalid_argument);
  EXPECT_THROW(discretize(A, B, G, Q, 0.0), std::invalid_argument);
  EXPECT_THROW(discretize(A, B, G, Q, std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
  MatrixXd bad = A;
  bad(0, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(discretize(bad, B, G, Q, kDt), std::invalid_argument);
  MatrixXd asym = Q;
  asym(0, 1) = 0.5;  // not symmetric
  EXPECT_THROW(discretize(A, B, G, asym, kDt), std::invalid_argument);
  MatrixXd indef(2, 2);
  indef << 1, 2, 2, 1;  // eigenvalues 3 and -1
  EXPECT_THROW(discretize(A, B, G, indef, kDt), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// DARE

TEST(KalmanDare, ScalarClosedForm) {
  // Stable, marginal (random walk) and unstable a.
  for (double a : {0.5, 0.95, 1.0, 1.3}) {
    const double c = 2.0, q = 0.3, r = 0.7;
    const auto ss = steady_state_kalman_gain(mat1(a), mat1(c), mat1(q), mat1(r));
    const double p = scalar_dare(a, c, q, r);
    EXPECT_TRUE(near(ss.P(0, 0), p, 0.0, 1e-12)) << "a " << a;
    EXPECT_TRUE(near(ss.K(0, 0), p * c / (c * c * p + r), 0.0, 1e-12)) << "a " << a;
    EXPECT_LT(riccati_residual(mat1(a), mat1(c), mat1(q), mat1(r), ss.P), 1e-14);
  }
}

TEST(KalmanDare, ElasticJointGainSolvesTheRiccatiEquation) {
  // The Rehab-Exos joint 1 meta-system at 2 kHz.
  const ElasticJointKalman kf(filter_params(Joint{}));
  const MatrixXd Ad = kf.Ad(), C = kf.C(), Qd = kf.Qd(), R = kf.R(), P = kf.P();
  const double residual = riccati_residual(Ad, C, Qd, R, P);
  // Measured: 4.3e-14 absolute, max|P| = 117 (relative 3.6e-16); 9 doubling steps.
  EXPECT_LT(residual, 1e-9);
  EXPECT_LT(residual / P.cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LE(steady_state_kalman_gain(Ad, C, Qd, R).iterations, 20);
  // P symmetric positive definite; K = P C' (C P C' + R)^-1.
  EXPECT_TRUE(all_near(P, MatrixXd(P.transpose()), 0.0));
  EXPECT_EQ(Eigen::LLT<MatrixXd>(P).info(), Eigen::Success);
  const MatrixXd K = P * C.transpose() * (C * P * C.transpose() + R).inverse();
  EXPECT_LT((K - MatrixXd(kf.K())).cwiseAbs().maxCoeff(), 1e-9 * K.cwiseAbs().maxCoeff());
  // The stabilizing solution: the error dynamics (I - K C) Ad are stable.
  const MatrixXd closed = (MatrixXd::Identity(6, 6) - K * C) * Ad;
  EXPECT_LT(closed.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

TEST(KalmanDare, MatchesTheIteratedRiccatiRecursion) {
  // Cross-algorithm: the doubling's P is the fixed point of the one-step Riccati recursion.
  MotorAccelerationParams p;
  p.J_m = 3.742;
  p.c_m = 2.0;
  p.tau_A = 0.3;
  p.jerk_psd = 100.0;
  p.encoder_variance = kEncoderLsb * kEncoderLsb / 12.0;
  p.model_accel_variance = 1e-2;
  p.dt = kDt;
  const MotorAccelerationObserver ob(p);
  const MatrixXd Ad = ob.Ad(), C = ob.C(), Qd = ob.Qd(), R = ob.R();
  MatrixXd P = Qd;
  for (int k = 0; k < 200000; ++k) {
    const MatrixXd S = C * P * C.transpose() + R;
    const MatrixXd APC = Ad * P * C.transpose();
    MatrixXd next = Ad * P * Ad.transpose() - APC * S.inverse() * APC.transpose() + Qd;
    next = 0.5 * (next + next.transpose());
    const bool done = (next - P).cwiseAbs().maxCoeff() <= 1e-16 * P.cwiseAbs().maxCoeff();
    P = next;
    if (done) break;
  }
  const MatrixXd Pd = ob.P();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(near(Pd(i, j), P(i, j), 0.0, 1e-8)) << i << "," << j;
  EXPECT_LT(riccati_residual(Ad, C, Qd, R, Pd), 1e-9 * Pd.cwiseAbs().maxCoeff());
}

TEST(KalmanDare, RejectsBadInput) {
  MatrixXd A(2, 2);
  A << 1, 1, 0, 1;  // observable double integrator
  const MatrixXd C = MatrixXd::Identity(1, 2), Q = MatrixXd::Identity(2, 2), R = mat1(1.0);
  EXPECT_NO_THROW(steady_state_kalman_gain(A, C, Q, R));
  EXPECT_THROW(steady_state_kalman_gain(A, MatrixXd::Identity(1, 3), Q, R), std::invalid_argument);
  EXPECT_THROW(steady_state_kalman_gain(A, C, MatrixXd::Identity(3, 3), R), std::invalid_argument);
  EXPECT_THROW(steady_state_kalman_gain(A, C, Q, MatrixXd::Identity(2, 2)), std::invalid_argument);
  EXPECT_THROW(steady_state_kalman_gain(A, C, Q, mat1(0.0)), std::invalid_argument);
  EXPECT_THROW(steady_state_kalman_gain(A, C, Q, mat1(-1.0)), std::invalid_argument);
  MatrixXd nan = Q;
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(steady_state_kalman_gain(A, C, nan, R), std::invalid_argument);
  MatrixXd asym = Q;
  asym(0, 1) = 0.3;
  EXPECT_THROW(steady_state_kalman_gain(A, C, asym, R), std::invalid_argument);
  MatrixXd indef(2, 2);
  indef << 1, 2, 2, 1;
  EXPECT_THROW(steady_state_kalman_gain(A, C, indef, R), std::invalid_argument);
  // A mode the measurement cannot see that does not decay (unstable, or a random walk): no
  // stabilizing solution, its variance grows without bound.
  for (double a : {1.5, 1.0}) {
    MatrixXd Au(2, 2);
    Au << 0.9, 0.0, 0.0, a;
    EXPECT_THROW(steady_state_kalman_gain(Au, C, Q, R), std::runtime_error) << a;
  }
}

// ---------------------------------------------------------------------------------------------
// ElasticJointKalman

TEST(ElasticJointKalman, ModelIsTheTwoMassSystemInMetaStateCoordinates) {
  // Eq. (7) in z = [theta_m, theta_m', theta, theta', tau_l, tau_d] (tau_l, tau_d constant),
  // mapped to x = [tau_s', tau_s, theta_m', theta_m, tau_l, tau_d] by x = T z.
  const Joint j;
  MatrixXd A2 = MatrixXd::Zero(6, 6), B2 = MatrixXd::Zero(6, 1), T = MatrixXd::Zero(6, 6);
  A2(0, 1) = 1;
  A2.row(1) << -j.k / j.Im, -(j.c + j.bm) / j.Im, j.k / j.Im, j.c / j.Im, 0, 1 / j.Im;
  A2(2, 3) = 1;
  A2.row(3) << j.k / j.Il, j.c / j.Il, -j.k / j.Il, -j.c / j.Il, 1 / j.Il, 0;
  B2(1, 0) = 1 / j.Im;
  T.row(0) << 0, -j.k, 0, j.k, 0, 0;
  T.row(1) << -j.k, 0, j.k, 0, 0, 0;
  T(2, 1) = 1;
  T(3, 0) = 1;
  T(4, 4) = 1;
  T(5, 5) = 1;
  const MatrixXd A = T * A2 * T.inverse(), B = T * B2;
  const ElasticJointKalman kf(filter_params(j));
  EXPECT_TRUE(all_near(MatrixXd(kf.A()), A, 1e-9 * A.cwiseAbs().maxCoeff()));
  EXPECT_TRUE(all_near(MatrixXd(kf.B()), B, 1e-9 * B.cwiseAbs().maxCoeff()));
  // Gamma and C as stated in the header: v_l -> tau_l, v_d -> tau_d; y = [tau_s, theta_m].
  MatrixXd C = MatrixXd::Zero(2, 6);
  C(0, 1) = 1;
  C(1, 3) = 1;
  EXPECT_TRUE(all_near(MatrixXd(kf.C()), C, 0.0));
  // The noise enters through tau_l and tau_d only (G Qc G' = diag(0, 0, 0, 0, V_l, V_d)); those
  // rows of A are zero, so Qd's (tau_l, tau_d) block is exactly diag(V_l dt, V_d dt).
  EXPECT_TRUE(near(kf.Qd()(4, 4), kVl * kDt, 1e-15));
  EXPECT_TRUE(near(kf.Qd()(5, 5), kVd * kDt, 1e-15));
  EXPECT_TRUE(near(kf.Qd()(4, 5), 0.0, 1e-15));
}

TEST(ElasticJointKalman, RefusesMissingOrBadParameters) {
  EXPECT_THROW(ElasticJointKalman{ElasticJointParams{}}, std::invalid_argument);
  ElasticJointParams p = filter_params(Joint{});
  p.I_l = rehab::estimation::kUnsetParam;
  try {
    ElasticJointKalman kf(p);
    FAIL() << "accepted an unset I_l";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("I_l"), std::string::npos) << e.what();
  }
  p = filter_params(Joint{});
  p.W_tau = 0.0;
  EXPECT_THROW(ElasticJointKalman{p}, std::invalid_argument);
  p = filter_params(Joint{});
  p.k_t = -1.0;
  EXPECT_THROW(ElasticJointKalman{p}, std::invalid_argument);
}

namespace {

struct TorqueRun {
  double rms_raw = 0, rms_kalman = 0;
};

/// 10 s of a free joint (Rehab-Exos joint 1) driven by a multisine motor torque (0.4 to 17 Hz,
/// up to near the 19.4 Hz transmission resonance) and a slow external link torque, a smoothed
/// Coulomb friction of 0.8 N m as tau_d; the filter runs at 2 kHz with I_l 5 % too high. RMS over
/// t > 1 s of the reading and of the estimate against the true tau_s.
TorqueRun run_multisine() {
  const Joint truth;
  Joint model = truth;
  model.Il *= 1.05;
  ElasticJointKalman kf(filter_params(model));
  TwoMassJoint plant(truth);
  TorqueSensor sensor;
  auto tau_m_of = [](double t) {
    return 8.0 * std::sin(2 * kPi * 0.4 * t) + 4.0 * std::sin(2 * kPi * 2.3 * t + 1.0) +
           2.0 * std::sin(2 * kPi * 7.1 * t + 2.0) + 1.0 * std::sin(2 * kPi * 17.0 * t + 3.0);
  };
  auto tau_l = [](double t) {
    return 6.0 * std::sin(2 * kPi * 0.25 * t) + 3.0 * std::sin(2 * kPi * 0.9 * t + 0.5);
  };
  auto tau_d = [](const Eigen::Vector4d& z) { return -0.8 * std::tanh(z[1] / 0.02); };
  double tau_m = tau_m_of(0.0), se_raw = 0, se_kf = 0;
  int n = 0;
  for (int k = 1; k <= 20000; ++k) {
    plant.advance(tau_m, tau_l, tau_d, kDt, 10);
    const double truth_tau = plant.sensor_torque();
    const double reading = sensor.read(truth_tau);
    EXPECT_TRUE(kf.update(tau_m, reading, quantize(plant.motor_position(), kEncoderLsb)));
    if (plant.time() > 1.0) {
      se_raw += (reading - truth_tau) * (reading - truth_tau);
      se_kf += (kf.torque() - truth_tau) * (kf.torque() - truth_tau);
      ++n;
    }
    tau_m = tau_m_of(plant.time());  // the command for the next period
  }
  return {std::sqrt(se_raw / n), std::sqrt(se_kf / n)};
}

}  // namespace

TEST(ElasticJointKalman, TorqueEstimateBeatsTheRawReading) {
  const TorqueRun r = run_multisine();
  // Measured: raw 0.0498 N m, Kalman 0.0231 N m (ratio 0.46).
  EXPECT_LT(r.rms_kalman, 0.7 * r.rms_raw) << "raw " << r.rms_raw << " kalman " << r.rms_kalman;
  EXPECT_TRUE(near(r.rms_raw, 0.0503,
                   0.003));  // 0.05 N m noise and lsb/sqrt(12) = 0.0053  // the sensor model itself
  // Deterministic: the same seed gives the same run.
  const TorqueRun again = run_multisine();
  EXPECT_EQ(again.rms_kalman, r.rms_kalman);
}

TEST(ElasticJointKalman, LinkTorqueTracksAnExternalTorqueStep) {
  // The joint held by a motor-side PD on the filter's motor estimates; a 10 N m link torque
  // step at t = 1 s and a constant 0.5 N m motor disturbance. At rest tau_l = tau_s (link
  // balance) and tau_d = -(tau_s + tau_m) (motor balance): the filter must split the two.
  const Joint truth;
  Joint model = truth;
  model.Il *= 1.05;
  ElasticJointKalman kf(filter_params(model));
  TwoMassJoint plant(truth);
  TorqueSensor sensor;
  const double step = 10.0, disturbance = 0.5, kp = 200.0, kd = 20.0;
  auto tau_l = [&](double t) { return t >= 1.0 ? step : 0.0; };
  auto tau_d = [&](const Eigen::Vector4d&) { return disturbance; };
  constexpr int kWindow = 40;  // 20 ms running mean of the estimate
  double window[kWindow] = {};
  double tau_m = 0.0, window_sum = 0, settle = 0, sum_l = 0, sum_l2 = 0, sum_d = 0;
  int n = 0;
  for (int k = 1; k <= 8000; ++k) {
    plant.advance(tau_m, tau_l, tau_d, kDt, 10);
    EXPECT_TRUE(kf.update(tau_m, sensor.read(plant.sensor_torque()),
                          quantize(plant.motor_position(), kEncoderLsb)));
    const double t = plant.time(), err = kf.link_torque() - step;
    window_sum += err - window[k % kWindow];
    window[k % kWindow] = err;
    if (t > 1.0 + kWindow * kDt && std::abs(window_sum / kWindow) > 0.2) settle = t - 1.0;
    if (t > 3.0) {
      sum_l += err;
      sum_l2 += err * err;
      sum_d += kf.disturbance_torque() - disturbance;
      ++n;
    }
    tau_m = -kp * kf.motor_position() - kd * kf.motor_velocity();
  }
  const double mean_l = sum_l / n, rms_l = std::sqrt(sum_l2 / n), mean_d = sum_d / n;
  // Measured: the 20 ms mean stays within 0.2 N m (2 %) of the step from 74 ms after it on;
  // over 3 s < t < 4 s the tau_l error has mean -0.0014 N m and RMS 0.094 N m (0.9 %), the
  // tau_d error mean 0.0016 N m.
  EXPECT_LT(settle, 0.15);
  EXPECT_LT(std::abs(mean_l), 0.02);
  EXPECT_LT(rms_l, 0.15);
  EXPECT_LT(std::abs(mean_d), 0.02);
}

TEST(ElasticJointKalman, NonFiniteInputLeavesTheStateUnchanged) {
  ElasticJointKalman kf(filter_params(Joint{}));
  kf.reset(2.0, 0.1);
  EXPECT_TRUE(near(kf.torque(), 2.0, 0.0));
  EXPECT_TRUE(near(kf.link_torque(), 2.0, 0.0));
  EXPECT_TRUE(near(kf.motor_position(), 0.1, 0.0));
  ASSERT_TRUE(kf.update(1.0, 2.1, 0.1001));
  const ElasticJointKalman::State before = kf.state();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(kf.update(nan, 2.0, 0.1));
  EXPECT_FALSE(kf.update(1.0, std::numeric_limits<double>::infinity(), 0.1));
  EXPECT_FALSE(kf.update(1.0, 2.0, nan));
  EXPECT_TRUE(all_near(kf.state(), before, 0.0));
}

// ---------------------------------------------------------------------------------------------
// MotorAccelerationObserver

namespace {

/// Encoder quantization; the eq. (13) measurement: sensor noise 0.05 N m over J_m = 3.742 and
/// ~0.1 rad/s^2 of model error (inertia, friction), so (0.1)^2; jerk: a 0.8 Hz, 0.2 rad motion
/// has jerk amplitude 25 rad/s^3 (18 RMS) within ~1 Hz, 18^2 / 2 ~ 160: 100 rad^2/s^5.
MotorAccelerationParams observer_params(double J_m) {
  MotorAccelerationParams p;
  p.J_m = J_m;
  p.c_m = 2.0;
  p.tau_A = 0.3;
  p.jerk_psd = 100.0;
  p.encoder_variance = kEncoderLsb * kEncoderLsb / 12.0;
  p.model_accel_variance = 1e-2;
  p.dt = kDt;
  return p;
}

}  // namespace

TEST(MotorAccelerationObserver, RecoversASinusoidalAcceleration) {
  // theta_m = 0.2 sin(2 pi 0.8 t): acceleration amplitude 5.05 rad/s^2. The true motor obeys
  // J a = tau_m + tau_s - c_m v with J = 3.742 and a 15 N m, 0.5 Hz elastic torque; the observer
  // assumes J_m 3 % too high and sees the noisy, quantized torque reading and encoder.
  const double J = 3.742, c_m = 2.0, amp = 0.2, w = 2 * kPi * 0.8;
  MotorAccelerationObserver ob(observer_params(1.03 * J));
  TorqueSensor sensor;
  double q1 = 0, q2 = 0, se_obs = 0, se_dd = 0;
  int n = 0;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * kDt;
    const double a = -amp * w * w * std::sin(w * t), v = amp * w * std::cos(w * t);
    const double tau_s = 15.0 * std::sin(2 * kPi * 0.5 * t + 0.3);
    const double tau_m = J * a + c_m * v - tau_s;
    const double q = quantize(amp * std::sin(w * t), kEncoderLsb);
    if (k == 0) ob.reset(q);
    ASSERT_TRUE(ob.update(tau_m, sensor.read(tau_s), q));
    const double dd = (q - 2 * q1 + q2) / (kDt * kDt);  // double backward difference
    q2 = q1;
    q1 = q;
    if (t > 1.0) {
      se_obs += (ob.acceleration() - a) * (ob.acceleration() - a);
      se_dd += (dd - a) * (dd - a);
      ++n;
    }
  }
  const double rms_obs = std::sqrt(se_obs / n), rms_dd = std::sqrt(se_dd / n);
  // Measured: observer 0.112 rad/s^2 RMS (2.2 % of the amplitude; 0.052 with the exact J_m,
  // the rest is the 3 % inertia error), double difference 1.39 rad/s^2.
  EXPECT_LT(rms_obs, 0.15) << "double difference " << rms_dd;
  EXPECT_LT(rms_obs, 0.2 * rms_dd);
}

TEST(MotorAccelerationObserver, StaticFrictionBandGivesZeroModelAcceleration) {
  MotorAccelerationObserver ob(observer_params(3.742));
  ob.reset(0.0);
  // |tau_m + tau_s| = 0.2 < tau_A: eq. (13) says the motor sticks.
  ASSERT_TRUE(ob.update(5.0, -4.8, 0.0));
  EXPECT_EQ(ob.model_acceleration(), 0.0);
  // Outside the band (predicted velocity 0 at rest): (tau_m + tau_s) / J_m.
  ob.reset(0.0);
  ASSERT_TRUE(ob.update(5.0, -1.0, 0.0));
  EXPECT_TRUE(near(ob.model_acceleration(), 4.0 / 3.742, 1e-12));
  const MotorAccelerationObserver::State before = ob.state();
  EXPECT_FALSE(ob.update(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0));
  EXPECT_TRUE(all_near(ob.state(), before, 0.0));
  EXPECT_THROW(MotorAccelerationObserver{MotorAccelerationParams{}}, std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------

TEST(KalmanRealtime, UpdatesDoNotAllocate) {
  ElasticJointKalman kf(filter_params(Joint{}));
  MotorAccelerationObserver ob(observer_params(3.742));
  const long n = rehab::test::count_allocations([&] {
    for (int k = 0; k < 1000; ++k) {
      kf.update(0.01 * k, 0.5, 1e-4 * k);
      ob.update(0.01 * k, 0.5, 1e-4 * k);
    }
    kf.reset(0.0, 0.0);
    ob.reset(0.0);
  });
  EXPECT_EQ(n, 0);
}
