#include "rehab/model/device_schema.hpp"

#include <cmath>

#include "rehab/core/error.hpp"
#include "rehab/model/device.hpp"

namespace rehab::model {
namespace {

using core::KeySpec;
using core::LengthRule;
using core::Range;
using core::ValueKind;

constexpr double kInf = std::numeric_limits<double>::infinity();

KeySpec number(std::string key, std::string feature, Range r, std::string unit, std::string doc) {
  KeySpec k;
  k.key = std::move(key);
  k.feature = std::move(feature);
  k.kind = ValueKind::kNumber;
  k.range = r;
  k.unit = std::move(unit);
  k.doc = std::move(doc);
  return k;
}
KeySpec whole(std::string key, std::string feature, Range r, std::string doc) {
  KeySpec k = number(std::move(key), std::move(feature), r, "-", std::move(doc));
  k.kind = ValueKind::kInteger;
  return k;
}
KeySpec list(std::string key, std::string feature, LengthRule len, Range r, std::string unit,
             std::string doc) {
  KeySpec k = number(std::move(key), std::move(feature), r, std::move(unit), std::move(doc));
  k.kind = ValueKind::kNumberList;
  k.length = len;
  return k;
}
KeySpec joints(std::string key, std::string feature, Range r, std::string unit, std::string doc) {
  return list(std::move(key), std::move(feature), LengthRule::kPerJoint, r, std::move(unit),
              std::move(doc));
}
KeySpec axes(std::string key, std::string feature, Range r, std::string unit, std::string doc) {
  return list(std::move(key), std::move(feature), LengthRule::kPerTaskAxis, r, std::move(unit),
              std::move(doc));
}
KeySpec one_or_axes(std::string key, std::string feature, Range r, std::string unit,
                    std::string doc) {
  return list(std::move(key), std::move(feature), LengthRule::kOneOrPerTaskAxis, r, std::move(unit),
              std::move(doc));
}
KeySpec bounded(std::string key, std::string feature, int lo, int hi, Range r, std::string unit,
                std::string doc) {
  KeySpec k = list(std::move(key), std::move(feature), LengthRule::kBounded, r, std::move(unit),
                   std::move(doc));
  k.min_len = lo;
  k.max_len = hi;
  return k;
}
KeySpec text(std::string key, std::string feature, std::string doc) {
  KeySpec k = number(std::move(key), std::move(feature), Range::any(), "", std::move(doc));
  k.kind = ValueKind::kText;
  return k;
}
KeySpec choice(std::string key, std::string feature, std::vector<std::string> choices,
               std::string doc) {
  KeySpec k = text(std::move(key), std::move(feature), std::move(doc));
  k.kind = ValueKind::kChoice;
  k.choices = std::move(choices);
  return k;
}
KeySpec flag(std::string key, std::string feature, std::string doc) {
  KeySpec k = text(std::move(key), std::move(feature), std::move(doc));
  k.kind = ValueKind::kBoolean;
  return k;
}
KeySpec optional(KeySpec k) {
  k.required = false;
  return k;
}

const Range kPos = Range::positive(kInf);
const Range kNonNeg = Range::non_negative(kInf);
const Range kUnit = Range::open(0.0, 1.0);
const Range kAsym = Range::open(-1.0, 1.0);
const Range kFreq = Range::positive(1e5);        // [Hz]
const Range kDuration = Range::positive(600.0);  // [s] one phase of an exercise
const Range kPause = Range::non_negative(600.0);
const Range kAngleDeg = Range::closed(-360.0, 360.0);
const Range kAngleRad = Range::closed(-2.0 * 3.141592653589793, 2.0 * 3.141592653589793);
const Range kPosition = Range::closed(-10.0, 10.0);  // [m] or [rad]

std::vector<KeySpec> build_keys() {
  const std::string D = "device";
  std::vector<KeySpec> k = {
      text("name", D, "device name, as used by --device"),
      text("description", D, "one line shown by `rehab devices`"),
      text("kinematics.model", D,
           "MJCF file, a relative path inside the device folder (not absolute, no '..' out of "
           "it, no symbolic link out of it)"),
      text("kinematics.ee_site", D, "MJCF site at the handle (end effector)"),
      text("kinematics.task_axes", D,
           "world axes of the task plane: two or three different ones of x, y, z"),
      choice("actuation.command", D, {"current", "torque", "velocity"},
             "what the controller commands: motor current [A], joint torque (drive with an "
             "inner torque loop) or joint velocity (drive with inner velocity and current "
             "loops, which also takes current commands)"),
      joints("actuation.torque_constant_nm_per_a", D, Range::positive(100.0), "N m/A",
             "motor torque constant Kt (datasheet)"),
      choice("actuation.transmission", D, {"pulley", "gear"},
             "pulley (prismatic joint, force = torque / R) or gear (torque x N)"),
      optional(joints("actuation.pulley_radius_m", D, Range::positive(1.0), "m",
                      "pulley radius R (needed with transmission: pulley)")),
      optional(joints("actuation.gear_ratio", D, Range::closed(1.0, 10000.0), "-",
                      "gear reduction N (needed with transmission: gear)")),
      joints("actuation.rotor_inertia_kgm2", D, Range::non_negative(1.0), "kg m^2",
             "motor-side inertia (rotor + pulleys); reflected to the joint as I N^2 or I/R^2"),
      joints("actuation.rated_torque_nm", D, Range::positive(1000.0), "N m",
             "continuous motor torque"),
      joints("actuation.peak_torque_nm", D, Range::positive(1000.0), "N m",
             "peak motor torque; the drive saturates here"),
      joints("actuation.current_loop_bandwidth_hz", D, kFreq, "Hz",
             "first-order bandwidth of the drive's current (or torque) loop"),
      {},  // encoder counts: whole numbers, filled below
      choice("sensing.encoder_location", D, {"motor", "joint"},
             "encoder on the motor shaft (counts divided by the transmission) or on the joint"),
      joints("sensing.current_noise_std_a", D, Range::non_negative(10.0), "A",
             "current measurement noise, 1 sigma"),
      joints("sensing.current_resolution_a", D, Range::non_negative(10.0), "A",
             "current measurement quantization step (0 = none)"),
      number("sensing.control_period_s", D, Range::closed(1e-4, 0.05), "s",
             "controller period (a whole multiple of the physics step)"),
      number("sensing.physics_timestep_s", D, Range::closed(1e-5, 1e-3), "s",
             "simulation step (at most 1 ms, at least 10 us)"),
      number("sensing.latency_s", D, Range::non_negative(0.1), "s",
             "measurement-to-actuation latency: a command acts this long after the measurement "
             "it was computed from (a whole number of physics steps)"),
      number("plant.mass_scale", D, Range::closed(0.1, 10.0), "-",
             "the simulated robot's masses = MJCF masses x this (truth; no controller reads it)"),
      joints("plant.friction.coulomb", D, Range::non_negative(1000.0), "N or N m",
             "LuGre Coulomb level, mean of both directions (truth)"),
      joints("plant.friction.viscous", D, Range::non_negative(1000.0), "N s/m or N m s/rad",
             "viscous friction, mean of both directions (truth)"),
      joints("plant.friction.direction_asymmetry", D, kAsym, "-",
             "Coulomb level x (1 + a) moving positive, x (1 - a) negative (truth)"),
      joints("plant.friction.viscous_direction_asymmetry", D, kAsym, "-",
             "viscous level x (1 + a) moving positive, x (1 - a) negative (truth)"),
      joints("plant.friction.stribeck_ratio", D, Range::closed(1.0, 10.0), "-",
             "breakaway / Coulomb level (1 = no Stribeck dip)"),
      joints("plant.friction.stribeck_velocity", D, Range::positive(10.0), "m/s or rad/s",
             "Stribeck velocity"),
      joints("plant.friction.bristle_stiffness", D, Range::positive(1e9), "N/m or N m/rad",
             "LuGre sigma0"),
      joints("plant.friction.bristle_damping", D, Range::non_negative(1e7), "N s/m or N m s/rad",
             "LuGre sigma1"),
      joints("plant.friction_ripple.amplitude", D, Range::closed(0.0, 0.5), "-",
             "Coulomb level x (1 + A sin(2 pi q / wavelength + phase)) along the travel; the "
             "phase is drawn per unit"),
      joints("plant.friction_ripple.wavelength", D, Range::positive(100.0), "m or rad",
             "period of the Coulomb ripple along the joint's travel"),
      number("plant.warmup.coulomb_drop", D, Range::closed(0.0, 0.9), "-",
             "fraction by which the Coulomb level falls from cold to warm"),
      number("plant.warmup.viscous_drop", D, Range::closed(0.0, 0.9), "-",
             "fraction by which the viscous level falls from cold to warm"),
      number("plant.warmup.time_constant_s", D, Range::positive(1e5), "s",
             "warm-up time constant: level x (1 - drop (1 - exp(-t_on / T)))"),
      joints("plant.cogging.amplitude_nm", D, Range::non_negative(100.0), "N m",
             "motor torque ripple (cogging) amplitude at the motor shaft"),
      {},  // cogging periods: whole numbers, filled below
      number("plant.variation.scale", D, Range::closed(0.0, 3.0), "-",
             "multiplies every spread below; 0 = every seed is the nominal unit"),
      number("plant.variation.body_mass", D, Range::closed(0.0, 0.5), "-",
             "per-body mass error of a unit, half-width of a uniform draw (relative)"),
      number("plant.variation.body_com", D, Range::closed(0.0, 0.5), "-",
             "per-body error of the centre-of-mass offset (relative, each body one factor)"),
      number("plant.variation.body_inertia", D, Range::closed(0.0, 0.5), "-",
             "per-body rotational-inertia error (relative)"),
      number("plant.variation.rotor_inertia", D, Range::closed(0.0, 0.5), "-",
             "per-joint error of the reflected rotor inertia (relative)"),
      number("plant.variation.torque_constant", D, Range::closed(0.0, 0.5), "-",
             "per-joint torque-constant error (a torque drive: its torque gain) (relative)"),
      number("plant.variation.coulomb", D, Range::closed(0.0, 0.9), "-",
             "Coulomb level error per joint and per direction (relative)"),
      number("plant.variation.viscous", D, Range::closed(0.0, 0.9), "-",
             "viscous level error per joint and per direction (relative)"),
      joints("plant.variation.current_offset_a", D, Range::non_negative(10.0), "A",
             "current-sensor offset of a unit, half-width of a uniform draw (absolute)"),
      number("model.mass_scale", D, Range::closed(0.1, 10.0), "-",
             "the controller's model masses = MJCF masses x this"),
      joints("model.friction.coulomb", D, Range::non_negative(1000.0), "N or N m",
             "catalogue Coulomb friction (a stated datasheet-class value, not an identified "
             "one): used only where no calibration is given"),
      joints("model.friction.viscous", D, Range::non_negative(1000.0), "N s/m or N m s/rad",
             "catalogue viscous friction, used only where no calibration is given"),
      number("safety.max_force_n", D, Range::positive(1e5), "N",
             "supervisor trip level of commanded force (prismatic joints)"),
      number("safety.max_torque_nm", D, Range::positive(1e5), "N m",
             "supervisor trip level of commanded torque (revolute joints)"),
      joints("safety.max_joint_velocity", D, Range::positive(100.0), "m/s or rad/s",
             "supervisor trip level of joint speed"),
      joints("safety.joint_position_min", D, kPosition, "m or rad", "workspace lower bound"),
      joints("safety.joint_position_max", D, kPosition, "m or rad", "workspace upper bound"),
      joints("safety.max_effort_rate", D, Range::positive(1e7), "N/s or N m/s",
             "supervisor trip level of the commanded effort's rate of change (a command spike; "
             "after a reset the first command is judged against the measured joint torque, or "
             "zero without torque sensors)"),
      number("safety.watchdog_s", D, Range::positive(1.0), "s",
             "longest time without a fresh measurement or a new command before a safety stop "
             "(communication loss)"),
      number("safety.max_deadline_misses", D, Range::closed(1.0, 1000.0), "1",
             "consecutive missed control deadlines that stop the real-time loop (whole number)"),
      choice("safety.safe_state", D, {"torque_off", "damped_stop", "zero_velocity"},
             "what a trip does: torque off, a damped stop (effort -stop_damping x velocity, "
             "within the effort limit), or a zero velocity reference held by the drive's own "
             "loop (velocity drives only)"),
      optional(joints("safety.stop_damping", D, Range::positive(1e5), "N s/m or N m s/rad",
                      "damping of the damped stop (safety.safe_state: damped_stop)")),
      optional(joints("safety.max_velocity_command_rate", D, Range::positive(1e5),
                      "m/s^2 or rad/s^2",
                      "a velocity drive's reference: trip level of its rate of change, and the "
                      "deceleration of the zero-velocity stop (actuation.command: velocity)")),

      number("controller.velocity_filter_hz", "velocity_estimate", kFreq, "Hz",
             "low-pass of the encoder velocity (below Nyquist of the control rate)"),

      axes("controller.kp", "impedance", Range::non_negative(1e5), "N/m",
           "task stiffness K_P (Zollo eq. 20)"),
      axes("controller.kd", "impedance", Range::non_negative(1e4), "N s/m",
           "task damping K_D (Zollo eq. 20)"),
      number("controller.desired_mass_kg", "impedance", Range::non_negative(1000.0), "kg",
             "M_d of Zollo eq. (20); 0 = the model's own apparent mass"),
      flag("controller.friction_compensation", "impedance", "compensate friction (Zollo eq. 18)"),
      number("controller.friction_sign_band_mps", "impedance", Range::positive(1.0), "m/s",
             "ramp of sign() on the reference velocity"),
      number("controller.friction_velocity_deadband_mps", "impedance", Range::positive(1.0), "m/s",
             "no Coulomb push from the velocity estimate below this speed"),
      choice("controller.friction_velocity", "impedance", {"reference", "measured"},
             "the velocity of the compensation's sign and viscous term: the reference while it "
             "moves (feed-forward), or the measured one as Zollo eq. (18) writes it"),
      number("controller.friction_measured_deadband_mps", "impedance", Range::positive(1.0), "m/s",
             "the dead band of the measured-velocity compensation"),
      flag("controller.friction_adaptation", "impedance",
           "adapt the compensated friction levels online (docs/FRICTION.md)"),
      number("controller.friction_adaptation_gains.coulomb_per_s", "impedance",
             Range::non_negative(100.0), "1/s", "gamma_c: dFc/dt = gamma_c f_pd sgn(v)"),
      number("controller.friction_adaptation_gains.viscous_per_m2", "impedance",
             Range::non_negative(1e4), "1/m^2", "gamma_v: dFv/dt = gamma_v f_pd v"),
      number("controller.friction_adaptation_gains.coulomb_slew", "impedance",
             Range::non_negative(100.0), "N/s", "fastest change of a Coulomb level"),
      number("controller.friction_adaptation_gains.viscous_slew", "impedance",
             Range::non_negative(1000.0), "N s/m per s", "fastest change of a viscous level"),
      number("controller.friction_adaptation_gains.min_factor", "impedance",
             Range::closed(0.0, 1.0), "-", "lowest level / the calibrated level"),
      number("controller.friction_adaptation_gains.max_factor", "impedance",
             Range::closed(1.0, 10.0), "-", "highest level / the calibrated level"),

      bounded("console.kp_range_n_per_m", "console", 2, 2, Range::non_negative(1e5), "N/m",
              "[min, max] of the task stiffness K_P the therapist console accepts (`rehab "
              "serve`; within controller.kp's range)"),
      bounded("console.kd_range_ns_per_m", "console", 2, 2, Range::non_negative(1e4), "N s/m",
              "[min, max] of the task damping K_D the therapist console accepts"),

      axes("exercise.clock.centre_m", "clock", kPosition, "m", "P1, the clock's centre"),
      number("exercise.clock.radius_m", "clock", Range::positive(1.0), "m",
             "distance P1 to P2..P9"),
      number("exercise.clock.move_time_s", "clock", Range::positive(60.0), "s",
             "duration of one point-to-point move"),
      number("exercise.clock.hold_time_s", "clock", Range::non_negative(60.0), "s",
             "pause at each target"),

      one_or_axes("subject.stiffness_n_per_m", "endpoint_subject", Range::non_negative(1e5), "N/m",
                  "hand endpoint stiffness of the simulated person (one number: the same on "
                  "every axis)"),
      one_or_axes("subject.damping_ns_per_m", "endpoint_subject", Range::non_negative(1e4), "N s/m",
                  "hand endpoint damping (one number: every axis)"),
      optional(number("subject.hand_mass_kg", "endpoint_subject", Range::non_negative(50.0), "kg",
                      "mass added at the handle (absent: none)")),
  };
  KeySpec counts = list("sensing.encoder_counts_per_rev", D, LengthRule::kPerJoint,
                        Range::closed(4.0, 1e9), "counts/rev", "encoder counts per revolution");
  counts.kind = ValueKind::kIntegerList;
  KeySpec cogging =
      list("plant.cogging.periods_per_rev", D, LengthRule::kPerJoint, Range::closed(0.0, 1000.0),
           "-", "cogging periods per motor revolution (0 = none)");
  cogging.kind = ValueKind::kIntegerList;
  bool first_blank = true;
  for (auto& s : k)
    if (s.key.empty()) {
      s = first_blank ? counts : cogging;
      first_blank = false;
    }

  const std::string C = "zollo_calibration";
  const std::string st = "calibration.static_friction.", vi = "calibration.viscous_friction.",
                    fc = "calibration.force_current.", fs = "calibration.force_sensor.";
  std::vector<KeySpec> cal = {
      whole(st + "trials", C, Range::closed(2, 200), "trials per axis and direction (eq. 9-11)"),
      number(st + "confidence", C, kUnit, "-", "confidence level of the Student-t interval"),
      number(st + "workspace_fraction", C, kUnit, "-", "trial points in this central fraction"),
      number(st + "coarse_rate_a_per_s", C, Range::positive(100.0), "A/s", "first current ramp"),
      number(st + "fine_start_fraction", C, Range::closed(0.0, 0.99), "-",
             "second ramp starts at this fraction of the first result"),
      number(st + "fine_rate_a_per_s", C, Range::positive(100.0), "A/s", "second current ramp"),
      number(st + "motion_speed_mps", C, Range::positive(1.0), "m/s",
             "speed that counts as motion"),
      whole(vi + "trials", C, Range::closed(4, 500), "constant-velocity trials (eq. 12-16)"),
      number(vi + "window_s", C, Range::positive(30.0), "s",
             "length of each trial's window (rounded to whole friction periods, below)"),
      joints(vi + "friction_period", C, Range::positive(100.0), "m or rad",
             "travel after which the friction repeats (one pulley turn); each window covers a "
             "whole number of these, at least one, so friction that varies along the travel "
             "averages out instead of biasing F_v"),
      number(vi + "speed_min_mps", C, Range::positive(5.0), "m/s", "slowest trial speed"),
      number(vi + "speed_max_mps", C, Range::positive(5.0), "m/s", "fastest trial speed"),
      number(vi + "ramp_s", C, Range::positive(10.0), "s", "acceleration to the trial speed"),
      number(vi + "settle_s", C, Range::non_negative(10.0), "s", "wait before the window"),
      whole(fc + "moves", C, Range::closed(8, 5000), "point-to-point moves (eq. 22-23)"),
      bounded(fc + "masses_kg", C, 2, 10, Range::non_negative(50.0), "kg",
              "hanging masses; the first is 0 (free motion)"),
      whole(fc + "directions", C, Range::closed(4, 64), "radial move directions"),
      number(fc + "move_distance_m", C, Range::positive(1.0), "m", "length of each move"),
      number(fc + "move_time_s", C, Range::positive(10.0), "s", "duration of each move"),
      number(fc + "pause_s", C, Range::non_negative(10.0), "s", "rest between moves"),
      number(fc + "settle_s", C, Range::non_negative(10.0), "s", "settling before the first move"),
      number(fc + "current_filter_hz", C, kFreq, "Hz", "low-pass of the estimator's current"),
      number(fc + "motion_band_mps", C, Range::positive(1.0), "m/s", "speed that counts as motion"),
      number("calibration.tracking.bandwidth_hz", C, Range::positive(100.0), "Hz",
             "joint PD bandwidth of the calibration moves"),
      number("calibration.tracking.damping_ratio", C, Range::positive(10.0), "-",
             "joint PD damping ratio"),
      number(fs + "resolution_n", C, Range::non_negative(10.0), "N", "F/T sensor resolution"),
      number(fs + "full_scale_n", C, Range::positive(1e4), "N", "F/T sensor full scale"),
      number(fs + "noise_std_n", C, Range::non_negative(10.0), "N", "F/T sensor noise, 1 sigma"),
      number(fs + "filter_hz", C, kFreq, "Hz", "F/T sensor low-pass"),
      number(fs + "mass_kg", C, Range::non_negative(10.0), "kg", "F/T sensor mass on the handle"),
  };
  k.insert(k.end(), cal.begin(), cal.end());

  const std::string J = "joint_control";
  std::vector<KeySpec> jc = {
      number("controller.accel_filter_hz", J, kFreq, "Hz",
             "approximate differentiation for acceleration (Ugurlu sec. III-B)"),
      number("controller.dob_cutoff_hz", J, kFreq, "Hz", "DOB filter f as a torque estimator"),
      number("controller.dob_noise_filter_hz", J, Range::non_negative(1e5), "Hz",
             "second pole of the torque estimator (0 = plain first-order DOB)"),
      number("controller.friction_deadband_rad_s", J, Range::non_negative(10.0), "rad/s",
             "no friction compensation below this speed"),
      number("controller.pid.dob_cutoff_hz", J, kFreq, "Hz", "DOB filter when fed back"),
      joints("controller.pid.kp", J, Range::non_negative(1e6), "N m/rad", "PID proportional"),
      joints("controller.pid.ki", J, Range::non_negative(1e7), "N m/(rad s)", "PID integral"),
      joints("controller.pid.kd", J, Range::non_negative(1e5), "N m s/rad", "PID derivative"),
      joints("controller.spring.stiff_k", J, Range::non_negative(1e4), "N m/rad",
             "virtual spring, stiff setting (Ugurlu eq. 13)"),
      joints("controller.spring.soft_k", J, Range::non_negative(1e4), "N m/rad",
             "virtual spring, soft setting"),
      joints("controller.spring.b", J, Range::non_negative(1e3), "N m s/rad", "virtual damper"),
  };
  k.insert(k.end(), jc.begin(), jc.end());

  const std::string I = "ramp_identification", id = "identification.";
  std::vector<KeySpec> ri = {
      bounded(id + "speeds_rad_s", I, 1, 32, Range::positive(20.0), "rad/s",
              "sweep speeds (Ugurlu sec. III-D)"),
      number(id + "min_travel_rad", I, Range::positive(6.3), "rad", "least travel of a sweep"),
      number(id + "sweep_time_s", I, Range::positive(60.0), "s", "longest time at speed"),
      number(id + "max_travel_rad", I, Range::positive(6.3), "rad", "largest travel of a sweep"),
      number(id + "accel_rad_s2", I, Range::positive(1e4), "rad/s^2", "speed changes"),
      number(id + "settle_s", I, Range::non_negative(10.0), "s", "samples start after this"),
      joints(id + "friction_period_rad", I, Range::positive(6.3), "rad",
             "period of the gear's friction ripple along the travel (windows cover whole ones)"),
      joints(id + "sweep_centre_rad", I, kAngleRad, "rad", "centre of each joint's sweeps"),
      joints(id + "held_at_rad", I, kAngleRad, "rad", "where each joint is held"),
      joints(id + "kp", I, Range::non_negative(1e6), "N m/rad", "ramp controller proportional"),
      joints(id + "ki", I, Range::non_negative(1e7), "N m/(rad s)", "ramp controller integral"),
      joints(id + "kd", I, Range::non_negative(1e5), "N m s/rad", "ramp controller derivative"),
      number(id + "drive_gain.mass_kg", I, Range::positive(50.0), "kg",
             "known calibration mass fixed at the hand (drive-gain calibration)"),
  };
  k.insert(k.end(), ri.begin(), ri.end());
  // A dithered position hold (experiments' HoldSpec): the drive-gain calibration and the load
  // weighing.
  auto hold_keys = [&k](const std::string& pre, const std::string& feature) {
    k.push_back(joints(pre + "hold_deg", feature, kAngleDeg, "deg", "posture of the holds"));
    k.push_back(
        number(pre + "dither_deg", feature, Range::non_negative(10.0), "deg", "dither amplitude"));
    k.push_back(
        number(pre + "dither_hz", feature, Range::positive(10.0), "Hz", "dither frequency"));
    k.push_back(number(pre + "settle_s", feature, kPause, "s", "settling before averaging"));
    k.push_back(number(pre + "average_s", feature, kDuration, "s", "averaging time of each hold"));
  };
  hold_keys(id + "drive_gain.", I);

  const std::string pa = "exercise.passive.", ac = "exercise.active.", as = "exercise.assist.",
                    we = "exercise.weigh.";
  std::vector<KeySpec> ex = {
      number(pa + "amplitude_deg", "passive", Range::positive(90.0), "deg", "sine amplitude"),
      number(pa + "frequency_hz", "passive", Range::positive(10.0), "Hz", "sine frequency"),
      joints(pa + "centre_deg", "passive", kAngleDeg, "deg", "sine centre per joint"),
      number(pa + "duration_s", "passive", kDuration, "s", "length of the task"),
      joints(ac + "rest_deg", "active", kAngleDeg, "deg", "virtual spring rest"),
      joints(ac + "amplitude_deg", "active", Range::non_negative(180.0), "deg",
             "intended motion amplitude"),
      number(ac + "period_s", "active", Range::positive(60.0), "s", "metronome period"),
      whole(ac + "cycles", "active", Range::closed(1, 100), "up-down cycles"),
      joints(as + "low_deg", "assist", kAngleDeg, "deg", "lift start posture"),
      joints(as + "high_deg", "assist", kAngleDeg, "deg", "lift end posture"),
      number(as + "move_time_s", "assist", Range::positive(60.0), "s", "duration of a lift"),
      number(as + "hold_time_s", "assist", Range::non_negative(60.0), "s", "hold at each end"),
      whole(as + "cycles", "assist", Range::closed(1, 100), "lift cycles"),
      number(as + "load_kg", "assist", Range::non_negative(50.0), "kg", "dumbbell mass"),
      flag(as + "full_carries_arm_weight", "assist",
           "full assistance also carries the strapped arm's weight (ours; Ugurlu's Cases 2 and "
           "3 compensate the robot and the tip only)"),
  };
  k.insert(k.end(), ex.begin(), ex.end());
  hold_keys(we, "assist");

  const std::string W = "wearer", su = "subject.";
  std::vector<KeySpec> we_keys = {
      number(su + "body_mass_kg", W, Range::closed(30.0, 200.0), "kg",
             "stated body mass (an adult's)"),
  };
  for (const std::string seg : {"upper_arm", "forearm_hand"}) {
    we_keys.push_back(number(su + seg + ".mass_fraction", W, Range::open(0.0, 0.2), "-",
                             "segment mass / body mass (Winter)"));
    we_keys.push_back(number(su + seg + ".com_fraction", W, kUnit, "-",
                             "CoM / segment length from the proximal joint"));
    we_keys.push_back(number(su + seg + ".gyration_fraction", W, Range::positive(1.0), "-",
                             "radius of gyration / segment length"));
  }
  std::vector<KeySpec> we_rest = {
      number(su + "variation.segment_mass", W, Range::non_negative(0.5), "-",
             "1-sigma relative spread by seed"),
      number(su + "variation.segment_com", W, Range::non_negative(0.5), "-", "1-sigma spread"),
      number(su + "variation.impedance", W, Range::non_negative(1.0), "-", "1-sigma spread"),
      number(su + "variation.strength", W, Range::non_negative(1.0), "-", "1-sigma spread"),
      number(su + "variation.trial_rest_deg", W, Range::non_negative(30.0), "deg",
             "trial-to-trial change of the relaxed posture (half-width of a uniform draw)"),
      number(su + "variation.trial_tone", W, Range::non_negative(0.5), "-",
             "trial-to-trial change of the relaxed arm's stiffness and damping (relative)"),
      joints(su + "passive_stiffness_nm_per_rad", W, Range::non_negative(1e3), "N m/rad",
             "relaxed arm joint stiffness"),
      joints(su + "passive_damping_nms_per_rad", W, Range::non_negative(100.0), "N m s/rad",
             "relaxed arm joint damping"),
      joints(su + "rest_deg", W, kAngleDeg, "deg", "relaxed posture"),
      joints(su + "range_min_deg", W, kAngleDeg, "deg",
             "the arm's anatomical range of motion, lower end (the workspace of a run without "
             "the exoskeleton)"),
      joints(su + "range_max_deg", W, kAngleDeg, "deg", "anatomical range of motion, upper end"),
      joints(su + "active_stiffness_nm_per_rad", W, Range::positive(1e4), "N m/rad",
             "voluntary tracking stiffness"),
      joints(su + "active_damping_nms_per_rad", W, Range::positive(1e3), "N m s/rad",
             "voluntary tracking damping"),
      joints(su + "feedforward_gain_nm_per_rad_s", W, Range::non_negative(1e4), "N m/(rad s)",
             "learned feedforward (integral of the error)"),
      joints(su + "max_voluntary_torque_nm", W, Range::positive(1000.0), "N m",
             "maximum voluntary torque (effort normalization)"),
  };
  we_keys.insert(we_keys.end(), we_rest.begin(), we_rest.end());
  k.insert(k.end(), we_keys.begin(), we_keys.end());

  // Fortineau 2020: the youBot's velocity drives, its F/T sensor and motion capture, the
  // admittance controller, the ball-bouncing session and the rhythmic person.
  const std::string V = "velocity_drive", vl = "actuation.velocity_loop.";
  const std::string F = "force_torque_sensor", ft = "sensing.force_torque.",
                    pft = "plant.force_torque.";
  const std::string M = "motion_capture", mc = "sensing.mocap.";
  const std::string A = "admittance", ad = "controller.admittance.";
  const std::string B = "bounce", bo = "exercise.bounce.";
  const std::string R = "rhythmic_subject", rs = "subject.rhythmic.";
  std::vector<KeySpec> fo = {
      joints(vl + "kp_a_s_per_rad", V, Range::positive(1e4), "A s/rad",
             "the drive's velocity PI: current per joint velocity error"),
      joints(vl + "ki_a_per_rad", V, Range::non_negative(1e6), "A/rad",
             "the drive's velocity PI: current per integrated velocity error"),
      number(vl + "velocity_filter_hz", V, kFreq, "Hz",
             "low-pass of the drive's own velocity estimate (motor-encoder difference)"),
      joints(vl + "current_limit_a", V, Range::positive(1e3), "A",
             "the drive's configured current limit on its velocity loop (firmware), at or below "
             "the motor's peak current"),
      number(ft + "noise_std_n", F, Range::non_negative(100.0), "N", "force noise, 1 sigma"),
      number(ft + "noise_std_nm", F, Range::non_negative(10.0), "N m", "torque noise, 1 sigma"),
      number(ft + "resolution_n", F, Range::non_negative(10.0), "N", "force quantization step"),
      number(ft + "resolution_nm", F, Range::non_negative(1.0), "N m", "torque quantization step"),
      number(ft + "full_scale_n", F, Range::positive(1e4), "N", "force range (saturates beyond)"),
      number(ft + "handle_mass_kg", F, Range::non_negative(10.0), "kg",
             "the handle beyond the sensor as stated (the controller removes its weight)"),
      number(pft + "handle_mass_kg", F, Range::non_negative(10.0), "kg",
             "the handle beyond the sensor as built (truth)"),
      number(pft + "bias_n", F, Range::non_negative(100.0), "N",
             "per-axis force bias of a unit, half-width of a uniform draw (truth)"),
      number(pft + "bias_nm", F, Range::non_negative(10.0), "N m",
             "per-axis torque bias of a unit, half-width (truth)"),
      number(mc + "rate_hz", M, Range::closed(1.0, 1e4), "Hz", "motion-capture frame rate"),
      number(mc + "noise_std_m", M, Range::non_negative(0.1), "m",
             "marker position noise, 1 sigma per axis"),
      optional(number("safety.max_interaction_force_n", "device", Range::positive(1e4), "N",
                      "supervisor trip level of the interaction force: the F/T sensor's force "
                      "magnitude, and a controller's estimate of the hand force (e.g. from motor "
                      "currents); the fault campaign's force bound")),
      number(ad + "kp_m_per_ns", A, Range::non_negative(1.0), "(m/s)/N",
             "Kp of the PI admittance C_z (Fortineau 2020 Fig. 3)"),
      number(ad + "ki_m_per_ns2", A, Range::non_negative(100.0), "(m/s)/(N s)",
             "Ki of the PI admittance C_z"),
      number(ad + "integral_leak_per_s", A, Range::non_negative(1e3), "1/s",
             "a of the integral term Ki / (s + a): the virtual mass 1/Ki gets a virtual damper "
             "a / Ki in parallel (0: the paper's PI)"),
      number(ad + "kx_per_s", A, Range::non_negative(1e3), "1/s", "Kx: holds x at x0"),
      number(ad + "posture_gain_per_s", A, Range::non_negative(1e3), "1/s",
             "K2: joint posture task projected into the z-task's null space (eq. 5-6)"),
      joints(ad + "posture_deg", A, kAngleDeg, "deg", "q0, the posture held (and the start)"),
      number(ad + "force_filter_hz", A, kFreq, "Hz", "Butterworth low-pass of the F/T force"),
      whole(ad + "force_filter_order", A, Range::closed(2, 8), "Butterworth order (even)"),
      number(ad + "debias_s", A, Range::closed(0.01, 10.0), "s",
             "F/T averaging at rest before anyone holds the handle"),
      number(ad + "max_speed_mps", A, Range::positive(5.0), "m/s",
             "the admittance's Cartesian velocity reference is kept within this"),
      number(bo + "target_height_m", B, Range::positive(10.0), "m", "h: the ball's target apex"),
      number(bo + "restitution", B, Range::closed(0.0, 1.0), "-", "alpha of eq. (2)"),
      number(bo + "ball_mass_kg", B, Range::positive(100.0), "kg", "m_b of eq. (2)"),
      number(bo + "paddle_mass_kg", B, Range::positive(1e4), "kg", "m_p of eq. (2)"),
      number(bo + "paddle_scale", B, Range::positive(100.0), "-",
             "game metres per metre of handle height"),
      number(bo + "grasp_s", B, Range::closed(0.0, 10.0), "s",
             "the person takes the handle this long after the debias"),
      number(bo + "perturbation.force_n", B, Range::non_negative(50.0), "N",
             "magnitude of the vertical force perturbations (random sign)"),
      number(bo + "perturbation.duration_s", B, Range::closed(0.001, 0.05), "s",
             "length of each perturbation (< 50 ms)"),
      number(bo + "perturbation.min_interval_s", B, Range::positive(60.0), "s",
             "shortest time between perturbations"),
      number(bo + "perturbation.max_interval_s", B, Range::positive(60.0), "s",
             "longest time between perturbations"),
      number(bo + "perturbation.after_impact_min_s", B, Range::closed(0.0, 2.0), "s",
             "phase band: a due perturbation comes at least this long after the next stroke's "
             "impact"),
      number(bo + "perturbation.after_impact_max_s", B, Range::closed(0.0, 2.0), "s",
             "phase band: ... and at most this long"),
      number(bo + "estimation.window_s", B, Range::closed(0.02, 2.0), "s",
             "t_estim, the least-squares window (eq. 7)"),
      number(bo + "estimation.delay_s", B, Range::closed(0.0, 0.2), "s",
             "delta t: the reconstructed interval starts this long before the onset"),
      number(bo + "estimation.filter_hz", B, kFreq, "Hz",
             "zero-phase Butterworth low-pass of force and motion capture"),
      number(bo + "estimation.detection_quantile", B, Range::closed(0.0, 1.0), "-",
             "a perturbed window is used if its deviation's RMS reaches this quantile of the "
             "unperturbed windows' (0: every window)"),
      number("subject.mass_kg", R, Range::non_negative(50.0), "kg",
             "the arm's endpoint mass I of the KBI model"),
      number(rs + "co_contraction_stiffness", R, Range::closed(1.0, 20.0), "-",
             "high co-contraction: stiffness x this"),
      number(rs + "co_contraction_damping", R, Range::closed(1.0, 20.0), "-",
             "high co-contraction: damping x this"),
      number(rs + "impedance_spread", R, Range::closed(0.0, 0.5), "-",
             "person-to-person spread of K, B, I by seed (half-width, relative)"),
      number(rs + "frequency_hz", R, Range::closed(0.2, 5.0), "Hz",
             "the intended rhythm before the first bounce"),
      number(rs + "amplitude_m", R, Range::closed(0.001, 0.2), "m",
             "the intended hand amplitude before the first bounce"),
      flag(rs + "internal_model", R,
           "the person plans the paddle through a model of the hand-to-handle response (false: "
           "the intent itself is timed and sized)"),
      number(rs + "model_error", R, Range::closed(0.0, 0.5), "-",
             "the internal model's error per person: each modelled K, B, I, Kp, Ki x (1 +- this)"),
      number("subject.wrist.hand_mass_kg", R, Range::non_negative(5.0), "kg",
             "the hand's mass, rigid on the handle, when the wrist is compliant (below "
             "subject.mass_kg)"),
      number("subject.wrist.stiffness_n_per_m", R, Range::non_negative(1e6), "N/m",
             "the wrist joining the hand to the rest of the arm's mass (0: I rigid on the handle)"),
      number("subject.wrist.damping_ns_per_m", R, Range::non_negative(1e4), "N s/m",
             "the wrist's damping"),
  };
  k.insert(k.end(), fo.begin(), fo.end());

  // Rehab-Exos: elastic joints with joint torque sensors, and the supply-voltage limit.
  const std::string E = "elastic_joint", el = "actuation.elastic.", pel = "plant.elastic.",
                    jt = "sensing.joint_torque.", pjt = "plant.joint_torque.";
  const std::string VL = "voltage_limit", vo = "actuation.voltage_limit.";
  std::vector<KeySpec> re = {
      joints(el + "stiffness_nm_per_rad", E, Range::positive(1e7), "N m/rad",
             "k_t, the transmission's stiffness at the link, as characterized (Rehab-Exos eq. 7)"),
      joints(el + "damping_nms_per_rad", E, Range::non_negative(1e4), "N m s/rad",
             "c_t, the transmission's damping, as characterized"),
      joints(pel + "stiffness_nm_per_rad", E, Range::positive(1e7), "N m/rad",
             "the unit's transmission stiffness (truth)"),
      joints(pel + "damping_nms_per_rad", E, Range::non_negative(1e4), "N m s/rad",
             "the unit's transmission damping (truth)"),
      number(pel + "stiffness_spread", E, Range::closed(0.0, 0.5), "-",
             "unit-to-unit stiffness error, half-width of a uniform draw (relative)"),
      number(pel + "damping_spread", E, Range::closed(0.0, 0.9), "-",
             "unit-to-unit damping error, half-width (relative)"),
      joints(jt + "full_scale_nm", E, Range::positive(1e4), "N m",
             "the torque sensor's ADC range +-this"),
      whole(jt + "adc_bits", E, Range::closed(8, 24), "ADC resolution: 2 full_scale / 2^bits"),
      joints(jt + "noise_std_nm", E, Range::non_negative(100.0), "N m",
             "torque reading noise, 1 sigma"),
      joints(pjt + "bias_nm", E, Range::non_negative(100.0), "N m",
             "per-joint offset of a unit, half-width of a uniform draw (truth)"),
      joints(pjt + "crosstalk_sensitivity", E, Range::closed(0.0, 1.0), "-",
             "reading per N m of non-axial moment on the sensor (Rehab-Exos eq. 5), along a "
             "sensor-fixed direction drawn per unit (truth)"),
      joints(pjt + "mounting_error_nm", E, Range::non_negative(100.0), "N m",
             "amplitude of a reading error periodic in the joint angle (a misaligned mounting), "
             "phase drawn per unit (truth)"),
      joints(vo + "supply_v", VL, Range::positive(1e4), "V", "V_max of eq. (14)"),
      joints(vo + "resistance_ohm", VL, Range::positive(1e3), "ohm", "winding resistance R"),
      joints(vo + "back_emf_v_s_per_rad", VL, Range::non_negative(100.0), "V s/rad",
             "k_v, the back-EMF constant at the motor shaft"),
  };
  k.insert(k.end(), re.begin(), re.end());

  const std::string NF = "natural_frequencies", nf = "exercise.natural_frequencies.";
  const std::string TS = "torque_sensor_design", ts = "design.torque_sensor.";
  std::vector<KeySpec> rx = {
      joints(nf + "pose_deg", NF, kAngleDeg, "deg",
             "the pose of the test (the transparency circle's centre)"),
      number(nf + "chirp_start_hz", NF, Range::positive(1e3), "Hz", "the chirp's first frequency"),
      number(nf + "chirp_end_hz", NF, Range::positive(1e3), "Hz", "the chirp's last frequency"),
      number(nf + "duration_s", NF, kDuration, "s", "the chirp's length (logarithmic sweep)"),
      number(nf + "amplitude_nm", NF, Range::positive(1e3), "N m", "the chirp's motor torque"),
      number(nf + "brake_kp_nm_per_rad", NF, Range::positive(1e6), "N m/rad",
             "motor-side PD stiffness holding the joints not under test"),
      number(nf + "hold_bandwidth_hz", NF, Range::positive(100.0), "Hz",
             "the weak PD holding the joint under test (well below its mode)"),
      number(ts + "youngs_modulus_pa", TS, Range::positive(1e13), "Pa", "E of the sensor's steel"),
      number(ts + "outer_radius_m", TS, Range::positive(1.0), "m", "R (Table I)"),
      number(ts + "inner_radius_m", TS, Range::positive(1.0), "m", "r, the inner ring (Table I)"),
      number(ts + "beam_length_m", TS, Range::positive(1.0), "m",
             "L, the spoke's length (Table I)"),
      number(ts + "beam_side_m", TS, Range::positive(1.0), "m",
             "a, the side of the spoke's square section (Table I)"),
  };
  k.insert(k.end(), rx.begin(), rx.end());

  const std::string JT = "joint_torque_control", jc2 = "controller.jtfc.";
  std::vector<KeySpec> jtk = {
      number(jc2 + "bandwidth_ratio", JT, Range::closed(1.0, 10.0), "-",
             "w_c / sqrt(k_t / I_i): the minimum-ITAE error dynamics' bandwidth over the joint's "
             "natural frequency (control/joint_torque.hpp)"),
      joints(jc2 + "reference_pose_deg", JT, kAngleDeg, "deg",
             "where the constant link inertias M_bar = diag M(q) are taken"),
      joints(jc2 + "hold_kp_nm_per_rad", JT, Range::non_negative(1e6), "N m/rad",
             "joints held in position by a motor-side PD instead (> 0; J3 on the Rehab-Exos)"),
      joints(jc2 + "hold_kd_nms_per_rad", JT, Range::non_negative(1e5), "N m s/rad",
             "the position hold's damping"),
      number(jc2 + "alpha", JT, Range::closed(0.0, 1.0), "-",
             "dynamics compensation scale alpha of eq. (18)"),
      number(jc2 + "kalman.link_torque_psd", JT, Range::positive(1e9), "(N m)^2/s",
             "V_l: spectral density of the link torque's random walk (eq. 19)"),
      number(jc2 + "kalman.disturbance_psd", JT, Range::positive(1e9), "(N m)^2/s",
             "V_d: spectral density of the motor disturbance's random walk"),
      joints(jc2 + "kalman.torque_variance", JT, Range::positive(1e4), "(N m)^2",
             "W_tau: the torque reading's noise variance"),
      joints(jc2 + "kalman.encoder_variance", JT, Range::positive(1.0), "rad^2",
             "W_theta: the motor encoder's noise variance (quantization q^2 / 12)"),
      number(jc2 + "acceleration.jerk_psd", JT, Range::positive(1e12), "rad^2/s^5",
             "the acceleration observer's process noise (eq. 15)"),
      number(jc2 + "acceleration.model_variance", JT, Range::positive(1e8), "(rad/s^2)^2",
             "variance of eq. (13)'s model acceleration as a measurement"),
  };
  k.insert(k.end(), jtk.begin(), jtk.end());

  const std::string WL = "wall", wa = "exercise.wall.";
  std::vector<KeySpec> wk = {
      axes(wa + "point_m", WL, kPosition, "m", "a point of the virtual wall's plane"),
      axes(wa + "normal", WL, Range::closed(-1.0, 1.0), "-",
           "the plane's normal, pointing into the wall (normalized at load)"),
      number(wa + "alpha", WL, Range::closed(0.0, 1.0), "-",
             "JTFC1's dynamics compensation during the rendering (eq. 18; the paper: none)"),
      number(wa + "hand_stiffness_n_per_m", WL, Range::positive(1e5), "N/m",
             "the experimenter's hand stiffness"),
      number(wa + "hand_damping_ns_per_m", WL, Range::non_negative(1e4), "N s/m",
             "the experimenter's hand damping"),
      number(wa + "hand_mass_kg", WL, Range::non_negative(10.0), "kg",
             "the hand's mass on the handle"),
      number(wa + "hand_spread", WL, Range::closed(0.0, 0.5), "-",
             "experimenter-to-experimenter spread of stiffness and damping by seed (half-width)"),
      bounded(wa + "slide_force_n", WL, 2, 2, Range::positive(500.0), "N",
              "T1, T2: the normal force the experimenter aims at while sliding"),
      number(wa + "slide_amplitude_m", WL, Range::positive(0.5), "m", "T1, T2: slide amplitude"),
      number(wa + "slide_frequency_hz", WL, Range::closed(0.05, 5.0), "Hz", "T1, T2: slide rate"),
      bounded(wa + "strike_force_n", WL, 2, 2, Range::positive(500.0), "N",
              "T3, T4: the peak force the experimenter aims at when striking"),
      bounded(wa + "strike_rise_s", WL, 2, 2, Range::closed(0.02, 5.0), "s",
              "T3, T4: the press-in time of a strike (sets the force's slope)"),
      number(wa + "strike_start_m", WL, Range::closed(0.0, 0.1), "m",
             "T3, T4: how far outside the wall the intended path starts each strike (0: the "
             "hand rests on the surface and pushes; larger: it arrives with speed)"),
  };
  k.insert(k.end(), wk.begin(), wk.end());

  const std::string CT = "crosstalk_identification", ct = "identification.crosstalk.";
  std::vector<KeySpec> ck = {
      whole(ct + "poses", CT, Range::closed(30, 5000), "static poses visited (sec. II-B: 414)"),
      joints(ct + "min_deg", CT, kAngleDeg, "deg", "the poses' box, lower corner"),
      joints(ct + "max_deg", CT, kAngleDeg, "deg", "the poses' box, upper corner"),
      number(ct + "move_s", CT, Range::positive(10.0), "s", "move from pose to pose"),
      number(ct + "hold_s", CT, Range::positive(10.0), "s", "hold at each pose"),
      number(ct + "speed_rad_s", CT, Range::positive(10.0), "rad/s",
             "peak joint speed of a move (longer moves take longer)"),
      number(ct + "average_s", CT, Range::positive(10.0), "s",
             "the readings are averaged over the hold's last this long"),
      number(ct + "hold_kp_nm_per_rad", CT, Range::positive(1e6), "N m/rad",
             "the position hold's motor-side stiffness"),
  };
  k.insert(k.end(), ck.begin(), ck.end());

  const std::string TR = "transparency", tp = "exercise.transparency.";
  std::vector<KeySpec> tk = {
      axes(tp + "centre_m", TR, kPosition, "m", "the circle's centre (coronal plane x = const)"),
      number(tp + "diameter_m", TR, Range::positive(1.0), "m", "the circle's diameter"),
      number(tp + "slow_deg_s", TR, Range::positive(720.0), "deg/s", "the target's slow speed"),
      number(tp + "fast_deg_s", TR, Range::positive(720.0), "deg/s", "the target's fast speed"),
      number(tp + "ramp_s", TR, Range::positive(10.0), "s",
             "the target's speed ramps up this long"),
      joints(tp + "joint_stiffness_nm_per_rad", TR, Range::non_negative(1e4), "N m/rad",
             "the strapped person's joint stiffness around the intended posture"),
      joints(tp + "joint_damping_nms_per_rad", TR, Range::non_negative(1e3), "N m s/rad",
             "the person's joint damping"),
      number(tp + "hand_stiffness_n_per_m", TR, Range::positive(1e5), "N/m",
             "single contact: the hand's stiffness"),
      number(tp + "hand_damping_ns_per_m", TR, Range::non_negative(1e4), "N s/m",
             "single contact: the hand's damping"),
      number(tp + "centre_spread_m", TR, Range::closed(0.0, 0.2), "m",
             "person-to-person shift of the circle (up and forward, half-width)"),
      number(tp + "impedance_spread", TR, Range::closed(0.0, 0.9), "-",
             "person-to-person spread of the impedance (half-width, relative)"),
  };
  k.insert(k.end(), tk.begin(), tk.end());

  const std::string ST = "sine_test", st2 = "exercise.sine_test.";
  std::vector<KeySpec> sk = {
      number(st2 + "range_rad", ST, Range::positive(1.0), "rad",
             "peak-to-peak range of each joint's sine (sec. V-A1: 0.2 rad)"),
      number(st2 + "frequency_hz", ST, Range::closed(0.05, 5.0), "Hz", "the sines' frequency"),
      whole(st2 + "cycles", ST, Range::closed(1, 200), "periods scored"),
      number(st2 + "settle_s", ST, Range::non_negative(60.0), "s", "the sines ramp in this long"),
  };
  k.insert(k.end(), sk.begin(), sk.end());
  return k;
}

std::vector<std::string> feature_docs() {
  return {
      "device: Keys every device file has: kinematics, actuation (datasheet), sensing, the "
      "simulated plant's truth (`plant.*`, read only by the simulator), the controller's own "
      "model (`model.*`) and the safety supervisor's limits.",
      "velocity_estimate: The encoder velocity filter every controller uses.",
      "impedance: Task-space impedance control of an end-effector robot (Zollo 2011 eq. 18-20): "
      "`clock`, `backdrive`, `constrained`.",
      "clock: The clock exercise (Zollo 2011 sec. 6.2): `clock`, `ellipses` (its points).",
      "console: The stiffness and damping ranges the therapist console offers (`rehab serve`, "
      "docs/CONSOLE.md).",
      "endpoint_subject: A simulated person holding the handle of an end-effector robot.",
      "zollo_calibration: The power-on calibration of Zollo 2011 sec. 4 and 6.1: `identify`.",
      "joint_control: Joint-space PID, DOB and virtual spring of an exoskeleton (Ugurlu 2015).",
      "ramp_identification: Ramp friction identification of Ugurlu 2015 sec. III-D.",
      "passive: Patient-passive sine task (Ugurlu 2015 sec. IV-C).",
      "active: Patient-active task against a virtual spring (Ugurlu 2015 sec. IV-B1).",
      "assist: Power assistance with a dumbbell, and the load weighing (Ugurlu 2015 sec. IV-B3).",
      "wearer: A simulated person wearing an exoskeleton arm (Winter's segments).",
      "velocity_drive: Drives with an inner joint velocity loop (actuation.command: velocity).",
      "force_torque_sensor: A wrist force/torque sensor with a handle beyond it.",
      "motion_capture: A motion-capture stream of the handle (offline analysis only).",
      "admittance: Cartesian admittance control of the ball-bouncing arm (Fortineau 2020 "
      "sec. III-B): `bounce`, `stability-map`.",
      "bounce: The ball-bouncing session with perturbations and the impedance estimation "
      "(Fortineau 2020 sec. II-A, III-C, V-B): `bounce`.",
      "rhythmic_subject: A person bouncing the ball through the handle (endpoint K, B, I around "
      "a rhythmic intent).",
      "elastic_joint: Two-mass elastic joints with joint torque sensors (Rehab-Exos eq. 7): the "
      "motor's state apart from the link's, motor-side encoders, torque sensors with ADC "
      "quantization, noise, offset and crosstalk.",
      "voltage_limit: The motor torque bounded by the supply voltage and the back-EMF "
      "(Rehab-Exos eq. 14).",
      "natural_frequencies: The joints' natural frequencies on a chirp test rig (Rehab-Exos "
      "Table V, Fig. 6): `natural-frequencies`.",
      "torque_sensor_design: The joint torque sensor's spoke geometry (Rehab-Exos Table I, "
      "eq. 1-2).",
      "joint_torque_control: The joint torque controllers JTFC1-3 with their Kalman filters and "
      "dynamics compensation (Rehab-Exos sec. III-B, IV).",
      "wall: Haptic rendering of a virtual wall, trials T1-T4 (Rehab-Exos sec. V-B): `wall`.",
      "crosstalk_identification: The torque sensors' crosstalk calibration over static poses "
      "(Rehab-Exos sec. II-B): `identify crosstalk`.",
      "transparency: Zero-torque following of a circle by simulated people (Rehab-Exos sec. "
      "V-A2): `transparency`.",
      "sine_test: The dynamics-compensation test, joint sines with and without alpha (Rehab-Exos "
      "sec. V-A1, Fig. 10): `sine-test`.",
  };
}

void add(std::vector<core::Problem>& problems, const core::ParamTree& p, const std::string& key,
         const std::string& reason) {
  problems.push_back({p.origin(key), key, reason});
}

bool has_all(const core::ParamTree& p, std::initializer_list<const char*> keys) {
  for (const char* k : keys)
    if (!p.has(k)) return false;
  return true;
}

}  // namespace

const core::Schema& device_schema() {
  static const core::Schema schema(build_keys(), feature_docs());
  return schema;
}

void check_cross_key_rules(const Device& dev, std::vector<core::Problem>& problems) {
  const auto& p = dev.params;
  const auto& c = dev.config;
  const int n = c.dofs;
  const double T = c.control_period_s;
  const double nyquist = 0.5 / T;

  const double steps = T / c.physics_timestep_s;
  if (std::abs(steps - std::round(steps)) > 1e-9 * steps || steps < 1.0 - 1e-9) {
    // Name the key the user changed (an option), else the control period.
    const bool step_set = p.origin("sensing.physics_timestep_s").rfind("--", 0) == 0;
    add(problems, p, step_set ? "sensing.physics_timestep_s" : "sensing.control_period_s",
        "the control period (" + std::to_string(T) +
            " s) must be a whole multiple of the physics "
            "step (" +
            std::to_string(c.physics_timestep_s) + " s)");
  } else if (std::round(steps) > kMaxPhysicsStepsPerTick)
    add(problems, p, "sensing.physics_timestep_s",
        "gives " + std::to_string(static_cast<long>(std::round(steps))) +
            " physics steps per control tick; at most " + std::to_string(kMaxPhysicsStepsPerTick) +
            " are allowed");

  const double lat = c.latency_s / c.physics_timestep_s;
  if (std::abs(lat - std::round(lat)) > 1e-6)
    add(problems, p, "sensing.latency_s",
        "must be a whole number of physics steps (" + std::to_string(c.physics_timestep_s) + " s)");

  // Limits within the hardware: a supervisor limit above what the drive can produce never trips.
  const VecJ peak = c.peak_joint_effort();
  const VecJ trip = c.effort_trip_level();
  for (int j = 0; j < n; ++j) {
    if (!(c.rated_torque[j] <= c.peak_torque[j]))
      add(problems, p, "actuation.rated_torque_nm",
          "joint " + std::to_string(j) + ": rated torque above the peak torque");
    const bool prismatic = c.joint_types[j] == JointType::kPrismatic;
    if (!(trip[j] <= peak[j] * (1.0 + 1e-9)))
      add(problems, p, prismatic ? "safety.max_force_n" : "safety.max_torque_nm",
          "above joint " + std::to_string(j) + "'s peak effort " + std::to_string(peak[j]) +
              " (peak torque x transmission): the supervisor would never trip");
  }

  // Cogging must be resolved by the physics step: at the fastest joint speed the supervisor
  // allows, at least four physics steps per ripple period (else it aliases into a bias).
  // (Runs before the loader moves the plant block out of dev.params.)
  if (has_all(p, {"plant.cogging.periods_per_rev", "plant.cogging.amplitude_nm"})) {
    const auto periods = p.numbers("plant.cogging.periods_per_rev");
    const auto amp = p.numbers("plant.cogging.amplitude_nm");
    for (int j = 0; j < n && j < static_cast<int>(periods.size()); ++j) {
      if (amp[j] == 0.0 || periods[j] == 0.0) continue;
      const double hz =
          periods[j] * c.transmission_ratio[j] * c.safety.max_joint_velocity[j] / (2.0 * kPi);
      const double resolvable = 0.25 / c.physics_timestep_s;
      if (!(hz <= resolvable))
        problems.push_back(
            {p.origin("plant.cogging.periods_per_rev"), "plant.cogging.periods_per_rev",
             "joint " + std::to_string(j) + ": the cogging ripple reaches " + std::to_string(hz) +
                 " Hz at safety.max_joint_velocity; the physics step resolves " + "at most " +
                 std::to_string(resolvable) +
                 " Hz (4 steps per period): set its amplitude to 0 or shorten the step"});
    }
  }

  if (c.elastic.present) {
    if (c.command != CommandInterface::kJointTorque)
      add(problems, p, "actuation.command",
          "elastic joints need a torque interface (the drive's current loop as a torque "
          "source): 'torque'");
    if (c.encoder_location != EncoderLocation::kMotor)
      add(problems, p, "sensing.encoder_location",
          "elastic joints have their encoders on the motor: 'motor'");
    for (int j = 0; j < n; ++j)
      if (!(c.reflected_inertia[j] > 0.0))
        add(problems, p, "actuation.rotor_inertia_kgm2",
            "joint " + std::to_string(j) + ": an elastic joint's motor needs an inertia > 0");
    // The two-mass mode must be resolved by the physics step (explicit coupling to MuJoCo):
    // at least 20 steps per period of the stiffest joint with the motor alone.
    for (int j = 0; j < n; ++j) {
      const double w = std::sqrt(c.elastic.stiffness[j] / std::max(c.reflected_inertia[j], 1e-12));
      if (!(w * c.physics_timestep_s <= 2.0 * kPi / 20.0))
        add(problems, p, "sensing.physics_timestep_s",
            "joint " + std::to_string(j) + ": the elastic mode (" + std::to_string(w / (2 * kPi)) +
                " Hz, motor against the spring) needs a step of at most 1/20 of its period");
    }
  }
  if (c.joint_torque.present && !c.elastic.present)
    add(problems, p, "sensing.joint_torque.full_scale_nm",
        "joint torque sensors are simulated for elastic joints only (actuation.elastic)");

  if (c.command == CommandInterface::kJointVelocity &&
      !p.has("actuation.velocity_loop.kp_a_s_per_rad"))
    add(problems, p, "actuation.command",
        "'velocity' needs the drive's velocity loop (actuation.velocity_loop.*)");
  if (p.has("actuation.velocity_loop.velocity_filter_hz") &&
      !(p.number("actuation.velocity_loop.velocity_filter_hz") < 0.5 / c.physics_timestep_s))
    add(problems, p, "actuation.velocity_loop.velocity_filter_hz",
        "must be below the physics rate's Nyquist frequency");
  for (const char* key : {"console.kp_range_n_per_m", "console.kd_range_ns_per_m"})
    if (p.has(key)) {
      const auto r = p.numbers(key, 2);
      if (!(r[0] <= r[1])) add(problems, p, key, "min must not exceed max");
    }
  if (p.has("controller.admittance.force_filter_order") &&
      static_cast<int>(p.number("controller.admittance.force_filter_order")) % 2 != 0)
    add(problems, p, "controller.admittance.force_filter_order", "must be even (2, 4, 6 or 8)");
  if (p.has("controller.admittance.force_filter_hz") &&
      !(p.number("controller.admittance.force_filter_hz") < nyquist))
    add(problems, p, "controller.admittance.force_filter_hz",
        "must be below the control rate's Nyquist frequency " + std::to_string(nyquist) + " Hz");
  // Pairs of bounds whose upper one must not be below the lower one.
  for (const auto& [lo, hi] : {std::pair{"exercise.bounce.perturbation.min_interval_s",
                                         "exercise.bounce.perturbation.max_interval_s"},
                               std::pair{"exercise.bounce.perturbation.after_impact_min_s",
                                         "exercise.bounce.perturbation.after_impact_max_s"}})
    if (has_all(p, {lo, hi}) && !(p.number(hi) >= p.number(lo)))
      add(problems, p, hi, std::string("must be at least ") + lo);
  if (p.has("controller.admittance.kp_m_per_ns") && c.task_axes.size() != 2)
    add(problems, p, "kinematics.task_axes",
        "the admittance controller needs a vertical plane: two task axes, x and z");
  if (p.has("controller.velocity_filter_hz") &&
      !(p.number("controller.velocity_filter_hz") < nyquist))
    add(problems, p, "controller.velocity_filter_hz",
        "must be below the control rate's Nyquist frequency " + std::to_string(nyquist) + " Hz");
  for (const char* key : {"controller.accel_filter_hz", "controller.dob_cutoff_hz",
                          "controller.dob_noise_filter_hz", "controller.pid.dob_cutoff_hz"})
    if (p.has(key) && !(p.number(key) < nyquist))
      add(problems, p, key,
          "must be below the control rate's Nyquist frequency " + std::to_string(nyquist) + " Hz");

  if (has_all(p, {"calibration.viscous_friction.speed_min_mps",
                  "calibration.viscous_friction.speed_max_mps"}) &&
      !(p.number("calibration.viscous_friction.speed_max_mps") >
        p.number("calibration.viscous_friction.speed_min_mps")))
    add(problems, p, "calibration.viscous_friction.speed_max_mps",
        "must exceed calibration.viscous_friction.speed_min_mps");
  if (p.has("calibration.force_current.masses_kg") &&
      p.numbers("calibration.force_current.masses_kg")[0] != 0.0)
    add(problems, p, "calibration.force_current.masses_kg",
        "the first entry must be 0 (free motion)");
  if (has_all(p, {"identification.min_travel_rad", "identification.max_travel_rad"}) &&
      !(p.number("identification.max_travel_rad") >= p.number("identification.min_travel_rad")))
    add(problems, p, "identification.max_travel_rad",
        "must be at least identification.min_travel_rad");

  // Episode sizes: simulated time and ticks of the longest episode each block describes.
  auto episode = [&](const std::string& key, double seconds) {
    const double ticks = seconds / T;
    if (!(seconds <= kMaxEpisodeSeconds && ticks <= static_cast<double>(kMaxEpisodeTicks) &&
          ticks * std::round(steps) <= static_cast<double>(kMaxPhysicsStepsPerEpisode)))
      add(problems, p, key,
          "makes an episode of " + std::to_string(seconds) + " s (" +
              std::to_string(static_cast<long long>(ticks)) + " ticks); the limits are " +
              std::to_string(static_cast<long>(kMaxEpisodeSeconds)) + " s, " +
              std::to_string(kMaxEpisodeTicks) + " ticks and " +
              std::to_string(kMaxPhysicsStepsPerEpisode) + " physics steps");
  };
  if (has_all(p, {"exercise.clock.move_time_s", "exercise.clock.hold_time_s"}))
    episode("exercise.clock.move_time_s", 18.0 * (p.number("exercise.clock.move_time_s") +
                                                  p.number("exercise.clock.hold_time_s")));
  if (p.has("exercise.natural_frequencies.duration_s"))
    episode("exercise.natural_frequencies.duration_s",
            p.number("exercise.natural_frequencies.duration_s"));
  if (has_all(p, {"identification.crosstalk.poses", "identification.crosstalk.move_s",
                  "identification.crosstalk.hold_s"}))
    episode("identification.crosstalk.poses", p.number("identification.crosstalk.poses") *
                                                  (p.number("identification.crosstalk.move_s") +
                                                   p.number("identification.crosstalk.hold_s")));
  if (p.has("exercise.passive.duration_s"))
    episode("exercise.passive.duration_s", p.number("exercise.passive.duration_s"));
  if (has_all(p, {"exercise.active.period_s", "exercise.active.cycles"}))
    episode("exercise.active.cycles",
            p.number("exercise.active.period_s") * p.number("exercise.active.cycles"));
  if (has_all(p, {"exercise.assist.move_time_s", "exercise.assist.hold_time_s",
                  "exercise.assist.cycles"}))
    episode("exercise.assist.cycles", 2.0 * p.number("exercise.assist.cycles") *
                                          (p.number("exercise.assist.move_time_s") +
                                           p.number("exercise.assist.hold_time_s")));
  if (has_all(p, {"calibration.force_current.moves", "calibration.force_current.move_time_s",
                  "calibration.force_current.pause_s"}))
    episode("calibration.force_current.moves",
            p.number("calibration.force_current.moves") *
                (p.number("calibration.force_current.move_time_s") +
                 p.number("calibration.force_current.pause_s")));
}

bool has_feature(const Device& dev, const std::string& feature) {
  if (feature == "device") return true;
  for (const auto& f : device_schema().features_present(dev.params))
    if (f == feature) return true;
  return false;
}

void require_features(const Device& dev, const std::vector<std::string>& features,
                      const std::string& subcommand) {
  std::vector<std::string> missing;
  for (const auto& f : features)
    if (!has_feature(dev, f)) missing.push_back(f);
  if (missing.empty()) return;
  std::string blocks, supported;
  for (const auto& f : missing) blocks += (blocks.empty() ? "" : ", ") + f;
  for (const auto& name : builtin_device_names()) {
    try {
      const auto other = load_device(name);
      bool all = true;
      for (const auto& f : features) all = all && has_feature(other, f);
      if (all) supported += (supported.empty() ? "" : ", ") + name;
    } catch (const ConfigError&) {
    }
  }
  throw ConfigError(
      "--device", "",
      "device '" + dev.config.name + "' does not support `rehab " + subcommand +
          "`: its device.yaml has no " + blocks + " block (see docs/CONFIG.md)" +
          (supported.empty() ? std::string() : "; built-in devices that do: " + supported));
}

std::string config_reference_markdown() {
  return device_schema().markdown(
      "device.yaml reference",
      "Generated from the schema in src/model/device_schema.cpp by `rehab check "
      "--config-reference`; a test checks that this file is current. Every key is declared "
      "once, with its type, unit, allowed range and length. Unknown and duplicate keys, YAML "
      "anchors and aliases, non-finite numbers and fractional counts are refused at load, and "
      "`rehab check --device D` lists every problem of a device folder.\n\n"
      "Lists marked *per joint* have one entry per MJCF joint (actuator order), *per task "
      "axis* one per letter of `kinematics.task_axes`. Blocks other than `device` are optional, "
      "but a block that is present must be complete; each subcommand names the blocks it "
      "needs.\n\n"
      "Limits that bound the size of a run (checked before anything is allocated): at most " +
          std::to_string(kMaxPhysicsStepsPerTick) +
          " physics steps per control tick; an "
          "episode of at most " +
          std::to_string(static_cast<long>(kMaxEpisodeSeconds)) + " s of simulated time, " +
          std::to_string(kMaxEpisodeTicks) +
          " control ticks (log "
          "rows) and " +
          std::to_string(kMaxPhysicsStepsPerEpisode) +
          " physics steps; "
          "device.yaml at most 1 MiB, model.xml at most 4 MiB.");
}

}  // namespace rehab::model
