// Reference trajectories. Minimum-jerk point-to-point motion (Flash & Hogan 1985), the quintic
// Zollo 2011 uses for the clock exercise (sec. 6.2):
//   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t/T, x = x0 + (x1 - x0) s.
#pragma once

#include "rehab/control/controller.hpp"

namespace rehab::task {

/// Fills position, velocity and acceleration of a minimum-jerk move from x0 to x1 in time T at
/// time t (clamped to [0, T]).
void minimum_jerk(const VecT& x0, const VecT& x1, double T, double t, control::Reference& r);

}  // namespace rehab::task
