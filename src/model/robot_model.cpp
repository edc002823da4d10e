#include "rehab/model/robot_model.hpp"

#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::model {

RobotModel::RobotModel(const DeviceConfig& cfg, double mass_scale)
    : cfg_(cfg), m_(build_device_model(cfg, mass_scale)), d_(mj_makeData(m_.get())) {
  n_ = m_->nv;
  m_task_ = static_cast<int>(cfg.task_axes.size());
  site_ = mj_name2id(m_.get(), mjOBJ_SITE, cfg.ee_site.c_str());
  if (site_ < 0) throw ConfigError(cfg.model_path, "kinematics.ee_site", "site not found");
  x_.setZero(m_task_);
  J_.setZero(m_task_, n_);
  Jr_.setZero(3, n_);
  Jp_.setZero(m_task_, n_);
  Jm_.setZero(m_task_, n_);
  jdot_qd_.setZero(m_task_);
  M_.setZero(n_, n_);
  bias_.setZero(n_);
  g_.setZero(n_);
  q_shift_.setZero(n_);
}

void RobotModel::kinematics(const VecJ& q) {
  for (int i = 0; i < n_; ++i) d_->qpos[m_->jnt_qposadr[i]] = q[i];
  mj_kinematics(m_.get(), d_.get());
  mj_comPos(m_.get(), d_.get());
}

void RobotModel::site_jacobian(MatTJ& J) {
  mj_jacSite(m_.get(), d_.get(), jacp_, jacr_, site_);
  for (int r = 0; r < m_task_; ++r)
    for (int c = 0; c < n_; ++c) J(r, c) = jacp_[cfg_.task_axes[r] * n_ + c];
}

void RobotModel::orientation() {
  const mjtNum* xm = d_->site_xmat + 9 * site_;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_(r, c) = xm[3 * r + c];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < n_; ++c) Jr_(r, c) = jacr_[r * n_ + c];
}

void RobotModel::update_kinematics(const VecJ& q) {
  kinematics(q);
  for (int r = 0; r < m_task_; ++r) x_[r] = d_->site_xpos[3 * site_ + cfg_.task_axes[r]];
  site_jacobian(J_);
  orientation();
}

void RobotModel::update(const VecJ& q, const VecJ& qd) {
  // Jdot*qdot by a central difference of J along qd: (J(q + e qd) - J(q - e qd)) qd / (2 e).
  const double speed = qd.cwiseAbs().maxCoeff();
  if (speed > 1e-12) {
    const double e = 1e-6 / speed;
    q_shift_ = q + e * qd;
    kinematics(q_shift_);
    site_jacobian(Jp_);
    q_shift_ = q - e * qd;
    kinematics(q_shift_);
    site_jacobian(Jm_);
    jdot_qd_.noalias() = (Jp_ - Jm_) * qd / (2.0 * e);
  } else {
    jdot_qd_.setZero();
  }

  kinematics(q);
  for (int r = 0; r < m_task_; ++r) x_[r] = d_->site_xpos[3 * site_ + cfg_.task_axes[r]];
  site_jacobian(J_);
  orientation();
  mj_crb(m_.get(), d_.get());
  mj_fullM(m_.get(), fullM_, d_->qM);
  for (int r = 0; r < n_; ++r)
    for (int c = 0; c < n_; ++c) M_(r, c) = fullM_[r * n_ + c];

  // Gravity: the bias with zero velocity; then the full bias with qd.
  for (int i = 0; i < n_; ++i) d_->qvel[i] = 0.0;
  mj_comVel(m_.get(), d_.get());
  mj_rne(m_.get(), d_.get(), 0, g_.data());
  for (int i = 0; i < n_; ++i) d_->qvel[i] = qd[i];
  mj_comVel(m_.get(), d_.get());
  mj_rne(m_.get(), d_.get(), 0, bias_.data());
}

}  // namespace rehab::model
