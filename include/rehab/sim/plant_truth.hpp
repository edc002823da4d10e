// PlantTruth: one simulated unit of a device design, the truth the simulator runs and evaluation
// code scores against. It is read from device.yaml's `plant` block, which the loader keeps apart
// from everything a controller can reach (model::Device::params and DeviceConfig do not carry
// it), and only sim/ and evaluation code receive it. cmake/check_layers.cmake fails the build if
// control/, estimation/ or identification/ include a sim/ header.
//
// A unit is drawn from the design as a factory makes them (plant.variation): each seed gives
// its own per-body mass, centre-of-mass and inertia errors, per-joint rotor-inertia and
// torque-constant errors, friction levels per joint and per direction, current-sensor offsets
// and the phases of the cogging and friction ripples. Every spread is the half-width of a
// uniform draw (a tolerance band), times plant.variation.scale; scale 0 is the nominal unit.
#pragma once

#include <array>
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

/// Friction that changes along the travel and over the first minutes of operation.
struct FrictionVariation {
  /// Coulomb level x (1 + ripple_amplitude sin(2 pi q / ripple_wavelength + ripple_phase)).
  VecJ ripple_amplitude;   ///< relative
  VecJ ripple_wavelength;  ///< [m] or [rad]
  VecJ ripple_phase;       ///< [rad], drawn per unit
  /// Warm-up: levels x (1 - drop (1 - exp(-t_on / time_constant))), t_on the time since the
  /// unit was switched on (cold).
  double coulomb_warmup_drop = 0.0;
  double viscous_warmup_drop = 0.0;
  double warmup_time_constant_s = 600.0;
};

/// Motor torque ripple (cogging): amplitude sin(periods x motor angle + phase) at the motor.
struct CoggingTruth {
  VecJ amplitude_nm;     ///< motor side [N m]
  VecJ periods_per_rev;  ///< ripple periods per motor revolution
  VecJ phase;            ///< [rad], drawn per unit
};

/// Bodies whose inertial errors a unit carries (MJCF bodies after the world body).
constexpr int kMaxVariedBodies = 32;

/// The wrist F/T sensor of a unit (plant.force_torque): the handle beyond it and its bias.
struct ForceTorqueTruth {
  bool present = false;
  double handle_mass_kg = 0.0;
  Eigen::Vector3d bias_force = Eigen::Vector3d::Zero();   ///< sensor frame [N]
  Eigen::Vector3d bias_torque = Eigen::Vector3d::Zero();  ///< sensor frame [N m]
};

/// Elastic transmissions and joint torque sensors of a unit (plant.elastic, plant.joint_torque).
/// The sensor reads the spring's torque k (theta_m - q) (the strain of its deflection) plus its
/// bias, a crosstalk S m_perp . e(phi) from the non-axial moment m_perp the joint's bearings carry
/// (e a unit vector normal to the axis, fixed in the link at angle phi, drawn per unit; Rehab-Exos
/// sec. II-B, eq. 5) and a mounting error A sin(q + psi).
struct ElasticTruth {
  bool present = false;
  VecJ stiffness, damping;       ///< [N m/rad], [N m s/rad]
  VecJ sensor_bias_nm;           ///< [N m]
  VecJ crosstalk_sensitivity;    ///< S [-]
  VecJ crosstalk_direction_rad;  ///< phi
  VecJ mounting_error_nm;        ///< A [N m]
  VecJ mounting_phase_rad;       ///< psi
};

struct PlantTruth {
  double mass_scale = 1.0;  ///< the design's masses = MJCF masses x this (plant.mass_scale)
  /// Per-body factors of this unit on mass, centre-of-mass offset (in the body frame) and
  /// rotational inertia; index b - 1 for MJCF body b.
  std::array<double, kMaxVariedBodies> body_mass{}, body_com{}, body_inertia{};
  VecJ rotor_inertia_factor;    ///< x the datasheet rotor inertia
  VecJ torque_constant_factor;  ///< x the datasheet Kt (a torque drive: x its torque gain)
  VecJ current_offset_a;        ///< added to the current measurement [A]
  FrictionTruth friction;       ///< this unit's levels, when cold, mean over the travel
  FrictionVariation friction_variation;
  CoggingTruth cogging;
  ForceTorqueTruth force_torque;
  ElasticTruth elastic;
};

/// The design's nominal unit, as device.yaml's plant block states it.
PlantTruth nominal_unit(const model::Device& dev);
/// The unit that `seed` draws from the design (plant.variation); the nominal unit, bit for bit,
/// when plant.variation.scale is 0.
PlantTruth draw_unit(const model::Device& dev, uint64_t seed);

/// {"static_n": breakaway = Coulomb x Stribeck ratio (mean of both directions),
///  "viscous_ns_per_m": mean viscous level, plus both per direction}: the unit's friction when
/// cold and averaged over the travel, what friction identification is scored against.
nlohmann::ordered_json friction_truth_json(const PlantTruth& unit);

}  // namespace rehab::sim
