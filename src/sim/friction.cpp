#include "rehab/sim/friction.hpp"

#include <cmath>

namespace rehab::sim {

double LuGreFriction::coulomb(int j, double sign) const {
  const double a = p_.direction_asymmetry[j];
  return coulomb_factor_[j] * p_.coulomb[j] * (sign >= 0.0 ? 1.0 + a : 1.0 - a);
}

double LuGreFriction::viscous(int j, double sign) const {
  const double a = p_.viscous_direction_asymmetry[j];
  return viscous_factor_[j] * p_.viscous[j] * (sign >= 0.0 ? 1.0 + a : 1.0 - a);
}

double LuGreFriction::stribeck(int j, double v) const {
  const double fc = coulomb(j, v);
  const double fs = fc * p_.stribeck_ratio[j];
  const double r = v / p_.stribeck_velocity[j];
  return fc + (fs - fc) * std::exp(-r * r);
}

double LuGreFriction::steady_state(int j, double v) const {
  const double s = v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
  return stribeck(j, v) * s + viscous(j, v) * v;
}

const VecJ& LuGreFriction::step(const VecJ& v, double dt) {
  const int n = static_cast<int>(v.size());
  f_.resize(n);
  for (int j = 0; j < n; ++j) {
    const double g = std::max(stribeck(j, v[j]), 1e-9);
    const double s0 = p_.bristle_stiffness[j];
    const double z_old = z_[j];
    z_[j] = (z_old + v[j] * dt) / (1.0 + s0 * std::abs(v[j]) * dt / g);
    const double zdot = (z_[j] - z_old) / dt;
    f_[j] = s0 * z_[j] + p_.bristle_damping[j] * zdot + viscous(j, v[j]) * v[j];
  }
  return f_;
}

}  // namespace rehab::sim
