// The power-on calibration of a current-driven device (Zollo 2011 sec. 4 and 6.1) and the
// experiments that use it (Tables 1-3). The procedure runs on the robot exactly as the robot sees
// itself: encoders, measured currents, the controller model, the datasheet, plus, for the
// force-current relation only, the calibration rig of sec. 6.1 (masses on a pulley string and an
// F/T sensor on the handle). It never reads the plant's truth; truth is reported beside the
// results for scoring. Every trial goes through task::run_episode with a calibration controller.
//   1. static friction: current ramps, motion detected from the encoders, eq. (9)-(11);
//   2. viscous friction: constant-velocity trials, least squares (QR), eq. (12)-(16);
//   3. force from current: 500 moves in free motion and with hanging masses, eq. (22)-(23),
//      free-motion current thresholds (sec. 6.2).
// The result is a CalibrationRecord, written as JSON and read back with `--calibration FILE`.
// Used by the CLI (identify, clock, backdrive, constrained) and `rehab reproduce`.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rehab/core/params.hpp"
#include "rehab/estimation/force_from_current.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/model/device.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {

/// The `calibration` block of a device file (validated once, at load).
struct CalibrationSettings {
  int static_trials = 10;
  double confidence = 0.95;
  double workspace_fraction = 0.6;
  double coarse_rate = 0.2;  ///< [A/s]
  double fine_start_fraction = 0.8;
  double fine_rate = 0.02;      ///< [A/s]
  double motion_speed = 0.002;  ///< [m/s] or [rad/s]
  int viscous_trials = 20;
  double window_s = 1.0, speed_min = 0.04, speed_max = 0.25, ramp_s = 0.25, settle_s = 0.15;
  VecJ friction_period;  ///< [m] travel after which friction repeats; windows cover whole ones
  int moves = 500;
  std::vector<double> masses_kg;
  int directions = 8;
  double move_distance = 0.08, move_time = 0.8, pause = 0.1, fc_settle = 0.4;
  double current_filter_hz = 10.0, motion_band = 0.005;
  double tracking_bandwidth_hz = 3.0, tracking_damping = 0.7;
  double sensor_resolution = 0.01, sensor_full_scale = 100.0, sensor_noise = 0.02,
         sensor_filter_hz = 30.0, sensor_mass = 0.3;
  static CalibrationSettings from_params(const core::ParamTree& p);
};

/// Eq. (9)-(11): per joint, the breakaway effort of each trial (mean of both directions).
struct StaticFrictionResult {
  std::vector<VecJ> trial_points;              ///< joint configuration of each trial
  std::vector<std::vector<double>> trial_pos;  ///< [joint][trial] breakaway towards + [N]
  std::vector<std::vector<double>> trial_neg;  ///< [joint][trial] magnitude towards - [N]
  VecJ static_n;                               ///< mean over trials of (|F+| + |F-|)/2 [N] or [N m]
  VecJ static_ci_n;                            ///< Student-t half width at `confidence`
  VecJ std_n;                                  ///< sample standard deviation
};

/// Eq. (12)-(16) with the regressor [qd, |qd|, sgn qd, 1] per joint: F_v, its direction
/// asymmetry, the sliding Coulomb level and its asymmetry.
struct ViscousFrictionResult {
  VecJ viscous;  ///< F_v (mean of both directions) [N s/m]
  VecJ viscous_pos, viscous_neg;
  VecJ coulomb;  ///< sliding Coulomb level (mean of both directions) [N]
  VecJ coulomb_pos, coulomb_neg;
  VecJ viscous_std_error;  ///< standard error of F_v
  VecJ residual_rms;       ///< [N]
  int samples = 0;         ///< rows of the joint with the most
};

/// One regression point of Fig. 7: mean corrected current and mean F/T force of a set of moves.
struct ForceCurrentPoint {
  int joint = 0;
  int direction = 1;     ///< motion direction +1 / -1
  double load_kg = 0.0;  ///< signed: + when the string pulls towards + of the joint
  double current_a = 0.0;
  double force_n = 0.0;
  int moves = 0;
};

/// Mean absolute estimation error of one direction and mass (Fig. 8).
struct ForceErrorCell {
  int joint = 0, direction = 1;
  double mass_kg = 0.0;
  double vs_sensor_n = 0.0;  ///< |F/T - h(I)| mean [N]
  double vs_truth_n = 0.0;   ///< |string tension (truth) - h(I)| mean [N]
  int samples = 0;
};

/// Eq. (22) lines fitted on one kind of current, with their thresholds (sec. 6.2).
struct ForceCurrentLines {
  estimation::CurrentForceModel model;
  VecJ r_pos, r_neg;       ///< Pearson R of each line
  VecJ single_axis_slope;  ///< eq. (23): h = slope I on a joint that is not moved [N/A]
  std::vector<ForceCurrentPoint> points;
};

/// Every fourth out-and-back pair of moves of each condition is held out of the fit and scores
/// the estimator on moves it has not seen.
struct ForceCurrentResult {
  estimation::CurrentForceModel model;  ///< the estimator's lines, on the corrected current I_c
  VecJ r_pos, r_neg;                    ///< Pearson R of each line
  VecJ single_axis_slope;             ///< eq. (23): h = slope I on a joint that is not moved [N/A]
  double mean_abs_error_n = 0;        ///< over every sample of the fitted moves (vs the F/T sensor)
  double mean_abs_error_truth_n = 0;  ///< the same against the true string tension
  double held_out_error_n = 0;        ///< mean |F/T - h(I)| over the held-out moves [N]
  double held_out_error_truth_n = 0;  ///< the same against the true string tension
  /// Eq. (22) as the paper regressed it: lines and thresholds on the measured current (filtered
  /// alike, dynamics not taken out), and that estimator's held-out error. Reported, not used.
  ForceCurrentLines measured;
  double measured_held_out_error_n = 0, measured_held_out_error_truth_n = 0;
  std::vector<ForceCurrentPoint> points;
  std::vector<ForceErrorCell> errors;  ///< per direction and mass, fitted moves (Fig. 8)
  int moves = 0;
  int held_out_moves = 0;
};

struct CalibrationRecord {
  std::string device;
  std::string date;  ///< UTC, ISO 8601
  uint64_t seed = 1;
  /// The unit it was made on; empty for a record older than the unit field (format /1).
  std::optional<io::CalibrationUnit> unit;
  std::vector<std::string> joint_names;
  StaticFrictionResult static_friction;
  ViscousFrictionResult viscous_friction;
  bool has_force_current = false;
  ForceCurrentResult force_current;
  std::string source;  ///< the file it was read from ("" when run now)

  /// The friction model the controllers are given: f_s = the sliding Coulomb level, F_v.
  model::FrictionModel friction_model() const;
};

StaticFrictionResult identify_static_friction(const model::Device& dev, uint64_t seed,
                                              const CalibrationSettings& s);
ViscousFrictionResult identify_viscous_friction(const model::Device& dev, uint64_t seed,
                                                const CalibrationSettings& s);
ForceCurrentResult identify_force_current(const model::Device& dev, uint64_t seed,
                                          const CalibrationSettings& s,
                                          const ViscousFrictionResult& friction);

/// The whole power-on procedure. `with_force_current` false: friction only (steps 1-2).
CalibrationRecord run_calibration(const model::Device& dev, uint64_t seed,
                                  bool with_force_current = true);

nlohmann::ordered_json calibration_json(const CalibrationRecord& rec);
/// Writes the record (atomically). Throws RunFailure.
void write_calibration(const CalibrationRecord& rec, const std::string& path);
/// Reads and validates a record for `dev`; ConfigError(path, key, reason) on any problem:
/// a missing, non-finite or negative value where the loop needs >= 0 (every friction level), a
/// list whose length is not the device's joints, joint_names other than the device's (in its
/// order), another device, a key the format does not have. Format rehab-calibration/2 names its
/// unit ("unit"); /1 records (without it) are read with `unit` empty.
CalibrationRecord read_calibration(const std::string& path, const model::Device& dev);
/// `path` empty: runs the calibration now (as at power-on), else reads the file.
CalibrationRecord obtain_calibration(const model::Device& dev, uint64_t seed,
                                     const std::string& path, bool need_force_current);

/// The plant's truth that the identification is scored against (never used by it):
/// static = mean of both directions' breakaway, Coulomb x stribeck_ratio; viscous = mean level.
nlohmann::ordered_json friction_truth_json(const model::Device& dev, uint64_t seed);
nlohmann::ordered_json identify_friction_json(const CalibrationRecord& rec,
                                              const model::Device& dev);
nlohmann::ordered_json identify_force_current_json(const CalibrationRecord& rec);
/// Eq. (22) on the measured current (lines, thresholds, held-out error); empty when the record
/// was read from a file (the file keeps it as a report only).
nlohmann::ordered_json measured_current_json(const CalibrationRecord& rec);

/// Fig. 7 (regressions with R) and Fig. 8 (error per direction and mass).
void plot_force_current(const CalibrationRecord& rec, const std::string& fig7_png,
                        const std::string& fig8_png, const std::string& work_dir);

// --- Table 2: backdrivability -----------------------------------------------------------------

struct BackdriveResult {
  double min_force_n = 0.0;        ///< mean steady hand force at the drag speed, over the drags
  double breakaway_force_n = 0.0;  ///< mean hand force at which the handle starts from rest
  std::vector<std::string> drag_names;
  std::vector<double> drag_force_n;
  std::vector<double> breakaway_n;
  double speed_mps = 0.02;
  std::vector<task::EpisodeResult> drags;
};

/// A simulated person drags the handle at 0.02 m/s along +-x and +-y (a firm grip following a
/// constant-velocity intent) with the controller at zero stiffness and damping (eq. 18-20 with
/// K_P = K_D = 0, h = 0); min force = mean |hand force| in the steady part. Breakaway: the person
/// pushes with a slowly rising force from rest until the handle has moved 1 mm.
BackdriveResult run_backdrive(const model::Device& dev, uint64_t seed,
                              const model::FrictionModel& friction, bool compensation);
nlohmann::ordered_json backdrive_json(const BackdriveResult& r);

// --- Table 3 and Fig. 10: constrained task -----------------------------------------------------

struct ConstrainedResult {
  double mass_kg = 0.0, kp = 0.0, kd = 0.0;
  double max_error_m = 0.0;
  double max_force_n = 0.0;       ///< max |h(I)|, the current-based estimate
  double true_max_force_n = 0.0;  ///< max |string tension| (truth)
  double centre_offset_m = 0.0;   ///< +y shift of the clock so the loaded path fits [m]
  double radius_m = 0.0;          ///< clock radius used [m]
  task::EpisodeResult episode;
  std::vector<VecT> h_est;     ///< per tick: h(I) as the controller got it [N]
  std::vector<VecT> f_string;  ///< per tick: true string force on the handle [N]
  bool completed = true;
};

/// The clock exercise under current-based impedance control (eq. 18-22, h = h(I)) with a mass
/// hanging from a string pulling towards -y. The clock is shifted along +y by half the static
/// sag m g / K_P, and its radius reduced where needed, so that the loaded path stays inside 90 %
/// of the workspace (the rig is placed accordingly); ConfigError("--mass") when it cannot fit.
/// The handle starts half way to the sag and the weight settles for 4 s before the clock
/// starts; the maxima are taken over the clock only.
ConstrainedResult run_constrained(const model::Device& dev, uint64_t seed,
                                  const CalibrationRecord& rec, double mass_kg, double kp,
                                  double kd);
nlohmann::ordered_json constrained_json(const ConstrainedResult& r);
/// Fig. 10: path, error norm, currents, forces (estimated and true).
void plot_constrained(const ConstrainedResult& r, const model::Device& dev, const std::string& png,
                      const std::string& work_dir);

}  // namespace rehab::experiments
