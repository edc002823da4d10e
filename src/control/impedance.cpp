#include "rehab/control/impedance.hpp"

#include <Eigen/LU>

namespace rehab::control {
namespace {

// The pseudo-inverse J^+ = J^T (J J^T)^-1 (J square or redundant), factorized once per update
// for every task vector it maps.
class TaskToJoint {
 public:
  explicit TaskToJoint(const MatTJ& J) : J_(J), jjt_(J * J.transpose()) {}
  /// qd = J^+ xd.
  void map(const VecT& xd, VecJ& qd) const { qd.noalias() = J_.transpose() * jjt_.solve(xd); }

 private:
  const MatTJ& J_;
  Eigen::PartialPivLU<MatT> jjt_;
};

}  // namespace

TaskGains TaskGains::from_params(const core::ParamTree& p, int m) {
  TaskGains g;
  g.kp = to_eigen<VecT>(p.numbers("controller.kp", m));
  g.kd = to_eigen<VecT>(p.numbers("controller.kd", m));
  for (int i = 0; i < m; ++i) {
    if (!(g.kp[i] >= 0.0)) p.fail("controller.kp", "gains must be >= 0");
    if (!(g.kd[i] >= 0.0)) p.fail("controller.kd", "gains must be >= 0");
  }
  g.desired_mass = p.non_negative("controller.desired_mass_kg");
  g.friction_compensation = p.boolean("controller.friction_compensation");
  g.friction_sign_band = p.positive("controller.friction_sign_band_mps");
  g.friction_deadband = p.positive("controller.friction_velocity_deadband_mps");
  g.friction_adaptation = FrictionAdaptation::from_params(p);
  const std::string v = p.text("controller.friction_velocity");
  if (v == "reference")
    g.friction_velocity = FrictionVelocity::kReference;
  else if (v == "measured") {
    g.friction_velocity = FrictionVelocity::kMeasured;
    g.friction_deadband = p.positive("controller.friction_measured_deadband_mps");
  } else
    p.fail("controller.friction_velocity", "expected reference or measured, got '" + v + "'");
  return g;
}

ImpedanceController::ImpedanceController(model::RobotModel& model, const TaskGains& gains,
                                         const model::FrictionModel& friction, ForceSource& force)
    : model_(model),
      g_(gains),
      friction_(friction, gains.friction_sign_band, gains.friction_deadband,
                gains.friction_adaptation, gains.friction_velocity),
      force_(force),
      map_(model.config()) {
  reset();
}

void ImpedanceController::reset() {
  map_.reset_rate_limit();
  const int n = model_.dofs(), m = model_.task_dims();
  tau_.setZero(n);
  y_.setZero(n);
  qd_ref_.setZero(n);
  e_.setZero(m);
  ed_.setZero(m);
  a_.setZero(m);
  h_.setZero(m);
  f_in_.setZero(m);
  Md_.setZero(m, m);
  pd_.setZero(m);
  pd_joint_.setZero(n);
  friction_.reset();
  cmd_.value.setZero(n);
}

const Command& ImpedanceController::update(const RobotState& s, const Reference& r) {
  model_.update(s.q, s.qd);
  const MatTJ& J = model_.jacobian();
  e_ = r.x - model_.ee_position();
  ed_.noalias() = r.xd - J * s.qd;
  // ForceSource gives the force the environment applies on the end-effector; Zollo's h (eq. 17,
  // B q'' + ... = tau - J^T h) is the force the end-effector exerts on the environment.
  f_in_ = force_.force(s);
  h_ = -f_in_;

  // Zollo eq. (20): a = x_d'' + M_d^-1 (K_D x~' + K_P x~ - h) - J' q', then y = J^-1 a.
  if (g_.desired_mass > 0.0) {
    a_ = r.xdd + (g_.kd.cwiseProduct(ed_) + g_.kp.cwiseProduct(e_) - h_) / g_.desired_mass -
         model_.jdot_qdot();
  } else {
    // M_d = Lambda(q) = (J M^-1 J^T)^-1, so M_d^-1 = J M^-1 J^T.
    const MatJ& M = model_.mass_matrix();
    Md_.noalias() = J * M.partialPivLu().solve(J.transpose());
    a_ = r.xdd + Md_ * (g_.kd.cwiseProduct(ed_) + g_.kp.cwiseProduct(e_) - h_) - model_.jdot_qdot();
  }
  const TaskToJoint pinv(J);
  pinv.map(a_, y_);

  // Zollo eq. (18): tau = B y + c + F_v q' + f_s + J^T h.
  tau_.noalias() = model_.mass_matrix() * y_;
  tau_ += model_.bias();
  tau_.noalias() += J.transpose() * h_;
  if (g_.friction_compensation) {
    pinv.map(r.xd, qd_ref_);
    tau_ += friction_.compute(qd_ref_, s.qd);
    if (g_.friction_adaptation.enabled) {
      // The effort the tracking loop spends correcting the error drives the adaptation.
      pd_ = g_.kd.cwiseProduct(ed_) + g_.kp.cwiseProduct(e_);
      pd_joint_.noalias() = J.transpose() * pd_;
      friction_.adapt(pd_joint_, model_.config().control_period_s);
    }
  }
  map_.to_command(tau_, cmd_);
  return cmd_;
}

ComplianceController::ComplianceController(model::RobotModel& model, const TaskGains& gains,
                                           const model::FrictionModel& friction)
    : model_(model),
      g_(gains),
      friction_(friction, gains.friction_sign_band, gains.friction_deadband),
      map_(model.config()) {
  reset();
}

void ComplianceController::reset() {
  map_.reset_rate_limit();
  const int n = model_.dofs(), m = model_.task_dims();
  tau_.setZero(n);
  qd_ref_.setZero(n);
  e_.setZero(m);
  ed_.setZero(m);
  cmd_.value.setZero(n);
}

const Command& ComplianceController::update(const RobotState& s, const Reference& r) {
  model_.update(s.q, s.qd);
  const MatTJ& J = model_.jacobian();
  e_ = r.x - model_.ee_position();
  ed_.noalias() = r.xd - J * s.qd;
  tau_.noalias() = J.transpose() * (g_.kp.cwiseProduct(e_) + g_.kd.cwiseProduct(ed_));
  tau_ += model_.gravity();
  if (g_.friction_compensation) {
    TaskToJoint(J).map(r.xd, qd_ref_);
    tau_ += friction_.compute(qd_ref_, s.qd);
  }
  map_.to_command(tau_, cmd_);
  return cmd_;
}

}  // namespace rehab::control
