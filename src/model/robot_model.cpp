#include "rehab/model/robot_model.hpp"

#include <cmath>
#include <iterator>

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
  jdot_qd_.setZero(m_task_);
  M_.setZero(n_, n_);
  bias_.setZero(n_);
  g_.setZero(n_);
}

void RobotModel::kinematics(const VecJ& q) {
  scratch_at_update_ = false;
  for (int i = 0; i < n_; ++i) d_->qpos[m_->jnt_qposadr[i]] = q[i];
  mj_kinematics(m_.get(), d_.get());
  mj_comPos(m_.get(), d_.get());
}

void RobotModel::site_jacobian(MatTJ& J) {
  // The task rows of the site Jacobian held in jacp_ (mj_jacSite's or the chain's).
  for (int r = 0; r < m_task_; ++r)
    for (int c = 0; c < n_; ++c) J(r, c) = jacp_[cfg_.task_axes[r] * n_ + c];
}

void RobotModel::site_rotation(Eigen::Matrix3d& R) const {
  const mjtNum* xm = d_->site_xmat + 9 * site_;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = xm[3 * r + c];
}

void RobotModel::orientation() {
  site_rotation(R_);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < n_; ++c) Jr_(r, c) = jacr_[r * n_ + c];
}

void RobotModel::evaluate_kinematics(const VecJ& q) {
  kinematics(q);
  for (int r = 0; r < m_task_; ++r) x_[r] = d_->site_xpos[3 * site_ + cfg_.task_axes[r]];
  mj_jacSite(m_.get(), d_.get(), jacp_, jacr_, site_);
  site_jacobian(J_);
  orientation();
  kin_q_ = q;
  kin_valid_ = true;
}

namespace {

// mj_kinematics restricted to the bodies from the world to the site's body and then the site:
// the same operations in the same order (each body's frame from its parent's, each joint's
// rotation about its anchor or translation along its axis, the quaternion normalized, then the
// site placed by mj_local2Global), so the same bits, without the other bodies, the inertial
// frames and the geoms, which a site's position does not need. Hinge and slide joints only
// (DeviceConfig's rule); the chain's bodies' xpos, xquat, xmat, xanchor and xaxis, and the
// site body's inertial frame, are written.
void site_kinematics(const mjModel* m, mjData* d, int site) {
  int path[kMaxJoints + 8];
  int depth = 0;
  for (int b = m->site_bodyid[site]; b > 0; b = m->body_parentid[b]) {
    if (depth == static_cast<int>(std::size(path))) {  // deeper than any device: the full pass
      mj_kinematics(m, d);
      return;
    }
    path[depth++] = b;
  }
  // The world body's frame, as mj_kinematics sets it (fresh data hold zeros there).
  mju_zero3(d->xpos);
  mju_unit4(d->xquat);
  mju_zero(d->xmat, 9);
  d->xmat[0] = d->xmat[4] = d->xmat[8] = 1.0;
  while (depth > 0) {
    const int i = path[--depth];
    const int pid = m->body_parentid[i];
    mjtNum xpos[3], xquat[4];
    mju_rotVecMat(xpos, m->body_pos + 3 * i, d->xmat + 9 * pid);
    mju_addTo3(xpos, d->xpos + 3 * pid);
    mju_mulQuat(xquat, d->xquat + 4 * pid, m->body_quat + 4 * i);
    for (int jid = m->body_jntadr[i]; jid < m->body_jntadr[i] + m->body_jntnum[i]; ++jid) {
      const int qadr = m->jnt_qposadr[jid];
      mju_rotVecQuat(d->xaxis + 3 * jid, m->jnt_axis + 3 * jid, xquat);
      mju_rotVecQuat(d->xanchor + 3 * jid, m->jnt_pos + 3 * jid, xquat);
      mju_addTo3(d->xanchor + 3 * jid, xpos);
      if (m->jnt_type[jid] == mjJNT_SLIDE) {
        mju_addToScl3(xpos, d->xaxis + 3 * jid, d->qpos[qadr] - m->qpos0[qadr]);
      } else {
        mjtNum qloc[4], vec[3];
        mju_axisAngle2Quat(qloc, m->jnt_axis + 3 * jid, d->qpos[qadr] - m->qpos0[qadr]);
        mju_mulQuat(xquat, xquat, qloc);
        mju_rotVecQuat(vec, m->jnt_pos + 3 * jid, xquat);
        mju_sub3(xpos, d->xanchor + 3 * jid, vec);
      }
    }
    mju_normalize4(xquat);
    mju_copy4(d->xquat + 4 * i, xquat);
    mju_copy3(d->xpos + 3 * i, xpos);
    mju_quat2Mat(d->xmat + 9 * i, xquat);
  }
  // The body's inertial frame too: a site may be placed in it (site_sameframe 2).
  const int b = m->site_bodyid[site];
  mj_local2Global(d, d->xipos + 3 * b, d->ximat + 9 * b, m->body_ipos + 3 * b,
                  m->body_iquat + 4 * b, b, m->body_sameframe[b]);
  mj_local2Global(d, d->site_xpos + 3 * site, d->site_xmat + 9 * site, m->site_pos + 3 * site,
                  m->site_quat + 4 * site, m->site_bodyid[site], m->site_sameframe[site]);
}

// The site's Jacobians from the chain's joint frames (site_kinematics): a hinge moves the site
// by a_i x (p - p_i) and turns it about a_i, a slide moves it along a_i; a joint off the chain
// does not move it. mj_jacSite's columns, which MuJoCo builds from the com-based motion axes,
// to rounding (tests/model/test_robot_model.cpp).
void chain_jacobian(const mjModel* m, const mjData* d, int site, double* jacp, double* jacr) {
  const int nv = m->nv;
  for (int k = 0; k < 3 * nv; ++k) jacp[k] = jacr[k] = 0.0;
  const mjtNum* p = d->site_xpos + 3 * site;
  for (int b = m->site_bodyid[site]; b > 0; b = m->body_parentid[b]) {
    for (int j = m->body_jntadr[b]; j < m->body_jntadr[b] + m->body_jntnum[b]; ++j) {
      const int c = m->jnt_dofadr[j];
      const mjtNum* a = d->xaxis + 3 * j;
      if (m->jnt_type[j] == mjJNT_SLIDE) {
        for (int r = 0; r < 3; ++r) jacp[r * nv + c] = a[r];
      } else {
        const mjtNum* o = d->xanchor + 3 * j;
        const mjtNum v[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
        jacp[0 * nv + c] = a[1] * v[2] - a[2] * v[1];
        jacp[1 * nv + c] = a[2] * v[0] - a[0] * v[2];
        jacp[2 * nv + c] = a[0] * v[1] - a[1] * v[0];
        for (int r = 0; r < 3; ++r) jacr[r * nv + c] = a[r];
      }
    }
  }
}

}  // namespace

void RobotModel::update_kinematics(const VecJ& q) {
  if (kin_valid_ && q.size() == kin_q_.size() && q == kin_q_) return;  // exact (NaN never is)
  full_ = false;
  // The chain to the site alone: the position and rotation are mj_kinematics' bits, J and the
  // angular Jacobian mj_jacSite's to rounding. update() runs the full pass, which the dynamics
  // terms need (com positions, motion axes).
  ee_position_at(q, x_);
  chain_jacobian(m_.get(), d_.get(), site_, jacp_, jacr_);
  site_jacobian(J_);
  orientation();
  kin_q_ = q;
  kin_valid_ = true;
}

void RobotModel::ee_position_at(const VecJ& q, VecT& x) {
  // Only the MuJoCo scratch state changes: every term held is a member.
  scratch_at_update_ = false;
  for (int i = 0; i < n_; ++i) d_->qpos[m_->jnt_qposadr[i]] = q[i];
  site_kinematics(m_.get(), d_.get(), site_);
  x.resize(m_task_);
  for (int r = 0; r < m_task_; ++r) x[r] = d_->site_xpos[3 * site_ + cfg_.task_axes[r]];
}

void RobotModel::ee_frame_at(const VecJ& q, VecT& x, Eigen::Matrix3d& R) {
  ee_position_at(q, x);
  site_rotation(R);
}

const VecT& RobotModel::jdot_qdot() const {
  // Memoized: logically const (the terms are those of the last update), the MuJoCo scratch
  // state and the cache change.
  if (!jdot_valid_) const_cast<RobotModel*>(this)->compute_jdot_qdot();
  return jdot_qd_;
}

void RobotModel::compute_jdot_qdot() {
  jdot_valid_ = true;
  if (last_q_.size() != n_ || last_qd_.size() != n_) {  // no update() yet
    jdot_qd_.setZero(m_task_);
    return;
  }
  // J-dot q-dot is the site's acceleration at zero joint acceleration: MuJoCo's forward
  // recursion of body accelerations (mj_rnePostConstraint: c_acc = c_acc(parent) + cdof_dot qd +
  // cdof qdd, with qdd = 0) turned into the point's classical acceleration
  // (mj_objectAcceleration adds omega x v). The recursion starts from -gravity at the world
  // body, which is added back. It needs the state of the last update (kinematics, com
  // positions, com velocities), which the scratch data still hold unless another evaluation
  // came between.
  if (!scratch_at_update_) {
    for (int i = 0; i < n_; ++i) {
      d_->qpos[m_->jnt_qposadr[i]] = last_q_[i];
      d_->qvel[i] = last_qd_[i];
    }
    mj_kinematics(m_.get(), d_.get());
    mj_comPos(m_.get(), d_.get());
    mj_comVel(m_.get(), d_.get());
    scratch_at_update_ = true;
  }
  for (int i = 0; i < m_->nv; ++i) d_->qacc[i] = 0.0;
  mj_rnePostConstraint(m_.get(), d_.get());
  mjtNum acc[6];
  mj_objectAcceleration(m_.get(), d_.get(), mjOBJ_SITE, site_, acc, 0);
  jdot_qd_.resize(m_task_);
  for (int r = 0; r < m_task_; ++r) {
    const int axis = cfg_.task_axes[r];
    jdot_qd_[r] = acc[3 + axis] + m_->opt.gravity[axis];
  }
}

namespace {

void gravity_by_subtrees(const mjModel* m, const mjData* d, VecJ& g) {
  // g(q) in closed form: each joint carries the weight of the bodies beyond it, which acts at
  // their centre of mass. The bias holds minus the generalized gravity force:
  //   hinge i: g_i = -a_i . ((c_i - p_i) x m_i g_w),   slide i: g_i = -a_i . (m_i g_w),
  // with a_i, p_i the joint's world axis and anchor (mj_kinematics), c_i, m_i the centre of mass
  // and mass of the subtree the joint moves (mj_comPos, the compiled model). It equals an RNE
  // pass at zero velocity (tests/model/test_robot_model.cpp checks both and KDL) without the
  // velocity and force recursions that pass would run.
  const bool off = (m->opt.disableflags & mjDSBL_GRAVITY) != 0;
  const Eigen::Vector3d gw =
      off ? Eigen::Vector3d::Zero()
          : Eigen::Vector3d(m->opt.gravity[0], m->opt.gravity[1], m->opt.gravity[2]);
  for (int j = 0; j < m->njnt; ++j) {
    const int b = m->jnt_bodyid[j];
    const Eigen::Map<const Eigen::Vector3d> axis(d->xaxis + 3 * j);
    const Eigen::Vector3d weight = m->body_subtreemass[b] * gw;
    double gen_force;
    if (m->jnt_type[j] == mjJNT_HINGE) {
      const Eigen::Map<const Eigen::Vector3d> anchor(d->xanchor + 3 * j);
      const Eigen::Map<const Eigen::Vector3d> com(d->subtree_com + 3 * b);
      gen_force = axis.dot((com - anchor).cross(weight));
    } else {
      gen_force = axis.dot(weight);
    }
    g[m->jnt_dofadr[j]] = -gen_force;
  }
}

}  // namespace

void RobotModel::update(const VecJ& q, const VecJ& qd) {
  // Exact equality only (a NaN never equals, so it is always evaluated).
  if (full_ && q.size() == last_q_.size() && qd.size() == last_qd_.size() && q == last_q_ &&
      qd == last_qd_)
    return;
  full_ = false;
  jdot_valid_ = false;
  evaluate_kinematics(q);
  mj_crb(m_.get(), d_.get());
  mj_fullM(m_.get(), fullM_, d_->qM);
  for (int r = 0; r < n_; ++r)
    for (int c = 0; c < n_; ++c) M_(r, c) = fullM_[r * n_ + c];

  gravity_by_subtrees(m_.get(), d_.get(), g_);
  for (int i = 0; i < n_; ++i) d_->qvel[i] = qd[i];
  mj_comVel(m_.get(), d_.get());
  mj_rne(m_.get(), d_.get(), 0, bias_.data());
  scratch_at_update_ = true;  // kinematics, com positions and com velocities of (q, qd)
  last_q_ = q;
  last_qd_ = qd;
  full_ = true;
}

}  // namespace rehab::model
