// RobotModel (MuJoCo) against Orocos KDL on the same chain (model/kdl_chain.hpp): two
// independent rigid-body implementations give the same M(q), c(q, qd) + g(q), g(q) and task
// Jacobian to 1e-9 on every built-in device, at random states (seeded).
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "rehab/core/random.hpp"
#include "rehab/model/kdl_chain.hpp"
#include "rehab/model/robot_model.hpp"

using namespace rehab;

TEST(KdlChain, RobotModelAndKdlAgreeOnEveryDeviceTo1e9) {
  core::RandomStream rng(11, 2);
  for (const char* name : {"cbm-motus", "tti-exo", "youbot-planar", "rehab-exos"}) {
    const auto dev = model::load_device(name);
    const auto& cfg = dev.config;
    model::RobotModel ours(cfg);
    model::KdlChain kdl(ours);
    const int n = cfg.dofs;
    for (int trial = 0; trial < 20; ++trial) {
      VecJ q(n), qd(n);
      for (int j = 0; j < n; ++j) {
        const double lo = cfg.safety.joint_position_min[j], hi = cfg.safety.joint_position_max[j];
        q[j] = lo + (hi - lo) * rng.uniform();
        qd[j] = cfg.safety.max_joint_velocity[j] * rng.symmetric();
      }
      ours.update(q, qd);
      kdl.update(q, qd);
      // Relative to each term's scale (at least 1 in its unit).
      auto scale = [](const auto& a) { return std::max(1.0, a.cwiseAbs().maxCoeff()); };
      EXPECT_LE((ours.mass_matrix() - kdl.mass_matrix()).cwiseAbs().maxCoeff(),
                1e-9 * scale(ours.mass_matrix()))
          << name << " M, trial " << trial << "\n"
          << ours.mass_matrix() << "\nvs\n"
          << kdl.mass_matrix();
      EXPECT_LE((ours.gravity() - kdl.gravity()).cwiseAbs().maxCoeff(),
                1e-9 * scale(ours.gravity()))
          << name << " g, trial " << trial << "\n"
          << ours.gravity().transpose() << "\nvs\n"
          << kdl.gravity().transpose();
      EXPECT_LE((ours.bias() - kdl.bias()).cwiseAbs().maxCoeff(), 1e-9 * scale(ours.bias()))
          << name << " c + g, trial " << trial << "\n"
          << ours.bias().transpose() << "\nvs\n"
          << kdl.bias().transpose();
      EXPECT_LE((ours.jacobian() - kdl.jacobian()).cwiseAbs().maxCoeff(), 1e-9)
          << name << " J, trial " << trial << "\n"
          << ours.jacobian() << "\nvs\n"
          << kdl.jacobian();
    }
  }
}
