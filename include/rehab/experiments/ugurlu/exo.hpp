// Experiments on the TTI-Exo exoskeleton arm (Ugurlu 2015): the ramp friction identification
// (sec. III-D, Fig. 5-6), the patient-passive sine task with 'pid' versus 'proposed' control
// (sec. IV-B2, Fig. 12), the patient-active virtual spring with DOB torque estimation (sec. IV-B1,
// eq. 13-14, Fig. 11), and power assistance with a dumbbell, including the weighing of an
// unknown load (sec. IV-B3, Fig. 13). Each is data (device, controller, wearer, exercise, seed)
// fed to the one episode runner; the CLI subcommands and `rehab reproduce` call these.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rehab/control/joint_control.hpp"
#include "rehab/identification/ramp_friction.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/model/device.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/task/exercise.hpp"

namespace rehab::experiments {

/// Joint-space exercises of the exoskeleton. Each reference sets joint_space, q, qd, qdd and
/// starts at rest at start_configuration().
class JointExercise : public task::Exercise {
 public:
  JointExercise(int n, int m, double duration);
  double duration() const override { return duration_; }
  const std::vector<task::Segment>& segments() const override { return segments_; }
  const VecT& start() const override { return x0_; }
  VecJ start_configuration(model::RobotModel& model) const override;
  /// Joint reference at time t (what reference() fills).
  virtual void joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const = 0;
  void reference(double t, control::Reference& r) const override;

 protected:
  int n_;
  double duration_;
  VecT x0_;
  std::vector<task::Segment> segments_;
};

/// q = c + A sin(2 pi f t) on every joint (patient-passive task, sec. IV-C).
class SineExercise final : public JointExercise {
 public:
  SineExercise(const VecJ& centre, double amplitude_rad, double freq_hz, double duration, int m);
  void joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const override;

 private:
  VecJ c_;
  double a_, w_;
};

/// Metronome-paced up-down about the rest: q = rest + A sin(2 pi t / P) (patient-active task).
class MetronomeExercise final : public JointExercise {
 public:
  MetronomeExercise(const VecJ& rest, const VecJ& amplitude, double period, int cycles, int m);
  void joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const override;

 private:
  VecJ rest_, amp_;
  double period_;
};

/// Dumbbell lift: minimum-jerk low -> high, hold, high -> low, hold, repeated (sec. IV-B3).
class DumbbellExercise final : public JointExercise {
 public:
  DumbbellExercise(const VecJ& low, const VecJ& high, double move, double hold, int cycles, int m);
  void joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const override;

 private:
  VecJ low_, high_;
  double move_, hold_;
};

/// Hold at q with a small sine dither on every joint (weighing an unknown load).
class DitherHoldExercise final : public JointExercise {
 public:
  DitherHoldExercise(const VecJ& q, double amplitude_rad, double freq_hz, double duration, int m);
  void joint(double t, VecJ& q, VecJ& qd, VecJ& qdd) const override;

 private:
  VecJ q_;
  double a_, w_;
};

// ---------------------------------------------------------------- calibration

/// The drives' torque gains from a known mass (the exoskeleton's first calibration step, done
/// without a wearer): a dithered position hold at identification.drive_gain.hold_deg, once empty
/// and once with the calibration mass fixed at the hand. The mass needs m J^T g more torque; the
/// command rises by that over the gain (delivered / datasheet torque per command).
struct DriveGainResult {
  VecJ gain;              ///< delivered / datasheet torque per joint [-]
  VecJ lever_nm_per_kg;   ///< (J^T g)_j of a point mass at the hand in the hold [N m/kg]
  VecJ extra_command_nm;  ///< mean command loaded minus empty, in datasheet N m
  double mass_kg = 0;     ///< the calibration mass [kg]
};
/// ConfigError on a posture without lever on a joint or a mass the drives cannot hold.
DriveGainResult calibrate_drive_gain(const model::Device& dev, uint64_t seed);

/// What the exoskeleton's calibration gives its controllers: the drives' torque gains (applied
/// in every controller's ActuatorMap) and the ramp-identified friction and gravity error, in the
/// torque the calibrated drives deliver.
struct ExoCalibration {
  VecJ torque_gain;                             ///< delivered / datasheet torque [-]
  identification::IdentifiedFriction friction;  ///< eq. (9)-(12) and kappa [N m]
  /// The unit it was made on (read from a record); empty for one identified in this run and
  /// for a record older than the unit field (format /2).
  std::optional<io::CalibrationUnit> unit;
};

struct ExoFrictionResult {
  DriveGainResult drive;  ///< the first step: drive gains from the known mass
  identification::IdentifiedFriction friction;
  std::vector<identification::JointFit> fits;
  std::vector<std::vector<identification::RampSample>> samples;  ///< per joint
  sim::PlantTruth unit;  ///< the unit identified (for scoring only; the fit never reads it)
  ExoCalibration calibration() const { return {drive.gain, friction, std::nullopt}; }
};
/// The calibration of the exoskeleton: the drive gains (calibrate_drive_gain), then the ramp of
/// each joint (one episode per joint) through the calibrated drives, fitting eq. (9)-(10) per
/// direction.
ExoFrictionResult identify_exo_friction(const model::Device& dev, uint64_t seed);
/// {"joints":[{"name","pos":{stiction_nm, viscous_nms_per_rad},"neg":{...}}],"drive_gain":{...},
/// "score":{...},"truth":{...}}
nlohmann::ordered_json exo_friction_json(const ExoFrictionResult& r, const model::Device& dev);
/// Fig. 5 (friction data and fitted model) and Fig. 6 (what remains after compensation).
void plot_exo_friction(const ExoFrictionResult& r, const model::Device& dev,
                       const std::string& png_fig5, const std::string& png_fig6,
                       const std::string& work_dir);
/// The calibration as a record (`calibration.json`, format "rehab-exo-calibration/3", which
/// names the unit `seed` draws; /2 records without it stay readable): what
/// `rehab identify friction --device tti-exo --out D` writes and passive, active and assist
/// read with --calibration.
nlohmann::ordered_json exo_calibration_json(const ExoFrictionResult& r, const model::Device& dev,
                                            uint64_t seed);
/// Reads and validates a record for `dev`; ConfigError(path, key, reason) on any problem (a
/// value out of range or negative where the loop needs >= 0, a list not of the device's joints,
/// joint_names other than the device's, another device, a key the format does not have).
ExoCalibration read_exo_calibration(const std::string& path, const model::Device& dev);
/// `path` empty: runs the calibration now (as at power-on), else reads the record.
ExoCalibration obtain_exo_calibration(const model::Device& dev, uint64_t seed,
                                      const std::string& path);
/// The friction samples as CSV (joint, v, residual, model gravity; units in the header).
std::string exo_friction_samples_csv(const ExoFrictionResult& r, const model::Device& dev);
/// The table printed by `rehab identify friction` on a torque-controlled exoskeleton.
void print_exo_friction_table(const ExoFrictionResult& r, const model::Device& dev, uint64_t seed);

// ---------------------------------------------------------------- patient-passive

struct PassiveRun {
  std::vector<double> max_error_deg, peak_to_peak_error_deg;  ///< per joint, t >= eval_from
  double eval_from_s = 0;
  std::vector<double> t;                       ///< [s]
  std::vector<std::vector<double>> error_deg;  ///< per joint: q_ref - q_true [deg]
};
/// proposed = false: high-gain PID only; true: PID + friction and dynamics compensation + DOB
/// feedback (Fig. 8). The wearer is relaxed; their arm's weight rests on the exoskeleton.
PassiveRun run_passive(const model::Device& dev, uint64_t seed, bool proposed,
                       const ExoCalibration& calibration);
nlohmann::ordered_json passive_json(const PassiveRun& r);
void plot_passive(const PassiveRun& pid, const PassiveRun& proposed, const model::Device& dev,
                  const std::string& png, const std::string& work_dir);

// ---------------------------------------------------------------- patient-active

struct ActiveRun {
  std::vector<double> error_pct, rms_est, p2p_est, rms_true, p2p_true;  ///< per joint
  std::vector<double> effort_rms;  ///< per joint, after 0.5 s (Fig. 10's RMS) [-]
  std::vector<double> t;
  std::vector<std::vector<double>> est, truth;  ///< per joint [N m]
  std::vector<std::vector<double>> effort;      ///< per joint: |muscle torque| / MVT [-]
};
/// Virtual spring-damper (stiff or soft), DOB estimate of the wearer's torque (eq. 14).
ActiveRun run_active(const model::Device& dev, uint64_t seed, bool stiff,
                     const ExoCalibration& calibration);
nlohmann::ordered_json active_json(const ActiveRun& r);
void plot_active(const ActiveRun& stiff, const ActiveRun& soft, const model::Device& dev,
                 const std::string& png, const std::string& work_dir);
/// Fig. 10: the wearer's normalized muscle activity, stiff against soft spring.
void plot_active_effort(const ActiveRun& stiff, const ActiveRun& soft, const model::Device& dev,
                        const std::string& png, const std::string& work_dir);

// ---------------------------------------------------------------- power assistance

enum class AssistMode { kNoExo, kGravity, kFull };
/// "no-exo", "gravity", "full"; throws ConfigError otherwise.
AssistMode parse_assist_mode(const std::string& s);
std::string assist_mode_name(AssistMode m);

struct AssistRun {
  AssistMode mode = AssistMode::kFull;
  double load_kg = 0;  ///< true load held
  bool estimated = false;
  double load_estimate_kg = 0;  ///< what the controller used (= load_kg when known)
  double effort_rms = 0;        ///< RMS over both joints of RMS(muscle torque)/MVT
  std::vector<double> effort_per_joint;
  std::vector<double> t;
  std::vector<std::vector<double>> effort;  ///< per joint: |muscle torque| / MVT
};
/// The wearer lifts a dumbbell of `load_kg`. no-exo: the person's arm alone (the plant without
/// the exoskeleton's link masses, rotor inertia and friction, no torque); gravity: gravity
/// compensation of robot, arm and load; full: full dynamics and friction compensation.
/// estimate_load: the load is weighed first (tare hold, then hold with the dumbbell) and the
/// estimate is used instead of load_kg.
/// Largest dumbbell mass [kg] the drives can carry through the assistance task and the weighing
/// hold: at every posture of the lift (and the hold), the exoskeleton's and the (population)
/// arm's gravity torque plus the load's must stay within kLiftMargin of the command limit
/// (control::ActuatorMap::effort_limit: the peak torque, below the supervisor's trip level).
/// The margin leaves room for the lift's acceleration, the person's spread and the model's
/// error. From the design and the controller's model only.
double max_assist_load_kg(const model::Device& dev);
constexpr double kLiftMargin = 0.85;

/// Refuses (ConfigError on --load-kg, the reason and the largest load) a load outside 0-10 kg or
/// more than max_assist_load_kg: called before any run of the task, calibration included.
void check_assist_load(const model::Device& dev, double load_kg);
AssistRun run_assist(const model::Device& dev, uint64_t seed, AssistMode mode, double load_kg,
                     bool estimate_load, const ExoCalibration& calibration);
nlohmann::ordered_json assist_json(const AssistRun& r);
void plot_assist(const std::vector<AssistRun>& runs, const std::string& png,
                 const std::string& work_dir);

/// Weighs a load held at the hand: tare and loaded holds under position control; the mass
/// from the change of the compensation residual u = T_inp - T^_d projected on J^T g [kg].
double weigh_load(const model::Device& dev, uint64_t seed, double true_load_kg,
                  const ExoCalibration& calibration);

}  // namespace rehab::experiments
