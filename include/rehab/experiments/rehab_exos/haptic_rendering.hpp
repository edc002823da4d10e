// Haptic rendering of a virtual wall (Rehab-Exos sec. IV-E, V-B; eq. 29; Table VIII, Fig. 15-16):
// each joint torque controller (JTFC1-3) as the inner loop of an impedance control that renders
// a slanted plane of stiffness K and damping D. A simulated experimenter holds the handle only
// (a hand impedance around an intended path, its mass on the handle) and runs the four trials:
//   T1  slides along the surface pressing moderately (a target normal force, Table VIII ~22 N)
//   T2  the same pressing hard (~50-66 N)
//   T3  strikes the surface at a moderate rate (peak ~85-105 N, ~120-160 N/s)
//   T4  strikes it fast (peak ~110-140 N, ~520-620 N/s)
// The intended path goes into the wall by (target force / hand stiffness + target / K): the
// hand's own compliance sets the force, as a person pressing does.
// Scored against the force the hand actually exerts on the handle (the truth; the paper's end-
// effector F/T sensor, which the controller does not use), in contact (desired force > 2 N):
//   force_error_norm_n   mean |F - F^D|                         (Fig. 16, top)
//   normal_error_n       mean |(F - F^D) . n|                   (Fig. 16, middle)
//   angle_error_deg      mean angle between F and F^D           (Fig. 16, bottom)
// F^D is the controller's own desired force (eq. 29 at its estimated handle position), as in the
// paper; the same indices against F^D at the true handle position are given as *_truth.
// The controllers run without eq. (18)'s dynamics compensation here (exercise.wall.alpha = 0):
// the paper names eq. (23), (27), (28) as the inner loops of the rendering (sec. V-B) and uses
// alpha in the transparency trials (sec. V-A1, Fig. 9); in contact the link's acceleration is the
// wall's doing, and compensating it (alpha 0.7) took JTFC1's force error to 86-178 N.
// Diagnostics: per trial the handle's mean speed into the wall where it meets the plane
// (contact_speed_m_s) and the fraction of contact ticks on which a drive's limit (peak effort or
// slew, ActuatorMap) cut the controller's command (saturated_fraction): at 40 kN/m T4's 0.4 m/s
// arrival asks J4's motor for some 100 x its peak torque (docs/REHAB_EXOS.md).
// Stable: every trial completes without a safety stop, the force stays below 400 N, and the
// contact force's content above 15 Hz (minus its zero-phase 15 Hz low-pass) has an RMS below
// max(3 N, 10 % of the mean contact force): no chatter or sustained vibration.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/control/joint_torque.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct WallTrial {
  std::string name;
  bool completed = false, stable = false;
  double force_error_norm_n = 0.0, normal_error_n = 0.0, angle_error_deg = 0.0;
  double force_error_norm_truth_n = 0.0, normal_error_truth_n = 0.0;
  double mean_normal_force_n = 0.0, peak_normal_force_n = 0.0, peak_slope_n_per_s = 0.0;
  double mean_slope_n_per_s = 0.0;  ///< loading rate per press, contact to peak (Table VIII)
  double desired_mean_slope_n_per_s = 0.0;  ///< the same of the desired normal force F^D . n
  double vibration_rms_n = 0.0, max_force_n = 0.0;
  double contact_speed_m_s = 0.0;   ///< the handle's normal speed where it meets the plane
  double saturated_fraction = 0.0;  ///< contact ticks on which a drive's limit cut the command
  int contact_samples = 0;
  std::string stop_reason;
  // Traces (Fig. 15): time, desired normal force, rendered normal force, tangential norm.
  std::vector<double> t, desired_n, rendered_n, tangential_n;
};

struct WallResult {
  control::TorqueLaw law = control::TorqueLaw::kJtfc1;
  double stiffness = 0.0, damping = 0.0;
  bool stable = false;
  double force_error_norm_n = 0.0, normal_error_n = 0.0, angle_error_deg = 0.0;
  double force_error_norm_truth_n = 0.0, normal_error_truth_n = 0.0;
  double saturated_fraction = 0.0;  ///< over every contact tick of the four trials
  std::vector<WallTrial> trials;    ///< T1..T4
};

/// The four trials on the unit and experimenter that `seed` draws. stiffness [N/m], damping
/// [N s/m]. ConfigError on a device without the blocks.
WallResult run_wall(const model::Device& dev, uint64_t seed, control::TorqueLaw law,
                    double stiffness, double damping, const CrosstalkCalibration& calibration);
nlohmann::ordered_json wall_json(const WallResult& r);
/// Fig. 15: the desired and rendered normal force of each trial.
void plot_wall(const WallResult& r, const std::string& png, const std::string& work_dir);
/// Fig. 16: the three rendering indices (bars) of each controller at each wall (the results in
/// any order; grouped by stiffness), the paper's JTFC1 levels (about 10 N and 5 N) as lines.
void plot_wall_comparison(const std::vector<WallResult>& results, const std::string& png,
                          const std::string& work_dir);

}  // namespace rehab::experiments
