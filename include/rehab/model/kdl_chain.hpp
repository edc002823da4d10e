// KdlChain: the device's serial chain in Orocos KDL (ChainDynParam, ChainJntToJacSolver), built
// from the same compiled MuJoCo model as RobotModel (the same mass scale and armature), so that
// the two give the same M(q), c(q, qd) + g(q), g(q) and task Jacobian. An independent
// implementation of rigid-body dynamics: the reference RobotModel is tested and benchmarked
// against (tests/model/test_kdl_chain.cpp, `rehab bench`), not used by any controller.
//
// Mapping (MuJoCo -> KDL), body by body from the world to the ee site's body:
//  - a body's frame relative to its parent, T = (body_pos, body_quat), is the segment's f_tip;
//  - its one hinge or slide joint at jnt_pos along jnt_axis (body frame) is a KDL RotAxis or
//    TransAxis joint with origin T jnt_pos and axis R jnt_axis (parent frame): MuJoCo moves the
//    body by T then the joint, KDL by the joint then f_tip, the same pose;
//  - the body's inertia (body_mass, body_ipos, body_inertia along body_iquat) is the segment's
//    RigidBodyInertia about its centre of mass, in the body frame; a body without a joint is a
//    Fixed segment; the joint's armature is the KDL joint's inertia;
//  - bodies off the path to the site must carry no joint (their inertia is added to their
//    parent's segment); the ee site is a last Fixed segment at site_pos, site_quat.
#pragma once

#include <memory>

#include "rehab/core/types.hpp"
#include "rehab/model/robot_model.hpp"

namespace KDL {
class Chain;
class ChainDynParam;
class ChainJntToJacSolver;
class JntArray;
class JntSpaceInertiaMatrix;
class Jacobian;
}  // namespace KDL

namespace rehab::model {

class KdlChain {
 public:
  /// From RobotModel's compiled model. Throws ConfigError if the model is no serial chain.
  explicit KdlChain(const RobotModel& model);
  ~KdlChain();
  KdlChain(const KdlChain&) = delete;
  KdlChain& operator=(const KdlChain&) = delete;

  /// Evaluates M, c + g, g and the task Jacobian at (q, qd).
  void update(const VecJ& q, const VecJ& qd);
  const MatJ& mass_matrix() const { return M_; }  ///< (n x n) incl. armature
  const VecJ& bias() const { return bias_; }      ///< (n x 1) c(q, qd) + g(q)
  const VecJ& gravity() const { return g_; }      ///< (n x 1) g(q)
  const MatTJ& jacobian() const { return J_; }    ///< (m x n) translational, task rows
  int segments() const;

 private:
  struct Kdl;
  std::unique_ptr<Kdl> kdl_;
  std::vector<int> task_axes_;
  int n_ = 0;
  MatJ M_;
  VecJ bias_, g_;
  MatTJ J_;
};

}  // namespace rehab::model
