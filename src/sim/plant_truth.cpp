#include "rehab/sim/plant_truth.hpp"

#include "rehab/core/json.hpp"

namespace rehab::sim {
namespace {

VecJ list(const core::ParamTree& p, const std::string& key, int n) {
  return to_eigen<VecJ>(p.numbers(key, n));
}

}  // namespace

PlantTruth nominal_unit(const model::Device& dev) {
  // The tree was validated against the schema at load (ranges, lengths per joint).
  const core::ParamTree& p = dev.plant;
  const int n = dev.config.dofs;
  PlantTruth u;
  u.mass_scale = p.number("mass_scale");
  auto& f = u.friction;
  f.coulomb = list(p, "friction.coulomb", n);
  f.viscous = list(p, "friction.viscous", n);
  f.direction_asymmetry = list(p, "friction.direction_asymmetry", n);
  f.viscous_direction_asymmetry = list(p, "friction.viscous_direction_asymmetry", n);
  f.stribeck_ratio = list(p, "friction.stribeck_ratio", n);
  f.stribeck_velocity = list(p, "friction.stribeck_velocity", n);
  f.bristle_stiffness = list(p, "friction.bristle_stiffness", n);
  f.bristle_damping = list(p, "friction.bristle_damping", n);
  return u;
}

PlantTruth draw_unit(const model::Device& dev, uint64_t /*seed*/) {
  return nominal_unit(dev);
}

nlohmann::ordered_json friction_truth_json(const PlantTruth& unit) {
  const auto& f = unit.friction;
  // Breakaway by direction is Fc (1 +- a) x stribeck_ratio; the mean of both is Fc x ratio.
  return {{"static_n", core::to_json_list(f.coulomb.cwiseProduct(f.stribeck_ratio))},
          {"viscous_ns_per_m", core::to_json_list(f.viscous)}};
}

}  // namespace rehab::sim
