#include "rehab/sim/plant_truth.hpp"

#include "rehab/core/json.hpp"
#include "rehab/core/random.hpp"

namespace rehab::sim {
namespace {

VecJ list(const core::ParamTree& p, const std::string& key, int n) {
  return to_eigen<VecJ>(p.numbers(key, n));
}

/// Levels by direction drawn independently: +: L (1 + a)(1 + s u1), -: L (1 - a)(1 + s u2);
/// returns the new mean and asymmetry in `level` and `asym`.
void draw_directional(double& level, double& asym, double spread, core::RandomStream& rng) {
  const double pos = level * (1.0 + asym) * (1.0 + spread * rng.symmetric());
  const double neg = level * (1.0 - asym) * (1.0 + spread * rng.symmetric());
  if (pos + neg <= 0.0) return;  // no friction on this joint: nothing to vary
  level = 0.5 * (pos + neg);
  asym = (pos - neg) / (pos + neg);
}

}  // namespace

PlantTruth nominal_unit(const model::Device& dev) {
  // The tree was validated against the schema at load (ranges, lengths per joint).
  const core::ParamTree& p = dev.plant;
  const int n = dev.config.dofs;
  PlantTruth u;
  u.mass_scale = p.number("mass_scale");
  u.body_mass.fill(1.0);
  u.body_com.fill(1.0);
  u.body_inertia.fill(1.0);
  u.rotor_inertia_factor = VecJ::Ones(n);
  u.torque_constant_factor = VecJ::Ones(n);
  u.current_offset_a = VecJ::Zero(n);
  auto& f = u.friction;
  f.coulomb = list(p, "friction.coulomb", n);
  f.viscous = list(p, "friction.viscous", n);
  f.direction_asymmetry = list(p, "friction.direction_asymmetry", n);
  f.viscous_direction_asymmetry = list(p, "friction.viscous_direction_asymmetry", n);
  f.stribeck_ratio = list(p, "friction.stribeck_ratio", n);
  f.stribeck_velocity = list(p, "friction.stribeck_velocity", n);
  f.bristle_stiffness = list(p, "friction.bristle_stiffness", n);
  f.bristle_damping = list(p, "friction.bristle_damping", n);
  auto& fv = u.friction_variation;
  fv.ripple_amplitude = list(p, "friction_ripple.amplitude", n);
  fv.ripple_wavelength = list(p, "friction_ripple.wavelength", n);
  fv.ripple_phase = VecJ::Zero(n);
  fv.coulomb_warmup_drop = p.number("warmup.coulomb_drop");
  fv.viscous_warmup_drop = p.number("warmup.viscous_drop");
  fv.warmup_time_constant_s = p.number("warmup.time_constant_s");
  u.cogging.amplitude_nm = list(p, "cogging.amplitude_nm", n);
  u.cogging.periods_per_rev = list(p, "cogging.periods_per_rev", n);
  u.cogging.phase = VecJ::Zero(n);
  if (p.has("force_torque.handle_mass_kg")) {
    u.force_torque.present = true;
    u.force_torque.handle_mass_kg = p.number("force_torque.handle_mass_kg");
  }
  if (p.has("elastic.stiffness_nm_per_rad")) {
    auto& e = u.elastic;
    e.present = true;
    e.stiffness = list(p, "elastic.stiffness_nm_per_rad", n);
    e.damping = list(p, "elastic.damping_nms_per_rad", n);
    e.sensor_bias_nm = VecJ::Zero(n);
    e.crosstalk_sensitivity = list(p, "joint_torque.crosstalk_sensitivity", n);
    e.crosstalk_direction_rad = VecJ::Zero(n);
    e.mounting_error_nm = list(p, "joint_torque.mounting_error_nm", n);
    e.mounting_phase_rad = VecJ::Zero(n);
  }
  return u;
}

PlantTruth draw_unit(const model::Device& dev, uint64_t seed) {
  PlantTruth u = nominal_unit(dev);
  const core::ParamTree& p = dev.plant;
  const double scale = p.number("variation.scale");
  if (scale == 0.0) return u;
  const int n = dev.config.dofs;
  auto spread = [&](const char* key) { return scale * p.number(std::string("variation.") + key); };
  // One stream per unit; the draws always come in this order (every body slot, then per joint),
  // so a unit does not change when another key's spread does.
  core::RandomStream rng(seed, core::kStreamPlantUnit);
  const double sm = spread("body_mass"), sc = spread("body_com"), si = spread("body_inertia");
  for (int b = 0; b < kMaxVariedBodies; ++b) {
    u.body_mass[b] = 1.0 + sm * rng.symmetric();
    u.body_com[b] = 1.0 + sc * rng.symmetric();
    u.body_inertia[b] = 1.0 + si * rng.symmetric();
  }
  const double sr = spread("rotor_inertia"), sk = spread("torque_constant");
  const double sfc = spread("coulomb"), sfv = spread("viscous");
  const VecJ offset = list(p, "variation.current_offset_a", n);
  auto& f = u.friction;
  for (int j = 0; j < n; ++j) {
    u.rotor_inertia_factor[j] = 1.0 + sr * rng.symmetric();
    u.torque_constant_factor[j] = 1.0 + sk * rng.symmetric();
    u.current_offset_a[j] = scale * offset[j] * rng.symmetric();
    draw_directional(f.coulomb[j], f.direction_asymmetry[j], sfc, rng);
    draw_directional(f.viscous[j], f.viscous_direction_asymmetry[j], sfv, rng);
    u.friction_variation.ripple_phase[j] = 2.0 * kPi * rng.uniform();
    u.cogging.phase[j] = 2.0 * kPi * rng.uniform();
  }
  // The F/T sensor's bias from its own stream, so that adding a sensor changes no other draw.
  if (u.force_torque.present) {
    core::RandomStream ft(seed, core::kStreamForceTorqueUnit);
    const double bf = scale * p.number("force_torque.bias_n");
    const double bt = scale * p.number("force_torque.bias_nm");
    for (int k = 0; k < 3; ++k) u.force_torque.bias_force[k] = bf * ft.symmetric();
    for (int k = 0; k < 3; ++k) u.force_torque.bias_torque[k] = bt * ft.symmetric();
  }
  // Transmissions and torque sensors from their own stream likewise.
  if (u.elastic.present) {
    core::RandomStream es(seed, core::kStreamElasticUnit);
    auto& e = u.elastic;
    const double sk = scale * p.number("elastic.stiffness_spread");
    const double sd = scale * p.number("elastic.damping_spread");
    const VecJ bias = list(p, "joint_torque.bias_nm", n);
    for (int j = 0; j < n; ++j) {
      e.stiffness[j] *= 1.0 + sk * es.symmetric();
      e.damping[j] *= 1.0 + sd * es.symmetric();
      e.sensor_bias_nm[j] = scale * bias[j] * es.symmetric();
      e.crosstalk_direction_rad[j] = 2.0 * kPi * es.uniform();
      e.mounting_phase_rad[j] = 2.0 * kPi * es.uniform();
    }
  }
  return u;
}

nlohmann::ordered_json friction_truth_json(const PlantTruth& unit) {
  const auto& f = unit.friction;
  const VecJ breakaway = f.coulomb.cwiseProduct(f.stribeck_ratio);
  const VecJ one = VecJ::Ones(f.coulomb.size());
  // What the datasheet torque constant makes of the current (or torque command) friction costs:
  // true effort / the unit's Kt factor. A calibration that reads friction from the motor current
  // (Zollo eq. 9, F = Kt I / R with the datasheet Kt) can identify this and nothing else without
  // a force reference; it is also what compensation needs, since it commands current.
  const VecJ datasheet = one.cwiseQuotient(unit.torque_constant_factor);
  // Breakaway by direction is Fc (1 +- a) x stribeck_ratio; the mean of both is Fc x ratio.
  return {{"static_n", core::to_json_list(breakaway)},
          {"static_pos_n", core::to_json_list(breakaway.cwiseProduct(one + f.direction_asymmetry))},
          {"static_neg_n", core::to_json_list(breakaway.cwiseProduct(one - f.direction_asymmetry))},
          {"viscous_ns_per_m", core::to_json_list(f.viscous)},
          {"viscous_pos_ns_per_m",
           core::to_json_list(f.viscous.cwiseProduct(one + f.viscous_direction_asymmetry))},
          {"viscous_neg_ns_per_m",
           core::to_json_list(f.viscous.cwiseProduct(one - f.viscous_direction_asymmetry))},
          {"torque_constant_factor", core::to_json_list(unit.torque_constant_factor)},
          {"static_datasheet_n", core::to_json_list(breakaway.cwiseProduct(datasheet))},
          {"viscous_datasheet_ns_per_m", core::to_json_list(f.viscous.cwiseProduct(datasheet))},
          {"note",
           "the unit's friction when cold, mean over the travel (ripple and warm-up excluded); "
           "*_datasheet_* = true / torque_constant_factor, what a current-based calibration "
           "identifies"}};
}

}  // namespace rehab::sim
