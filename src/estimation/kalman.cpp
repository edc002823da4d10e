#include "rehab/estimation/kalman.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

namespace rehab::estimation {

namespace {

using Eigen::MatrixXd;

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument(what);
}

void require_finite(const MatrixXd& M, const char* fn, const char* name) {
  if (!M.allFinite()) fail(std::string(fn) + ": " + name + " has a non-finite entry");
}

void require_size(const MatrixXd& M, Eigen::Index rows, Eigen::Index cols, const char* fn,
                  const char* name) {
  if (M.rows() != rows || M.cols() != cols) {
    std::ostringstream s;
    s << fn << ": " << name << " is " << M.rows() << " x " << M.cols() << ", expected " << rows
      << " x " << cols;
    fail(s.str());
  }
}

/// Symmetric to round-off: |M - M'| <= 1e-10 max|M| entrywise (an exactly symmetric matrix
/// built in floating point passes; a wrongly assembled one does not).
void require_symmetric(const MatrixXd& M, const char* fn, const char* name) {
  const double scale = M.cwiseAbs().maxCoeff();
  if ((M - M.transpose()).cwiseAbs().maxCoeff() > 1e-10 * scale)
    fail(std::string(fn) + ": " + name + " is not symmetric");
}

/// Positive semi-definite (definite if `strict`) after scaling by the diagonal, so that states of
/// very different units (rad^2 next to (N m/s)^2) are judged alike: with D = diag(M), the
/// correlation matrix D^-1/2 M D^-1/2 must have eigenvalues >= -1e-9 (> 0 and a Cholesky factor
/// for `strict`). A zero diagonal entry needs a zero row.
void require_psd(const MatrixXd& M, bool strict, const char* fn, const char* name) {
  const Eigen::Index n = M.rows();
  const double scale = M.cwiseAbs().maxCoeff();
  Eigen::VectorXd d(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (M(i, i) < 0.0 || (strict && !(M(i, i) > 0.0)))
      fail(std::string(fn) + ": " + name +
           (strict ? " is not positive definite" : " is indefinite"));
    if (M(i, i) == 0.0) {
      if (M.row(i).cwiseAbs().maxCoeff() > 1e-12 * scale)
        fail(std::string(fn) + ": " + name + " is indefinite (zero diagonal, non-zero row)");
      d[i] = 1.0;
    } else {
      d[i] = 1.0 / std::sqrt(M(i, i));
    }
  }
  const MatrixXd S = d.asDiagonal() * M * d.asDiagonal();
  if (strict) {
    if (Eigen::LLT<MatrixXd>(S).info() != Eigen::Success)
      fail(std::string(fn) + ": " + name + " is not positive definite");
    return;
  }
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(0.5 * (S + S.transpose()),
                                                   Eigen::EigenvaluesOnly);
  if (es.eigenvalues().minCoeff() < -1e-9) fail(std::string(fn) + ": " + name + " is indefinite");
}

/// exp(M) with a diagonal similarity by powers of two first (Parlett-Reinsch balancing, exact in
/// floating point): the Pade approximant's error scales with the norm of the matrix, and the
/// model blocks mix entries of very different size (k_t / I_i next to 1).
MatrixXd balanced_exp(const MatrixXd& M) {
  const Eigen::Index n = M.rows();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  MatrixXd B = M;
  for (int sweep = 0; sweep < 50; ++sweep) {
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      for (Eigen::Index j = 0; j < n; ++j) {
        if (j == i) continue;
        c += std::abs(B(j, i));
        r += std::abs(B(i, j));
      }
      if (c == 0.0 || r == 0.0) continue;
      double f = 1.0;
      const double s = c + r;
      while (c < r / 2.0) {
        c *= 2.0;
        r /= 2.0;
        f *= 2.0;
      }
      while (c >= r * 2.0) {
        c /= 2.0;
        r *= 2.0;
        f /= 2.0;
      }
      if (c + r < 0.95 * s) {
        changed = true;
        d[i] *= f;
        B.col(i) *= f;
        B.row(i) /= f;
      }
    }
    if (!changed) break;
  }
  // B = D^-1 M D, so exp(M) = D exp(B) D^-1.
  const MatrixXd E = B.exp();
  return d.asDiagonal() * E * d.cwiseInverse().asDiagonal();
}

MatrixXd symmetrized(const MatrixXd& M) {
  return 0.5 * (M + M.transpose());
}

void check_dare_inputs(const MatrixXd& Ad, const MatrixXd& C, const MatrixXd& Qd, const MatrixXd& R,
                       const char* fn) {
  const Eigen::Index n = Ad.rows();
  if (n == 0 || Ad.cols() != n) fail(std::string(fn) + ": Ad must be square and non-empty");
  const Eigen::Index r = C.rows();
  if (r == 0) fail(std::string(fn) + ": C has no rows");
  require_size(C, r, n, fn, "C");
  require_size(Qd, n, n, fn, "Qd");
  require_size(R, r, r, fn, "R");
  require_finite(Ad, fn, "Ad");
  require_finite(C, fn, "C");
  require_finite(Qd, fn, "Qd");
  require_finite(R, fn, "R");
}

}  // namespace

Discretization discretize(const MatrixXd& A, const MatrixXd& B, const MatrixXd& G,
                          const MatrixXd& Qc, double dt) {
  const char* fn = "discretize";
  const Eigen::Index n = A.rows();
  if (n == 0 || A.cols() != n) fail("discretize: A must be square and non-empty");
  if (B.rows() != n) fail("discretize: B must have as many rows as A");
  if (G.rows() != n) fail("discretize: G must have as many rows as A");
  const Eigen::Index m = B.cols(), p = G.cols();
  require_size(Qc, p, p, fn, "Qc");
  require_finite(A, fn, "A");
  require_finite(B, fn, "B");
  require_finite(G, fn, "G");
  require_finite(Qc, fn, "Qc");
  if (!(std::isfinite(dt) && dt > 0.0)) fail("discretize: dt must be finite and > 0");
  if (p > 0) {
    require_symmetric(Qc, fn, "Qc");
    require_psd(Qc, false, fn, "Qc");
  }

  Discretization out;
  // exp([A B; 0 0] dt) = [Ad Bd; 0 I].
  MatrixXd M1 = MatrixXd::Zero(n + m, n + m);
  M1.topLeftCorner(n, n) = A * dt;
  M1.topRightCorner(n, m) = B * dt;
  const MatrixXd E1 = balanced_exp(M1);
  out.Ad = E1.topLeftCorner(n, n);
  out.Bd = E1.topRightCorner(n, m);

  // Van Loan: exp([-A W; 0 A'] dt) = [. F12; 0 F22] with W = G Qc G'; Ad = F22', Qd = F22' F12.
  MatrixXd M2 = MatrixXd::Zero(2 * n, 2 * n);
  M2.topLeftCorner(n, n) = -A * dt;
  M2.topRightCorner(n, n) = (p > 0 ? MatrixXd(G * Qc * G.transpose()) : MatrixXd::Zero(n, n)) * dt;
  M2.bottomRightCorner(n, n) = A.transpose() * dt;
  const MatrixXd E2 = balanced_exp(M2);
  out.Qd = symmetrized(E2.bottomRightCorner(n, n).transpose() * E2.topRightCorner(n, n));
  return out;
}

SteadyStateKalman steady_state_kalman_gain(const MatrixXd& Ad, const MatrixXd& C,
                                           const MatrixXd& Qd, const MatrixXd& R,
                                           int max_iterations) {
  const char* fn = "steady_state_kalman_gain";
  check_dare_inputs(Ad, C, Qd, R, fn);
  require_symmetric(Qd, fn, "Qd");
  require_psd(Qd, false, fn, "Qd");
  require_symmetric(R, fn, "R");
  require_psd(R, true, fn, "R");
  if (max_iterations < 1) fail("steady_state_kalman_gain: max_iterations must be >= 1");

  const Eigen::Index n = Ad.rows();
  // Diagonal state scaling x = T z with T = diag(t): the states of a mechanical model differ by
  // many orders of magnitude (encoder rad^2 ~ 1e-14 next to (N m/s)^2), which the doubling's
  // (I + G H)^-1 would see as ill-conditioning. t_i^2 is the larger of Qd_ii and the variance
  // with which state i is measured; the DARE is solved for P_z = T^-1 P T^-1.
  const MatrixXd Rinv = R.llt().solve(MatrixXd::Identity(R.rows(), R.rows()));
  const MatrixXd info = C.transpose() * Rinv * C;  // information per state from one reading
  Eigen::VectorXd t(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double v = Qd(i, i);
    if (info(i, i) > 0.0) v = std::max(v, 1.0 / info(i, i));
    t[i] = v > 0.0 ? std::sqrt(v) : 1.0;
  }
  const Eigen::VectorXd ti = t.cwiseInverse();

  // Structured doubling for the control-form DARE X = A'X(I + G X)^-1 A + H, with the filter
  // DARE mapped onto it by A = Ad_z', G = C_z' R^-1 C_z, H = Qd_z; H_k -> X = P_z.
  MatrixXd Ak = (ti.asDiagonal() * Ad * t.asDiagonal()).transpose();
  MatrixXd Gk = t.asDiagonal() * info * t.asDiagonal();
  MatrixXd Hk = ti.asDiagonal() * Qd * ti.asDiagonal();
  const MatrixXd I = MatrixXd::Identity(n, n);
  SteadyStateKalman out;
  bool converged = false;
  for (int k = 1; k <= max_iterations; ++k) {
    const Eigen::PartialPivLU<MatrixXd> W(I + Gk * Hk);
    const MatrixXd WA = W.solve(Ak);  // (I + G H)^-1 A
    const MatrixXd WG = W.solve(Gk);  // (I + G H)^-1 G
    const MatrixXd Hn = symmetrized(Hk + Ak.transpose() * Hk * WA);
    const MatrixXd Gn = symmetrized(Gk + Ak * WG * Ak.transpose());
    const MatrixXd An = Ak * WA;
    if (!Hn.allFinite() || !Gn.allFinite() || !An.allFinite()) break;
    const double change = (Hn - Hk).cwiseAbs().maxCoeff();
    Ak = An;
    Gk = Gn;
    Hk = Hn;
    out.iterations = k;
    if (change <= 1e-14 * Hk.cwiseAbs().maxCoeff()) {
      converged = true;
      break;
    }
  }
  if (!converged) {
    std::ostringstream s;
    s << "steady_state_kalman_gain: the Riccati equation did not converge in " << max_iterations
      << " doubling steps (is (Ad, C) detectable and every unit-circle mode of Ad driven by Qd?)";
    throw std::runtime_error(s.str());
  }
  out.P = symmetrized(t.asDiagonal() * Hk * t.asDiagonal());
  const MatrixXd S = C * out.P * C.transpose() + R;
  out.K = S.llt().solve(C * out.P).transpose();  // P C' S^-1 (S and P symmetric)
  return out;
}

double riccati_residual(const MatrixXd& Ad, const MatrixXd& C, const MatrixXd& Qd,
                        const MatrixXd& R, const MatrixXd& P) {
  check_dare_inputs(Ad, C, Qd, R, "riccati_residual");
  require_size(P, Ad.rows(), Ad.rows(), "riccati_residual", "P");
  const MatrixXd S = C * P * C.transpose() + R;
  const MatrixXd APC = Ad * P * C.transpose();
  const MatrixXd rhs = Ad * P * Ad.transpose() - APC * S.partialPivLu().solve(APC.transpose()) + Qd;
  return (rhs - P).cwiseAbs().maxCoeff();
}

// ---------------------------------------------------------------------------------------------

namespace {

void require_param(double v, bool positive, const char* structure, const char* field) {
  const bool ok = std::isfinite(v) && (positive ? v > 0.0 : v >= 0.0);
  if (!ok) {
    std::ostringstream s;
    s << structure << "." << field << " must be finite and " << (positive ? "> 0" : ">= 0")
      << " (got " << v << (std::isnan(v) ? ": not set" : "") << ")";
    fail(s.str());
  }
}

}  // namespace

ElasticJointKalman::ElasticJointKalman(const ElasticJointParams& p) : p_(p) {
  const char* s = "ElasticJointParams";
  require_param(p.k_t, true, s, "k_t");
  require_param(p.c_t, false, s, "c_t");
  require_param(p.I_m, true, s, "I_m");
  require_param(p.I_l, true, s, "I_l");
  require_param(p.b_m, false, s, "b_m");
  require_param(p.V_l, true, s, "V_l");
  require_param(p.V_d, true, s, "V_d");
  require_param(p.W_tau, true, s, "W_tau");
  require_param(p.W_theta, true, s, "W_theta");
  require_param(p.dt, true, s, "dt");

  const double k = p.k_t, c = p.c_t, Im = p.I_m, Il = p.I_l, bm = p.b_m;
  const double inv_Ii = 1.0 / Il + 1.0 / Im;  // Rehab-Exos eq. (37)
  // Rehab-Exos eq. (19)-(20), rebuilt from eq. (7) (see the header).
  A_.setZero();
  A_(kTorqueRate, kTorqueRate) = -c * inv_Ii;
  A_(kTorqueRate, kTorque) = -k * inv_Ii;
  A_(kTorqueRate, kMotorVelocity) = k * bm / Im;
  A_(kTorqueRate, kLinkTorque) = k / Il;
  A_(kTorqueRate, kDisturbance) = -k / Im;
  A_(kTorque, kTorqueRate) = 1.0;
  A_(kMotorVelocity, kTorqueRate) = c / (k * Im);  // eq. (33)
  A_(kMotorVelocity, kTorque) = 1.0 / Im;
  A_(kMotorVelocity, kMotorVelocity) = -bm / Im;
  A_(kMotorVelocity, kDisturbance) = 1.0 / Im;
  A_(kMotorPosition, kMotorVelocity) = 1.0;
  B_.setZero();
  B_[kTorqueRate] = -k / Im;
  B_[kMotorVelocity] = 1.0 / Im;
  // Gamma: v_l drives tau_l, v_d drives tau_d (the printed Gamma of eq. 20 is garbled).
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(kStates, 2);
  G(kLinkTorque, 0) = 1.0;
  G(kDisturbance, 1) = 1.0;
  const Eigen::Matrix2d Qc = Eigen::Vector2d(p.V_l, p.V_d).asDiagonal();
  C_.setZero();
  C_(0, kTorque) = 1.0;
  C_(1, kMotorPosition) = 1.0;
  R_ = Eigen::Vector2d(p.W_tau, p.W_theta).asDiagonal();

  const Discretization d =
      discretize(Eigen::MatrixXd(A_), Eigen::MatrixXd(B_), G, Eigen::MatrixXd(Qc), p.dt);
  Ad_ = d.Ad;
  Bd_ = d.Bd;
  Qd_ = d.Qd;
  const SteadyStateKalman ss =
      steady_state_kalman_gain(d.Ad, Eigen::MatrixXd(C_), d.Qd, Eigen::MatrixXd(R_));
  P_ = ss.P;
  K_ = ss.K;
  reset(0.0, 0.0);
}

void ElasticJointKalman::reset(double tau_s0, double theta_m0) noexcept {
  x_.setZero();
  x_[kTorque] = tau_s0;
  x_[kMotorPosition] = theta_m0;
  x_[kLinkTorque] = tau_s0;
}

bool ElasticJointKalman::update(double tau_m, double tau_s_measured,
                                double theta_m_measured) noexcept {
  if (!(std::isfinite(tau_m) && std::isfinite(tau_s_measured) && std::isfinite(theta_m_measured)))
    return false;
  const State xp = Ad_ * x_ + Bd_ * tau_m;  // predict over the period tau_m was held
  const Eigen::Vector2d innovation(tau_s_measured - xp[kTorque],
                                   theta_m_measured - xp[kMotorPosition]);
  x_ = xp + K_ * innovation;  // correct with this tick's readings
  return true;
}

// ---------------------------------------------------------------------------------------------

MotorAccelerationObserver::MotorAccelerationObserver(const MotorAccelerationParams& p) : p_(p) {
  const char* s = "MotorAccelerationParams";
  require_param(p.J_m, true, s, "J_m");
  require_param(p.c_m, false, s, "c_m");
  require_param(p.tau_A, false, s, "tau_A");
  require_param(p.jerk_psd, true, s, "jerk_psd");
  require_param(p.encoder_variance, true, s, "encoder_variance");
  require_param(p.model_accel_variance, true, s, "model_accel_variance");
  require_param(p.dt, true, s, "dt");

  // Rehab-Exos eq. (16): triple integrator, process noise on the jerk, y = [theta_m, theta_m''].
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
  A(0, 1) = 1.0;
  A(1, 2) = 1.0;
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(3, 1);
  G(2, 0) = 1.0;
  const Eigen::MatrixXd Qc = Eigen::MatrixXd::Constant(1, 1, p.jerk_psd);
  C_ << 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  R_ = Eigen::Vector2d(p.encoder_variance, p.model_accel_variance).asDiagonal();
  const Discretization d = discretize(A, Eigen::MatrixXd::Zero(3, 0), G, Qc, p.dt);
  Ad_ = d.Ad;
  Qd_ = d.Qd;
  const SteadyStateKalman ss =
      steady_state_kalman_gain(d.Ad, Eigen::MatrixXd(C_), d.Qd, Eigen::MatrixXd(R_));
  P_ = ss.P;
  L_ = ss.K;
  reset(0.0);
}

void MotorAccelerationObserver::reset(double theta_m0) noexcept {
  x_ = State(theta_m0, 0.0, 0.0);
  a_model_ = 0.0;
}

bool MotorAccelerationObserver::update(double tau_m, double tau_s, double theta_m) noexcept {
  if (!(std::isfinite(tau_m) && std::isfinite(tau_s) && std::isfinite(theta_m))) return false;
  const State xp = Ad_ * x_;
  // Rehab-Exos eq. (13), net motor torque tau_m + tau_s in this file's sign convention.
  const double net = tau_m + tau_s;
  const double a = std::abs(net) < p_.tau_A ? 0.0 : (net - p_.c_m * xp[1]) / p_.J_m;
  const Eigen::Vector2d innovation(theta_m - xp[0], a - xp[2]);
  x_ = xp + L_ * innovation;
  a_model_ = a;
  return true;
}

}  // namespace rehab::estimation
