// PlantTruth: one simulated unit of a device design, the truth the simulator runs and evaluation
// code scores against. It is read from device.yaml's `plant` block, which the loader keeps apart
// from everything a controller can reach (model::Device::params and DeviceConfig do not carry
// it), and only sim/ and evaluation code receive it. cmake/check_layers.cmake fails the build if
// control/, estimation/ or identification/ include a sim/ header.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"

namespace rehab::sim {

/// Joint friction of the plant, LuGre model parameters per joint; see sim/friction.hpp.
struct FrictionTruth {
  VecJ coulomb;              ///< [N] or [N m], mean of both directions
  VecJ viscous;              ///< [N s/m] or [N m s/rad]
  VecJ direction_asymmetry;  ///< a: positive direction x(1+a), negative x(1-a)
  /// a_v: viscous level by direction, positive x(1+a_v), negative x(1-a_v) (Ugurlu 2015
  /// eq. (9)-(10) have different Coulomb and viscous asymmetries).
  VecJ viscous_direction_asymmetry;
  VecJ stribeck_ratio;     ///< breakaway / Coulomb (>= 1)
  VecJ stribeck_velocity;  ///< [m/s] or [rad/s]
  VecJ bristle_stiffness;  ///< LuGre sigma0 [N/m] or [N m/rad]
  VecJ bristle_damping;    ///< LuGre sigma1 [N s/m] or [N m s/rad]
};

struct PlantTruth {
  double mass_scale = 1.0;  ///< the unit's masses = MJCF masses x this
  FrictionTruth friction;
};

/// The design's nominal unit, as device.yaml's plant block states it.
PlantTruth nominal_unit(const model::Device& dev);
/// The unit that `seed` draws (the factory's spread; today the nominal unit: unit-to-unit
/// variation is the next step of issue 8).
PlantTruth draw_unit(const model::Device& dev, uint64_t seed);

/// {"static_n": breakaway = Coulomb x Stribeck ratio (mean of both directions),
///  "viscous_ns_per_m": mean viscous level}: what friction identification is scored against.
nlohmann::ordered_json friction_truth_json(const PlantTruth& unit);

}  // namespace rehab::sim
