// The mass a hand feels at the handle under impedance control with force feedback (Zollo 2011
// eq. (18)-(21)): the test that tells current-based impedance control (h = h(I), eq. 22) from
// position control with inverse dynamics. With a good model and a good h, eq. (21) makes the
// handle a mass M_d on a spring K_P and a damper K_D:
//   M_d x'' = F_hand - K_D x' - K_P (x - x_d)                                   (21), x_d fixed
// With h = 0 the feedback of (18) and (20) is gone and the hand pushes the robot's own inertia:
//   Lambda x'' = F_hand - (Lambda_model / M_d) (K_D x' + K_P (x - x_d))
// so only an h that measures the hand's force lets the hand feel M_d < Lambda.
//
// Protocol: the handle is held at the workspace centre (x_d constant, the device's K_P and K_D,
// the calibration's friction compensation); after 1 s at rest the simulated hand pushes with a
// multisine force on each task axis (four sines of 2.5 N each, 0.5-4.3 Hz, interleaved between
// the axes so that their forces are uncorrelated; Schroeder phases; 1 s raised-cosine fades at
// both ends; 12 s), then lets go of the force (3 s quiet). The hand is a pure force source (no
// grip stiffness, damping or mass): what is identified, and whether it is stable, is the robot
// alone. The apparent impedance of each axis is the least-squares fit, at the physics rate over
// the push, of
//   F_hand = m x'' + b x' + k x + c
// to the hand's true force and the handle's true motion (an external F/T sensor and motion
// capture in a lab: scoring data, never fed to the controller). Stable: the run ends without a
// safety stop and the handle is at rest in the last second of the quiet phase (RMS true velocity
// below kRestSpeed).
//
// Force sources: `current` h(I) from the calibration (eq. 22 and the thresholds of sec. 6.2),
// `sensor` an ideal F/T sensor at the handle (the hand's true force, sampled at the control
// tick), `none` h = 0.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/model/device.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {

enum class ForceSourceKind { kCurrent, kSensor, kNone };
/// "current", "sensor", "none"; ConfigError(key) otherwise.
ForceSourceKind parse_force_source(const std::string& text, const std::string& key);
const char* force_source_name(ForceSourceKind k);

struct ApparentMassResult {
  ForceSourceKind source = ForceSourceKind::kCurrent;
  double desired_mass_kg = 0.0;  ///< M_d used (Lambda of the model, axes' mean, when 0 was asked)
  bool desired_is_lambda = false;
  bool completed = false;  ///< no safety stop
  bool stable = false;
  double apparent_mass_kg = 0.0;  ///< mean over the task axes of the identified m
  VecT mass_kg, damping_ns_per_m, stiffness_n_per_m, fit_r2;  ///< per task axis
  VecT lambda_model_kg, lambda_true_kg;  ///< diagonal of Lambda: controller model, unit truth
  double quiet_rms_velocity_mps = 0.0;   ///< last second of the quiet phase (true velocity)
  /// RMS of the handle velocity above the push band over RMS of the velocity, during the push.
  double oscillation_ratio = 0.0;
  double peak_speed_mps = 0.0;     ///< largest true handle speed during the push
  double force_rms_error_n = 0.0;  ///< RMS |h fed back - true hand force| over the push
  double latency_s = 0.0;          ///< sensing.latency_s of the device
  task::EpisodeResult episode;
  /// Control-rate traces for the figure: t, true hand force, the force fed back, position.
  std::vector<double> t;
  std::vector<VecT> force_true, force_fed_back, position;
};

/// One run. `rec` gives the friction compensation and, for kCurrent, the force-current lines.
/// desired_mass_kg > 0: M_d; 0: M_d = Lambda(q) (no inertia shaping). ConfigError on bad input.
ApparentMassResult run_apparent_mass(const model::Device& dev, uint64_t seed,
                                     const CalibrationRecord& rec, double desired_mass_kg,
                                     ForceSourceKind source);
nlohmann::ordered_json apparent_mass_json(const ApparentMassResult& r);

struct MassScan {
  ForceSourceKind source = ForceSourceKind::kCurrent;
  std::vector<ApparentMassResult> runs;  ///< in the order tried (largest M_d first)
  double smallest_stable_kg = 0.0;       ///< NaN when even the largest was unstable
  double first_unstable_kg = 0.0;        ///< NaN when every M_d tried was stable
};

/// Lowers M_d along a grid from 2 kg down to 0.05 kg until a run is unstable, then bisects the
/// last stable / first unstable interval `refinements` times.
MassScan scan_desired_mass(const model::Device& dev, uint64_t seed, const CalibrationRecord& rec,
                           ForceSourceKind source, int refinements = 3);
nlohmann::ordered_json mass_scan_json(const MassScan& s);

/// Figure: hand force and the force fed back, handle position, per axis.
void plot_apparent_mass(const ApparentMassResult& r, const model::Device& dev,
                        const std::string& png, const std::string& work_dir);

}  // namespace rehab::experiments
