// Device: a robot described by files, not code. `devices/<name>/model.xml` (MJCF with an `ee`
// site) gives the kinematics and the CAD inertias; `devices/<name>/device.yaml` gives actuation,
// sensing, the simulated plant's truth, the controller's own model, safety limits and controller
// defaults. load_device() reads both, applies `--set` overrides and validates everything once,
// so that a bad file fails here with the file, the key and the reason.
#pragma once

#include <string>
#include <vector>

#include "rehab/core/params.hpp"
#include "rehab/core/robot_io.hpp"
#include "rehab/core/schema.hpp"
#include "rehab/core/types.hpp"

namespace rehab::model {

enum class JointType { kPrismatic, kRevolute };
/// What the controller commands: motor current, joint torque (a drive with an inner torque
/// loop), or joint velocity (a drive with inner velocity and current loops, the youBot's; it
/// also takes current commands, which bypass its velocity loop).
enum class CommandInterface { kCurrent, kJointTorque, kJointVelocity };
/// Where the encoder sits: on the motor shaft (counts are divided by the transmission) or on
/// the joint (output) side, as the TTI-Exo's 800 000 pulses/rev (sensing.encoder_location).
enum class EncoderLocation { kMotor, kJoint };

/// Nominal friction the controller is given (datasheet or calibration), symmetric per joint.
/// The friction a controller is given (a calibration, or the catalogue values): levels by
/// direction of motion, and their means.
struct FrictionModel {
  VecJ coulomb;                   ///< [N] or [N m], mean of both directions
  VecJ viscous;                   ///< [N s/m] or [N m s/rad], mean of both directions
  VecJ coulomb_pos, coulomb_neg;  ///< moving towards + / - (magnitudes)
  VecJ viscous_pos, viscous_neg;
  /// The same level in both directions.
  static FrictionModel symmetric(const VecJ& coulomb, const VecJ& viscous) {
    return {coulomb, viscous, coulomb, coulomb, viscous, viscous};
  }
};

struct SafetyLimits {
  double max_force_n = 0.0;    ///< commanded effort limit of prismatic joints [N]
  double max_torque_nm = 0.0;  ///< commanded effort limit of revolute joints [N m]
  VecJ max_joint_velocity;     ///< [m/s] or [rad/s]
  VecJ joint_position_min;     ///< [m] or [rad]
  VecJ joint_position_max;     ///< [m] or [rad]
  /// Trip level of the F/T sensor's force magnitude [N]; 0 = no F/T sensor check.
  double max_interaction_force_n = 0.0;
  VecJ max_effort_rate;          ///< commanded effort's rate of change [N/s] or [N m/s]
  double watchdog_s = 0.0;       ///< longest gap without a fresh measurement or a command [s]
  int max_deadline_misses = 20;  ///< consecutive missed deadlines before a stop
  enum class SafeState { kTorqueOff, kDampedStop, kZeroVelocity };
  SafeState safe_state = SafeState::kTorqueOff;
  VecJ stop_damping;  ///< damped stop's damping [N s/m] or [N m s/rad] (kDampedStop)
  /// A velocity drive's reference: largest change per second [m/s^2] or [rad/s^2] (a step the
  /// drive's loop would answer with more than its current); also the zero-velocity stop's
  /// deceleration. Empty for effort drives.
  VecJ max_velocity_command_rate;
};

/// The drive's inner velocity loop (actuation.velocity_loop): i_ref = kp e + ki int(e).
struct VelocityLoopSpec {
  bool present = false;
  VecJ kp;  ///< [A s/rad] or [A s/m]
  VecJ ki;  ///< [A/rad] or [A/m]
  double velocity_filter_hz = 0.0;
  /// The drive's configured current limit on its velocity loop's output [A] (firmware), at or
  /// below the motor's peak: the loop stays within the supervisor's effort limit by itself.
  VecJ current_limit;
};

/// A wrist force/torque sensor as its datasheet states it (sensing.force_torque).
struct ForceTorqueSpec {
  bool present = false;
  double noise_std_n = 0.0, noise_std_nm = 0.0;    ///< 1 sigma
  double resolution_n = 0.0, resolution_nm = 0.0;  ///< quantization steps
  double full_scale_n = 0.0;
  double handle_mass_kg = 0.0;  ///< the tool beyond the sensor, as stated
};

/// Elastic joints (actuation.elastic): a two-mass joint per actuator, the motor (its reflected
/// rotor inertia, rotor_inertia x N^2) coupled to the link through a spring-damper, the
/// transmission's compliance (Harmonic Drive, torque sensor, tendon). The values a controller
/// is given: the characterized stiffness and damping (Rehab-Exos sec. III-A1); the unit's own
/// are in plant.elastic. Encoders are on the motor (sensing.encoder_location: motor).
struct ElasticSpec {
  bool present = false;
  VecJ stiffness;  ///< k_t, link side [N m/rad]
  VecJ damping;    ///< c_t [N m s/rad]
};

/// Joint torque sensors (sensing.joint_torque): the transmitted torque read through an ADC.
struct JointTorqueSensorSpec {
  bool present = false;
  VecJ full_scale_nm;  ///< the ADC's range is +-this [N m]
  int adc_bits = 14;
  VecJ noise_std_nm;  ///< 1 sigma [N m]
  /// The ADC's step: 2 full_scale / 2^bits [N m].
  double resolution(int j) const { return 2.0 * full_scale_nm[j] / double(1L << adc_bits); }
};

/// The supply voltage bounds the motor torque as the back-EMF grows (actuation.voltage_limit;
/// Rehab-Exos eq. (14)): Kt (+-V - Ke w_motor) / R, motor side.
struct VoltageLimitSpec {
  bool present = false;
  VecJ supply_v, resistance_ohm, back_emf_v_s_per_rad;
};

/// A motion-capture stream of the handle (sensing.mocap), for offline analysis only.
struct MocapSpec {
  bool present = false;
  double rate_hz = 0.0;
  double noise_std_m = 0.0;
};

struct DeviceConfig {
  std::string name;
  std::string dir;         ///< folder holding the device files
  std::string yaml_path;   ///< device.yaml
  std::string model_path;  ///< MJCF
  std::string ee_site;
  std::vector<int> task_axes;  ///< world axes (0 x, 1 y, 2 z) of the task plane
  int dofs = 0;
  std::vector<std::string> joint_names;
  std::vector<JointType> joint_types;

  // Actuation (datasheet values; the controller may use them).
  CommandInterface command = CommandInterface::kCurrent;
  VecJ torque_constant;     ///< Kt [N m/A]
  VecJ transmission_ratio;  ///< joint effort per motor torque: 1/R [1/m] or gear ratio [-]
  VecJ rotor_inertia;       ///< motor-side inertia [kg m^2]
  VecJ reflected_inertia;   ///< rotor_inertia * ratio^2: [kg] or [kg m^2]
  VecJ rated_torque;        ///< motor torque [N m]
  VecJ peak_torque;         ///< motor torque [N m]
  VecJ current_loop_bandwidth_hz;
  VelocityLoopSpec velocity_loop;  ///< CommandInterface::kJointVelocity only
  ElasticSpec elastic;             ///< elastic joints (motor state apart from the link)
  VoltageLimitSpec voltage_limit;

  // Sensing.
  EncoderLocation encoder_location = EncoderLocation::kMotor;
  VecJ encoder_resolution;  ///< joint-side quantum [m] or [rad]
  VecJ current_noise_std;   ///< [A]
  VecJ current_resolution;  ///< [A]
  double control_period_s = 0.01;
  double physics_timestep_s = 0.001;
  /// Measurement-to-actuation latency: a command acts latency_steps physics steps after the
  /// measurement it was computed from was taken (sensing.latency_s / physics_timestep_s).
  double latency_s = 0.0;
  int latency_steps = 0;
  ForceTorqueSpec force_torque;
  JointTorqueSensorSpec joint_torque;
  MocapSpec mocap;

  // Controller model.
  double model_mass_scale = 1.0;
  FrictionModel model_friction;

  SafetyLimits safety;

  /// Peak joint effort (motor peak torque through the transmission): [N] or [N m].
  VecJ peak_joint_effort() const;
  /// The supervisor's commanded-effort trip level per joint: safety.max_force_n on prismatic
  /// joints, safety.max_torque_nm on revolute ones [N] or [N m].
  VecJ effort_trip_level() const;
  /// Holding a unit mass against gravity in task coordinates: +g along world z, 0 elsewhere
  /// [m/s^2] (a mass m needs the end-effector force m x this).
  VecT gravity_task() const;
  /// Joint effort produced by motor currents (Kt * i * ratio), datasheet model.
  VecJ effort_from_current(const VecJ& current) const;
  /// Datasheet joint effort per unit of the drive's effort command: Kt x ratio per ampere for
  /// current and velocity drives (a velocity drive's effort command is a current), 1 for torque
  /// drives [N or N m per command unit].
  VecJ effort_per_command() const;
  /// Motor current that produces a joint effort (inverse of effort_from_current).
  VecJ current_from_effort(const VecJ& effort) const;
  /// The drive's own command mode (a velocity drive also takes kCurrent).
  Command::Mode native_command_mode() const;
};

struct Device {
  /// Every parameter after overrides except the plant block: what controllers, estimators and
  /// identification may read.
  core::ParamTree params;
  DeviceConfig config;
  /// device.yaml's `plant` block (the simulated unit's truth and spreads), kept apart: only
  /// sim/ (sim/plant_truth.hpp) and evaluation code read it.
  core::ParamTree plant;
  /// The whole tree, plant block included (for `rehab params` and metadata).
  nlohmann::ordered_json full_params() const;
};

/// A device found by name on the device search path (core::device_search_path():
/// REHAB_DEVICE_PATH's folders, then the installed or build tree's share/rehab/devices).
struct FoundDevice {
  std::string name;       ///< its folder's name, what --device takes
  std::string folder;     ///< the search-path folder it was found in
  std::string dir;        ///< folder/name
  bool shadowed = false;  ///< an earlier folder of the search path has a device of that name
};
/// Every device of every folder of the search path, in search order and by name within a
/// folder (shadowed ones included and marked). Throws ConfigError for a REHAB_DEVICE_PATH entry
/// that is not a folder.
std::vector<FoundDevice> find_devices();
/// Names of the devices found by name (the first of each name on the search path), sorted.
std::vector<std::string> builtin_device_names();

/// One `key=value` override; `option` names it in errors (empty: "--set KEY"; or e.g. "--kp"
/// when a CLI option was turned into an override).
struct Override {
  std::string assignment;
  std::string option;
};

/// Loads a device by built-in name or by path to a folder with model.xml and device.yaml,
/// applies `key=value` overrides in order (each key must be in the device schema), and validates
/// every key (model/device_schema.hpp) and the cross-key rules. Throws ConfigError (listing every
/// problem found).
Device load_device(const std::string& name_or_path, const std::vector<std::string>& overrides = {});
Device load_device_with(const std::string& name_or_path, const std::vector<Override>& overrides);

/// The same checks, collecting every problem instead of throwing (for `rehab check`). Errors
/// that stop the reading itself (no folder, unreadable or malformed YAML, a bad override) still
/// throw ConfigError. `dev.config` is filled only when there is no problem.
void validate_device(const std::string& name_or_path, const std::vector<Override>& overrides,
                     Device& dev, std::vector<core::Problem>& problems);

/// The MJCF file that `kinematics.model` names, as a path under `dir`. The value must be a
/// relative path that stays inside the device folder both as written (no leading '..' after
/// normalisation, not absolute) and after symbolic links are resolved (a link to a file outside
/// the folder is refused); an existing target must be a regular file. ConfigError otherwise
/// (the device file or --set option, key kinematics.model).
std::string device_model_path(const core::ParamTree& params, const std::string& dir);

/// Builds the typed config from a parameter tree (validation included).
DeviceConfig parse_device_config(const core::ParamTree& params, const std::string& dir);

}  // namespace rehab::model
