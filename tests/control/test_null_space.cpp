// Fortineau 2020 eq. (5)-(6): the posture task projected into the null space of the vertical task
// cannot move the handle vertically. Checked on an inline 3-link planar arm in the vertical
// plane (closed-form Jacobian), in random configurations, for the identity weight of the paper
// and for a random positive definite one.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../alloc_counter.hpp"
#include "rehab/control/null_space.hpp"

using namespace rehab;

namespace {

/// z-row of the Jacobian of a planar 3R arm in the x-z plane: z = sum_i l_i sin(q_1 + .. + q_i),
/// so dz/dq_j = sum_{i >= j} l_i cos(q_1 + .. + q_i).
MatTJ z_row(const VecJ& q, const double (&l)[3]) {
  MatTJ A = MatTJ::Zero(1, 3);
  double phi = 0.0;
  double c[3];
  for (int i = 0; i < 3; ++i) {
    phi += q[i];
    c[i] = l[i] * std::cos(phi);
  }
  for (int j = 0; j < 3; ++j)
    for (int i = j; i < 3; ++i) A(0, j) += c[i];
  return A;
}

}  // namespace

TEST(NullSpace, PostureVelocityHasNoVerticalComponent) {
  // youBot joints 2-4 link lengths [m] (the order of magnitude matters, not the exact values).
  const double l[3] = {0.155, 0.135, 0.218};
  std::mt19937 rng(20201);
  std::uniform_real_distribution<double> angle(-2.5, 2.5), speed(-2.0, 2.0), u(-1.0, 1.0);
  int tried = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    VecJ q(3);
    for (int i = 0; i < 3; ++i) q[i] = angle(rng);
    const MatTJ A = z_row(q, l);
    if (A.norm() < 1e-3) continue;  // a singular configuration of the z task
    ++tried;
    // Weights: the paper's identity, and a random symmetric positive definite matrix.
    MatJ R(3, 3);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = u(rng);
    const MatJ W = R * R.transpose() + 0.1 * MatJ::Identity(3, 3);
    MatJ N_identity, N_weighted;
    control::null_space_projector(A, N_identity);
    control::null_space_projector(A, W, N_weighted);
    for (const MatJ* N : {&N_identity, &N_weighted}) {
      VecJ qd2(3);
      for (int i = 0; i < 3; ++i) qd2[i] = speed(rng);
      const double z_velocity = (A * (*N) * qd2)(0, 0);  // eq. (5): A qd_2p
      EXPECT_LT(std::abs(z_velocity), 1e-9) << "trial " << trial;
      // A projector of rank n - m = 2: idempotent, trace 2 (so it is not simply zero).
      EXPECT_LT(((*N) * (*N) - *N).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
      EXPECT_NEAR(N->trace(), 2.0, 1e-9) << "trial " << trial;
    }
    // With W = I the projector is symmetric (an orthogonal projection).
    EXPECT_LT((N_identity - N_identity.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_GT(tried, 900);
}

TEST(NullSpace, ProjectorDoesNotAllocate) {
  const double l[3] = {0.155, 0.135, 0.218};
  VecJ q(3);
  q << 0.3, -0.8, 0.5;
  const MatTJ A = z_row(q, l);
  const MatJ W = MatJ::Identity(3, 3) * 2.0;
  MatJ N(3, 3);
  const long n = test::count_allocations([&] {
    for (int k = 0; k < 100; ++k) {
      control::null_space_projector(A, W, N);
      control::null_space_projector(A, N);
    }
  });
  EXPECT_EQ(n, 0);
}
