// Joint-space control of a torque-controlled exoskeleton with encoders only (TTI-Exo, Ugurlu
// 2015 sec. III-IV). Pieces, all fed by quantized encoder positions, the controller's model
// (RobotModel with model.mass_scale), the datasheet J_m and the ramp-identified friction:
//  - DynamicsCompensation (Fig. 3): T_m + T_cc + T_gr = M_l(q) q''^ + C(q, q'^) q'^ + G(q), with
//    M_l = M - J_m the link-side inertia (so that eq. (3) reduces to J_m q'' = T_inp + T_ext,
//    eq. (5)), G corrected by the identified gravity error, plus optional strapped segments (the
//    wearer's arm from a population table) and a tip load at the end-effector.
//  - Friction compensation T_fr, eq. (9)-(12).
//  - JointController: T_cmd = T_inp + T_comp + T_fr - [T^_d] with T_inp one of
//      PID (patient-passive, Fig. 8), virtual spring-damper -K (q - q0) - B q' (patient-active,
//      eq. 13, Fig. 7), or none (power assistance); the DOB (eq. 6-8) always runs, and is fed back
//      only in position control (sec. III-C).
//  - RampFrictionController: the identification ramp of sec. III-D (a controller producing it).
// Velocity is the runner's 32 Hz low-passed encoder difference, acceleration its approximate
// derivative through 4.8 Hz (sec. III-B). update() is real-time safe once reset().
#pragma once

#include <vector>

#include "rehab/control/controller.hpp"
#include "rehab/core/params.hpp"
#include "rehab/estimation/disturbance_observer.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/identification/ramp_friction.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/model/two_link_arm.hpp"

namespace rehab::control {

/// Approximate differentiation a = s / (s / w + 1) v: the same filtered backward difference that
/// estimates velocity from positions, applied to the velocity estimate.
using ApproximateDifferentiator = estimation::FilteredDifferentiator;

/// Feed-forward torques that cancel the rigid-body dynamics (Ugurlu Fig. 3).
class DynamicsCompensation {
 public:
  /// `model` must outlive this object; jm: reflected rotor inertia per joint (datasheet).
  DynamicsCompensation(model::RobotModel& model, const VecJ& jm);
  /// True gravity = (1 + kappa_j) x the model's, per joint (identified on the ramp).
  void set_gravity_error(const VecJ& kappa) { kappa_ = kappa; }
  /// Additional strapped segments (e.g. the wearer's arm from a population table); nullptr: none.
  /// gravity_only: only their weight is compensated (the exoskeleton carries the arm; its
  /// inertia stays the person's own).
  void set_segments(const model::TwoLinkArm* arm, bool gravity_only) {
    arm_ = arm;
    arm_gravity_only_ = gravity_only;
  }
  /// Point mass held at the end-effector [kg] (the tip weight, sec. IV-B3).
  void set_tip_load(double mass_kg) { tip_mass_ = mass_kg; }
  double tip_load() const { return tip_mass_; }

  /// Evaluates T_m, T_cc, T_gr at (q, qd, qdd). Real-time safe.
  void compute(const VecJ& q, const VecJ& qd, const VecJ& qdd);
  const VecJ& inertia() const { return tm_; }    ///< T_m = M_l q'' [N m]
  const VecJ& coriolis() const { return tcc_; }  ///< T_cc = C q' [N m]
  const VecJ& gravity() const { return tgr_; }   ///< T_gr = G [N m]
  const VecJ& jm() const { return jm_; }
  model::RobotModel& model() { return model_; }

 private:
  model::RobotModel& model_;
  VecJ jm_, kappa_, tm_, tcc_, tgr_, a_, b_, c_;
  VecT acc_, g_task_;
  const model::TwoLinkArm* arm_ = nullptr;
  bool arm_gravity_only_ = true;
  double tip_mass_ = 0.0;
};

struct JointControlOptions {
  enum class Input { kNone, kPid, kSpring };
  Input input = Input::kPid;
  bool inertia = true, coriolis = true, gravity = true, friction = true;
  bool dob_feedback = false;
  /// Friction compensation on the reference velocity (position tasks, where the reference is
  /// known and has a sign at reversals) instead of the velocity estimate.
  bool friction_on_reference = false;
  VecJ kp, ki, kd;          ///< PID [N m/rad], [N m/(rad s)], [N m s/rad]
  VecJ spring_k, spring_b;  ///< virtual spring-damper [N m/rad], [N m s/rad]
  double accel_filter_hz = 4.8;
  double dob_cutoff_hz = 20.0;           ///< DOB filter as an estimator [Hz]
  double dob_feedback_cutoff_hz = 80.0;  ///< DOB filter when fed back (position control) [Hz]
  double dob_noise_filter_hz = 0.0;      ///< second pole of the estimator (not fed back) [Hz]
  double friction_deadband = 0.01;       ///< [rad/s]
  /// Reads controller.{accel_filter_hz, dob_cutoff_hz, friction_deadband_rad_s, pid.*}
  /// (pid.dob_cutoff_hz: the DOB filter used when the DOB is fed back), dob_noise_filter_hz.
  static JointControlOptions from_params(const core::ParamTree& p, int n);
};

class JointController final : public Controller {
 public:
  JointController(model::RobotModel& model, const VecJ& jm,
                  const identification::IdentifiedFriction& friction,
                  const JointControlOptions& options);
  void reset() override;
  const Command& update(const RobotState& s, const Reference& r) override;
  const VecJ& effort() const override { return tau_; }

  DynamicsCompensation& compensation() { return comp_; }
  const JointControlOptions& options() const { return o_; }
  /// The drives' calibrated torque gains (ActuatorMap::set_torque_gain); datasheet until set.
  void set_torque_gain(const VecJ& gain) { map_.set_torque_gain(gain); }
  /// Spring rest position (the first measured position after reset, sec. IV-B1).
  const VecJ& spring_rest() const { return q0_; }

  /// Per-tick record (reserved at reset; recording stops at capacity, never allocates).
  struct Sample {
    double t = 0;
    VecJ dob;    ///< T^_d [N m]
    VecJ input;  ///< T_inp [N m]
    VecJ model;  ///< T_comp + T_fr [N m]
    VecJ cmd;    ///< T_cmd [N m]
    VecJ qdd;    ///< acceleration estimate [rad/s^2]
  };
  void reserve(size_t ticks) { capacity_ = ticks; }
  const std::vector<Sample>& records() const { return rec_; }

 private:
  DynamicsCompensation comp_;
  identification::IdentifiedFriction fr_;
  JointControlOptions o_;
  ActuatorMap map_;
  estimation::DisturbanceObserver dob_;
  ApproximateDifferentiator acc_;
  Command cmd_;
  VecJ tau_, u_prev_, integ_, err_, applied_, q0_, tinp_, tfr_, u_;
  bool first_ = true;
  size_t capacity_ = 0;
  std::vector<Sample> rec_;
};

/// The constant-speed sweeps of the ramp identification for one joint.
struct RampSchedule {
  struct Sweep {
    double t0 = 0, t1 = 0;  ///< constant-speed window where samples are taken [s]
    double speed = 0;       ///< signed [rad/s]
  };
  int joint = 0;
  VecJ hold;  ///< sweep centre of `joint`, hold angle of the others [rad]
  std::vector<double> knots_t, knots_q, knots_v;  ///< piecewise-constant-acceleration profile
  std::vector<Sweep> sweeps;
  double duration = 0;
  /// Builds the schedule from identification.* of the device file.
  static RampSchedule from_params(const core::ParamTree& p, int joint, int n);
  /// Reference of the swept joint at t (position, velocity, acceleration).
  void reference(double t, double& q, double& qd, double& qdd) const;
};

/// Drives `schedule.joint` along the ramp, holds the others; PID + the model's dynamics.
class RampFrictionController final : public Controller {
 public:
  RampFrictionController(model::RobotModel& model, const VecJ& jm, const RampSchedule& schedule,
                         const VecJ& kp, const VecJ& ki, const VecJ& kd, double accel_filter_hz);
  void reset() override;
  const Command& update(const RobotState& s, const Reference& r) override;
  const VecJ& effort() const override { return tau_; }
  /// The drives' calibrated torque gains (ActuatorMap::set_torque_gain); datasheet until set.
  void set_torque_gain(const VecJ& gain) { map_.set_torque_gain(gain); }

  struct Sample {
    double t = 0, q = 0, v = 0, cmd = 0, g_model = 0;
  };
  void reserve(size_t ticks) { capacity_ = ticks; }
  const std::vector<Sample>& records() const { return rec_; }

 private:
  DynamicsCompensation comp_;
  RampSchedule sch_;
  VecJ kp_, ki_, kd_;
  double accel_hz_;
  ActuatorMap map_;
  ApproximateDifferentiator acc_;
  Command cmd_;
  VecJ tau_, integ_, qr_, qdr_, qddr_;
  size_t capacity_ = 0;
  std::vector<Sample> rec_;
};

}  // namespace rehab::control
