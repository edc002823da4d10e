// RobotModel against the closed forms of a textbook planar 2R arm (tests/data/two-link), and the
// generalized inertia ellipse against its closed form.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/core/random.hpp"
#include "rehab/model/ellipses.hpp"
#include "rehab/model/robot_model.hpp"

using namespace rehab;

namespace {

struct TwoLink {
  double l1 = 0.3, lc1 = 0.15, m1 = 2.0, I1 = 0.02, l2 = 0.25, lc2 = 0.1, m2 = 1.5, I2 = 0.01;
  double g = 9.81;

  MatJ M(double q2) const {
    MatJ M(2, 2);
    const double c2 = std::cos(q2);
    M(0, 0) = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + I2;
    M(0, 1) = M(1, 0) = m2 * (lc2 * lc2 + l1 * lc2 * c2) + I2;
    M(1, 1) = m2 * lc2 * lc2 + I2;
    return M;
  }
  VecJ coriolis(double q2, double qd1, double qd2) const {
    const double h = m2 * l1 * lc2 * std::sin(q2);
    VecJ c(2);
    c << -h * (2 * qd1 * qd2 + qd2 * qd2), h * qd1 * qd1;
    return c;
  }
  VecJ gravity(double q1, double q2) const {  // gravity along -y, in the plane
    VecJ G(2);
    G << (m1 * lc1 + m2 * l1) * g * std::cos(q1) + m2 * lc2 * g * std::cos(q1 + q2),
        m2 * lc2 * g * std::cos(q1 + q2);
    return G;
  }
  MatTJ J(double q1, double q2) const {
    MatTJ J(2, 2);
    const double s1 = std::sin(q1), c1 = std::cos(q1), s12 = std::sin(q1 + q2),
                 c12 = std::cos(q1 + q2);
    J << -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12;
    return J;
  }
  VecT jdot_qdot(double q1, double q2, double qd1, double qd2) const {
    const double w = qd1 + qd2;
    VecT a(2);
    a << -l1 * std::cos(q1) * qd1 * qd1 - l2 * std::cos(q1 + q2) * w * w,
        -l1 * std::sin(q1) * qd1 * qd1 - l2 * std::sin(q1 + q2) * w * w;
    return a;
  }
};

model::Device two_link() {
  return model::load_device(test::data_path("two-link"));
}

/// A configuration drawn uniformly within the device's joint range.
VecJ random_pose(const model::DeviceConfig& cfg, core::RandomStream& rng) {
  VecJ q(cfg.dofs);
  for (int j = 0; j < cfg.dofs; ++j) {
    const double lo = cfg.safety.joint_position_min[j], hi = cfg.safety.joint_position_max[j];
    q[j] = lo + (hi - lo) * rng.uniform();
  }
  return q;
}

/// A state drawn uniformly within the device's joint range and velocity limits.
void random_state(const model::DeviceConfig& cfg, core::RandomStream& rng, VecJ& q, VecJ& qd) {
  q.resize(cfg.dofs);
  qd.resize(cfg.dofs);
  for (int j = 0; j < cfg.dofs; ++j) {
    const double lo = cfg.safety.joint_position_min[j], hi = cfg.safety.joint_position_max[j];
    q[j] = lo + (hi - lo) * rng.uniform();
    qd[j] = cfg.safety.max_joint_velocity[j] * rng.symmetric();
  }
}

}  // namespace

TEST(RobotModel, TwoLinkTermsMatchClosedForm) {
  const auto dev = two_link();
  model::RobotModel rm(dev.config, 1.0);
  const TwoLink arm;
  for (const auto& [q1, q2, qd1, qd2] : std::vector<std::array<double, 4>>{{0.3, 0.7, 0.5, -1.2},
                                                                           {-1.0, 2.1, -2.0, 0.4},
                                                                           {0.0, 0.0, 0.0, 0.0},
                                                                           {2.5, -1.4, 1.1, 1.7}}) {
    VecJ q(2), qd(2);
    q << q1, q2;
    qd << qd1, qd2;
    rm.update(q, qd);
    EXPECT_TRUE(test::all_near(rm.mass_matrix(), arm.M(q2), 1e-12));
    EXPECT_TRUE(test::all_near(rm.gravity(), arm.gravity(q1, q2), 1e-12));
    EXPECT_TRUE(
        test::all_near(rm.bias(), VecJ(arm.gravity(q1, q2) + arm.coriolis(q2, qd1, qd2)), 1e-12));
    EXPECT_TRUE(test::all_near(rm.jacobian(), arm.J(q1, q2), 1e-12));
    VecT x(2);
    x << arm.l1 * std::cos(q1) + arm.l2 * std::cos(q1 + q2),
        arm.l1 * std::sin(q1) + arm.l2 * std::sin(q1 + q2);
    EXPECT_TRUE(test::all_near(rm.ee_position(), x, 1e-12));
    // Central difference along qd: O(e^2) with e |qd| = 1e-6.
    EXPECT_TRUE(test::all_near(rm.jdot_qdot(), arm.jdot_qdot(q1, q2, qd1, qd2), 1e-6));
  }
}

TEST(Ellipses, TwoLinkLambdaMatchesClosedFormAndVariesWithConfiguration) {
  const auto dev = two_link();
  model::RobotModel rm(dev.config, 1.0);
  const TwoLink arm;
  double k_prev = 0.0;
  for (double q2 : {0.4, 1.0, 1.6, 2.2}) {
    VecJ q(2);
    q << 0.2, q2;
    rm.update(q, VecJ::Zero(2));
    const auto e = model::analyze_ellipses(rm.jacobian(), rm.mass_matrix(), VecJ::Ones(2));
    // Closed form: Lambda = J^-T M J^-1 for a square, non-singular J.
    const MatTJ J = arm.J(0.2, q2);
    const MatT Jinv = J.inverse();
    const MatT lambda = Jinv.transpose() * arm.M(q2) * Jinv;
    EXPECT_TRUE(test::all_near(e.lambda, lambda, 1e-9));
    EXPECT_GT(e.inertia_condition, 1.0 + 1e-3);
    EXPECT_GT(std::abs(e.inertia_condition - k_prev), 1e-3) << "condition must change with q";
    k_prev = e.inertia_condition;
    // Eigen-decomposition consistency: norm is the largest eigenvalue.
    Eigen::SelfAdjointEigenSolver<MatT> eig(lambda);
    EXPECT_TRUE(test::near(e.inertia_norm, eig.eigenvalues().maxCoeff(), 1e-9));
  }
}

TEST(Ellipses, CbmMotusIsIsotropicWithClosedFormAcceleration) {
  const auto dev = model::load_device("cbm-motus");
  model::RobotModel nominal(dev.config, 1.0);
  for (double x : {-0.14, 0.0, 0.1}) {
    VecJ q(2);
    q << x, -x / 2;
    nominal.update(q, VecJ::Zero(2));
    const auto e = model::analyze_ellipses(nominal.jacobian(), nominal.mass_matrix(),
                                           dev.config.peak_joint_effort());
    // m + I/R^2 = 0.90 + 0.6844 + 2.76e-4 / 0.025^2 = 2.026 kg on both axes (Zollo sec. 3.1).
    EXPECT_TRUE(test::near(e.inertia_norm, 2.026, 1e-9));
    EXPECT_TRUE(test::near(e.inertia_condition, 1.0, 1e-9));
    // E_v = Lambda / F_peak with F_peak = 5 N m / 0.025 m = 200 N.
    EXPECT_TRUE(test::near(e.accel_norm, 2.026 / 200.0, 1e-12));
    EXPECT_TRUE(test::near(e.isotropic_accel, 200.0 / 2.026, 1e-9));
    EXPECT_TRUE(test::near(e.max_accel, std::sqrt(2.0) * 200.0 / 2.026, 1e-6));
  }
}

TEST(RobotModel, ControllerModelCarriesTheStatedMassError) {
  const auto dev = model::load_device("cbm-motus");
  model::RobotModel controller(dev.config);  // model.mass_scale = 1.05
  controller.update(VecJ::Zero(2), VecJ::Zero(2));
  // Moving masses scale by 1.05; the datasheet rotor inertia does not.
  EXPECT_TRUE(test::near(controller.mass_matrix()(0, 0), 1.5844 * 1.05 + 0.4416, 1e-9));
}

// update() at the state it already holds keeps its terms; at any other state, or after
// update_kinematics elsewhere, it recomputes: every term equals a fresh model's at the last
// state (J-dot q-dot included, computed on demand).
TEST(RobotModel, RepeatedUpdateAtTheSameStateKeepsTermsAndAnyOtherRecomputes) {
  const auto dev = model::load_device("tti-exo");
  model::RobotModel shared(dev.config), fresh(dev.config);
  VecJ a(2), b(2), va(2), vb(2);
  a << 0.4, 0.9;
  b << 0.7, 0.2;
  va << 0.3, -0.5;
  vb << -0.2, 0.6;
  auto same_as_fresh = [&](const VecJ& q, const VecJ& qd) {
    fresh.update(q, qd);
    return shared.mass_matrix() == fresh.mass_matrix() && shared.bias() == fresh.bias() &&
           shared.gravity() == fresh.gravity() && shared.jacobian() == fresh.jacobian() &&
           shared.jdot_qdot() == fresh.jdot_qdot() && shared.ee_position() == fresh.ee_position();
  };
  shared.update(a, va);
  shared.update(a, va);
  EXPECT_TRUE(same_as_fresh(a, va));
  shared.update(a, vb);  // same q, other velocity
  EXPECT_TRUE(same_as_fresh(a, vb));
  shared.update(b, vb);
  shared.update_kinematics(a);  // the kinematics move to a; the next full update must too
  shared.update(b, vb);
  EXPECT_TRUE(same_as_fresh(b, vb));
  VecJ nan = b;
  nan[0] = std::nan("");
  shared.update(nan, vb);
  shared.update(b, vb);
  EXPECT_TRUE(same_as_fresh(b, vb));
  // The kinematics alone: kept at the q held, recomputed at another; a full update after them
  // at a state whose kinematics are held still computes the dynamics.
  shared.update_kinematics(b);
  EXPECT_TRUE(same_as_fresh(b, vb));
  shared.update_kinematics(a);
  fresh.update_kinematics(a);
  EXPECT_EQ(shared.jacobian(), fresh.jacobian());
  EXPECT_EQ(shared.ee_position(), fresh.ee_position());
  EXPECT_EQ(shared.ee_rotation(), fresh.ee_rotation());
  shared.update(a, va);
  EXPECT_TRUE(same_as_fresh(a, va));
  // Forward kinematics into outputs leaves the terms held alone.
  VecT x;
  Eigen::Matrix3d R;
  shared.ee_frame_at(b, x, R);
  EXPECT_TRUE(same_as_fresh(a, va));
  fresh.update_kinematics(b);
  EXPECT_EQ(x, fresh.ee_position());
  EXPECT_EQ(R, fresh.ee_rotation());
}

// J-dot q-dot (the site's acceleration at zero joint acceleration, from MuJoCo's acceleration
// recursion) against an independent central difference of the task Jacobian along qd,
// (J(q + e qd) - J(q - e qd)) qd / (2 e), on every built-in device at random states; also after
// another evaluation has moved the model's scratch state.
TEST(RobotModel, JdotQdotMatchesACentralDifferenceOfTheJacobian) {
  for (const auto& name : model::builtin_device_names()) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    model::RobotModel m(cfg), fd(cfg);
    core::RandomStream rng(11, 3);
    for (int k = 0; k < 20; ++k) {
      VecJ q, qd;
      random_state(cfg, rng, q, qd);
      m.update(q, qd);
      if (k % 2) {  // the scratch state moved: it must be restored first
        VecT x;
        m.ee_position_at(q + VecJ::Constant(cfg.dofs, 0.1), x);
      }
      const VecT analytic = m.jdot_qdot();
      const double e = 1e-6 / qd.cwiseAbs().maxCoeff();
      fd.update_kinematics(q + e * qd);
      const MatTJ Jp = fd.jacobian();
      fd.update_kinematics(q - e * qd);
      const VecT numeric = (Jp - fd.jacobian()) * qd / (2.0 * e);
      const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
      EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-6 * scale)
          << name << " state " << k << ": " << analytic.transpose() << " vs "
          << numeric.transpose();
    }
    m.update(VecJ::Zero(cfg.dofs) +
                 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max),
             VecJ::Zero(cfg.dofs));
    EXPECT_EQ(m.jdot_qdot().cwiseAbs().maxCoeff(), 0.0) << name << ": at rest";
  }
}

TEST(RobotModel, GravityBySubtreesIsTheBiasAtRestOnEveryDevice) {
  // g(q) comes from the subtrees' weights (robot_model.cpp); MuJoCo's RNE at zero velocity is an
  // independent route to the same vector; at speed, the bias minus g is the Coriolis and
  // centrifugal part, quadratic in the velocity.
  for (const auto& name : model::builtin_device_names()) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    model::RobotModel m(cfg);
    core::RandomStream rng(5, 7);
    for (int k = 0; k < 20; ++k) {
      VecJ q, qd;
      random_state(cfg, rng, q, qd);
      m.update(q, VecJ::Zero(cfg.dofs));
      const VecJ g = m.gravity();
      const double scale = std::max(1.0, g.cwiseAbs().maxCoeff());
      EXPECT_LT((m.bias() - g).cwiseAbs().maxCoeff(), 1e-12 * scale) << name << " pose " << k;
      // c(q, s qd) = s^2 c(q, qd): the velocity part is quadratic, gravity does not move.
      m.update(q, qd);
      const VecJ c1 = m.bias() - m.gravity();
      EXPECT_EQ(m.gravity(), g) << name << ": g depends on q alone";
      m.update(q, 2.0 * qd);
      const VecJ c2 = m.bias() - m.gravity();
      const double cs = std::max(1.0, c2.cwiseAbs().maxCoeff());
      EXPECT_LT((c2 - 4.0 * c1).cwiseAbs().maxCoeff(), 1e-11 * cs) << name << " pose " << k;
    }
  }
}

TEST(RobotModel, KinematicsAloneAgreeWithTheFullUpdateOnEveryDevice) {
  // update_kinematics and ee_frame_at walk the chain to the site alone (J from the joints'
  // frames); update() runs MuJoCo's full pass (mj_kinematics over every body) and mj_jacSite.
  // Position and rotation: the same bits; the Jacobians: the same to rounding.
  for (const auto& name : model::builtin_device_names()) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    model::RobotModel chain(cfg), frame(cfg), full(cfg);
    core::RandomStream rng(23, 4);
    for (int k = 0; k < 50; ++k) {
      const VecJ q = random_pose(cfg, rng);
      chain.update_kinematics(q);
      VecT x;
      Eigen::Matrix3d R;
      frame.ee_frame_at(q, x, R);  // a fresh model first: its world frame must be set too
      full.update(q, VecJ::Zero(cfg.dofs));
      EXPECT_EQ(x, full.ee_position()) << name << " pose " << k;
      EXPECT_EQ(R, full.ee_rotation()) << name << " pose " << k;
      EXPECT_EQ(chain.ee_position(), full.ee_position()) << name << " pose " << k;
      EXPECT_EQ(chain.ee_rotation(), full.ee_rotation()) << name << " pose " << k;
      EXPECT_LT((chain.jacobian() - full.jacobian()).cwiseAbs().maxCoeff(), 1e-14)
          << name << " pose " << k;
      EXPECT_LT((chain.angular_jacobian() - full.angular_jacobian()).cwiseAbs().maxCoeff(), 1e-14)
          << name << " pose " << k;
    }
  }
}
