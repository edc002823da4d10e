// RobotModel against the closed forms of a textbook planar 2R arm (tests/data/two-link), and the
// generalized inertia ellipse against its closed form.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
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
