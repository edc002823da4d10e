#include "rehab/task/trajectory.hpp"

#include <algorithm>

namespace rehab::task {

void minimum_jerk(const VecT& x0, const VecT& x1, double T, double t, control::Reference& r) {
  const double tau = std::clamp(t / T, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  const double s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  const double sd = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / T;
  const double sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (T * T);
  r.x = x0 + (x1 - x0) * s;
  r.xd = (x1 - x0) * sd;
  r.xdd = (x1 - x0) * sdd;
}

}  // namespace rehab::task
