#include "rehab/model/two_link_arm.hpp"

#include <cmath>

namespace rehab::model {

void TwoLinkArm::add_point_mass_lower(double m, double r) {
  if (!(m > 0.0)) return;
  const double mt = m2 + m;
  const double c = (m2 * c2 + m * r) / mt;
  I2 = I2 + m2 * (c2 - c) * (c2 - c) + m * (r - c) * (r - c);
  c2 = c;
  m2 = mt;
}

void TwoLinkArm::terms(const VecJ& q, const VecJ& qd, const VecJ& qdd, VecJ& inertia,
                       VecJ& coriolis, VecJ& gravity) const {
  const double c2q = std::cos(q[1]), s2q = std::sin(q[1]);
  const double s1 = std::sin(q[0]), s12 = std::sin(q[0] + q[1]);
  const double M11 = I1 + m1 * c1 * c1 + I2 + m2 * (L1 * L1 + c2 * c2 + 2.0 * L1 * c2 * c2q);
  const double M12 = I2 + m2 * (c2 * c2 + L1 * c2 * c2q);
  const double M22 = I2 + m2 * c2 * c2;
  const double h = m2 * L1 * c2 * s2q;
  inertia.resize(2);
  coriolis.resize(2);
  gravity.resize(2);
  inertia[0] = M11 * qdd[0] + M12 * qdd[1];
  inertia[1] = M12 * qdd[0] + M22 * qdd[1];
  coriolis[0] = -h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
  coriolis[1] = h * qd[0] * qd[0];
  gravity[0] = kGravity * ((m1 * c1 + m2 * L1) * s1 + m2 * c2 * s12);
  gravity[1] = kGravity * m2 * c2 * s12;
}

VecJ TwoLinkArm::inverse_dynamics(const VecJ& q, const VecJ& qd, const VecJ& qdd) const {
  VecJ a, b, c;
  terms(q, qd, qdd, a, b, c);
  return a + b + c;
}

VecJ TwoLinkArm::gravity(const VecJ& q) const {
  const VecJ z = VecJ::Zero(2);
  VecJ a, b, c;
  terms(q, z, z, a, b, c);
  return c;
}

}  // namespace rehab::model
