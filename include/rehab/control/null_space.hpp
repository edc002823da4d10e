// Null-space projection of a secondary joint-velocity task (Fortineau 2020 sec. III-B, eq. 5-6):
//   qd_2p = N qd_2,   N = I - A^{W+} A,   A^{W+} = W^-1 A^T (A W^-1 A^T)^-1            (5), (6)
// A (m x n, m < n) is the main task's Jacobian (for the ball-bouncing arm the z-row of J), W a
// symmetric positive definite weight (the paper: the identity; the joint-space inertia gives the
// dynamically consistent version). Then A qd_2p = 0 for every qd_2: the posture task cannot move
// the main task. The text conversion garbled eq. (6); rebuilt as the standard weighted
// pseudo-inverse, the paper naming its weight "I, the identity". Real-time safe (fixed-size
// matrices, no allocation).
#pragma once

#include "rehab/core/types.hpp"

namespace rehab::control {

/// N = I - A^{W+} A (eq. 6). `A` must have full row rank and fewer rows than columns; `W` is
/// n x n symmetric positive definite.
void null_space_projector(const MatTJ& A, const MatJ& W, MatJ& N);
/// The same with W = I (the paper's choice).
void null_space_projector(const MatTJ& A, MatJ& N);

}  // namespace rehab::control
