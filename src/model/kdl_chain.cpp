#include "rehab/model/kdl_chain.hpp"

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <kdl/segment.hpp>
#include <string>
#include <vector>

#include "rehab/core/error.hpp"

namespace rehab::model {
namespace {

// MuJoCo stores quaternions as (w, x, y, z).
KDL::Frame frame(const mjtNum* pos, const mjtNum* quat) {
  return KDL::Frame(KDL::Rotation::Quaternion(quat[1], quat[2], quat[3], quat[0]),
                    KDL::Vector(pos[0], pos[1], pos[2]));
}

// A body's inertia in its own frame: mass at body_ipos, principal moments along body_iquat.
KDL::RigidBodyInertia body_inertia(const mjModel& m, int b) {
  const mjtNum* I = m.body_inertia + 3 * b;
  const KDL::RigidBodyInertia principal(m.body_mass[b], KDL::Vector::Zero(),
                                        KDL::RotationalInertia(I[0], I[1], I[2], 0, 0, 0));
  return frame(m.body_ipos + 3 * b, m.body_iquat + 4 * b) * principal;
}

}  // namespace

struct KdlChain::Kdl {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainDynParam> dyn;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
  KDL::JntArray q, qd, c, g;
  KDL::JntSpaceInertiaMatrix M;
  KDL::Jacobian J;
};

KdlChain::KdlChain(const RobotModel& model) : kdl_(std::make_unique<Kdl>()) {
  const mjModel& m = model.mujoco_model();
  const std::string& where = model.config().model_path;
  const int site = model.ee_site();
  n_ = model.dofs();
  task_axes_ = model.config().task_axes;

  // The path from the world to the site's body.
  std::vector<int> path;
  for (int b = m.site_bodyid[site]; b > 0; b = m.body_parentid[b]) path.insert(path.begin(), b);
  std::vector<bool> on_path(m.nbody, false);
  on_path[0] = true;
  for (int b : path) on_path[b] = true;

  // Each path body's inertia, with the joint-free bodies hanging off it added.
  std::vector<KDL::RigidBodyInertia> inertia(m.nbody, KDL::RigidBodyInertia::Zero());
  for (int b : path) inertia[b] = body_inertia(m, b);
  for (int b = 1; b < m.nbody; ++b) {
    if (on_path[b]) continue;
    KDL::Frame in_anchor = KDL::Frame::Identity();
    int a = b;
    while (!on_path[a]) {
      if (m.body_jntnum[a] != 0)
        throw ConfigError(where, "kinematics",
                          "not a serial chain: body " + std::to_string(a) +
                              " off the path to the ee site has a joint (KdlChain)");
      in_anchor = frame(m.body_pos + 3 * a, m.body_quat + 4 * a) * in_anchor;
      a = m.body_parentid[a];
    }
    if (a > 0) inertia[a] = inertia[a] + in_anchor * body_inertia(m, b);
  }

  int moving = 0;
  for (int b : path) {
    const KDL::Frame T = frame(m.body_pos + 3 * b, m.body_quat + 4 * b);
    KDL::Joint joint(KDL::Joint::Fixed);
    if (m.body_jntnum[b] > 1)
      throw ConfigError(where, "kinematics",
                        "body " + std::to_string(b) + " has more than one joint (KdlChain)");
    if (m.body_jntnum[b] == 1) {
      const int j = m.body_jntadr[b];
      if (j != moving)
        throw ConfigError(where, "kinematics", "joints out of chain order (KdlChain)");
      const mjtNum* p = m.jnt_pos + 3 * j;
      const mjtNum* ax = m.jnt_axis + 3 * j;
      const KDL::Vector origin = T * KDL::Vector(p[0], p[1], p[2]);
      const KDL::Vector axis = T.M * KDL::Vector(ax[0], ax[1], ax[2]);
      const double armature = m.dof_armature[m.jnt_dofadr[j]];
      if (m.jnt_type[j] == mjJNT_HINGE)
        joint = KDL::Joint(origin, axis, KDL::Joint::RotAxis, 1.0, 0.0, armature);
      else if (m.jnt_type[j] == mjJNT_SLIDE)
        joint = KDL::Joint(origin, axis, KDL::Joint::TransAxis, 1.0, 0.0, armature);
      else
        throw ConfigError(where, "kinematics", "only hinge and slide joints (KdlChain)");
      ++moving;
    }
    kdl_->chain.addSegment(KDL::Segment(joint, T, inertia[b]));
  }
  if (moving != n_)
    throw ConfigError(where, "kinematics", "the ee site's chain does not hold every joint");
  kdl_->chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed),
                                      frame(m.site_pos + 3 * site, m.site_quat + 4 * site)));

  const mjtNum* gv = m.opt.gravity;
  kdl_->dyn = std::make_unique<KDL::ChainDynParam>(kdl_->chain, KDL::Vector(gv[0], gv[1], gv[2]));
  kdl_->jac = std::make_unique<KDL::ChainJntToJacSolver>(kdl_->chain);
  kdl_->q.resize(n_);
  kdl_->qd.resize(n_);
  kdl_->c.resize(n_);
  kdl_->g.resize(n_);
  kdl_->M.resize(n_);
  kdl_->J.resize(n_);
  M_.setZero(n_, n_);
  bias_.setZero(n_);
  g_.setZero(n_);
  J_.setZero(static_cast<int>(task_axes_.size()), n_);
}

KdlChain::~KdlChain() = default;

int KdlChain::segments() const {
  return static_cast<int>(kdl_->chain.getNrOfSegments());
}

void KdlChain::update(const VecJ& q, const VecJ& qd) {
  auto& k = *kdl_;
  for (int i = 0; i < n_; ++i) k.q(i) = q[i], k.qd(i) = qd[i];
  k.dyn->JntToMass(k.q, k.M);
  k.dyn->JntToCoriolis(k.q, k.qd, k.c);
  k.dyn->JntToGravity(k.q, k.g);
  k.jac->JntToJac(k.q, k.J);
  for (int r = 0; r < n_; ++r) {
    for (int c = 0; c < n_; ++c) M_(r, c) = k.M(r, c);
    g_[r] = k.g(r);  // tau = M qdd + C + G: the torque that balances gravity, as MuJoCo's
    bias_[r] = k.c(r) + g_[r];
  }
  for (size_t r = 0; r < task_axes_.size(); ++r)
    for (int c = 0; c < n_; ++c) J_(static_cast<int>(r), c) = k.J(task_axes_[r], c);
}

}  // namespace rehab::model
