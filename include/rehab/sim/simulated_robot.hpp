// SimulatedRobot: the plant. MuJoCo rigid-body physics at the physics rate, plus what MuJoCo does
// not model and a real robot has: a first-order current (or torque) loop with saturation and the
// unit's own torque constant, motor cogging, LuGre joint friction by direction whose level
// ripples along the travel and falls as the unit warms up, quantized encoders, noisy quantized
// current measurement with the unit's offset, zero-order hold of the command between control
// ticks, a measurement-to-actuation latency of whole physics steps (sensing.latency_s), and
// external loads (a person's hand force at the end-effector, a mass hanging from a pulley
// string). With elastic joints (actuation.elastic; Rehab-Exos eq. 7) each motor is a state of
// its own, coupled to its link through the transmission's spring and damper; the encoders read
// the motor and joint torque sensors read the transmitted torque (with ADC quantization, noise,
// offset, crosstalk from non-axial moments and a mounting error). The unit's inertial errors (per
// body, per rotor) are applied to the MJCF model. It implements RobotIO for controllers; truth() is
// for evaluation code only.
#pragma once

#include <cstdint>
#include <vector>

#include "rehab/core/random.hpp"
#include "rehab/core/robot_io.hpp"
#include "rehab/core/simulation_hook.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/mujoco_util.hpp"
#include "rehab/sim/friction.hpp"
#include "rehab/sim/plant_truth.hpp"

namespace rehab::sim {

/// The plant's true state and forces (evaluation only; core/simulation_hook.hpp).
using Truth = core::Truth;

/// Physics time integrated by the SimulatedRobots of this process that have been destroyed
/// [s] (each adds its physics steps x its step when it goes; rehab bench's real-time factors).
/// Thread-safe.
double integrated_physics_seconds();

namespace detail {
/// A plant's count of physics steps, added to integrated_physics_seconds() on destruction (a
/// moved-from tally passes its count on).
class PhysicsTally {
 public:
  explicit PhysicsTally(double step_s) : step_s_(step_s) {}
  PhysicsTally(PhysicsTally&& o) noexcept : steps_(o.steps_), step_s_(o.step_s_) { o.steps_ = 0; }
  PhysicsTally& operator=(PhysicsTally&& o) noexcept;
  PhysicsTally(const PhysicsTally&) = delete;
  PhysicsTally& operator=(const PhysicsTally&) = delete;
  ~PhysicsTally();
  void count() { ++steps_; }

 private:
  long steps_ = 0;
  double step_s_;
};
}  // namespace detail

class SimulatedRobot final : public RobotIO {
 public:
  /// The unit `truth` of the design `cfg`; `noise_seed` seeds the sensor noise (two runs of one
  /// unit differ only in their noise).
  SimulatedRobot(const model::DeviceConfig& cfg, const PlantTruth& truth, uint64_t noise_seed);

  int dofs() const override { return n_; }
  const Measurements& read() override;
  void write(const Command& cmd) override;

  /// Advances physics by one physics step (cfg.physics_timestep_s). Real-time safe.
  void step();
  /// Physics steps per control tick.
  int substeps() const { return substeps_; }
  double time() const { return d_->time; }
  /// Time since the unit was switched on (cold) [s]: the warm-up clock. It starts at 0 when the
  /// robot is made and runs on across reset() (episodes of one session); set it to continue a
  /// session on a new robot object.
  double operating_time() const { return operating_time_; }
  void set_operating_time(double seconds) { operating_time_ = seconds; }

  /// Places the robot at rest at joint positions q (resets friction and actuator states).
  void reset(const VecJ& q);
  /// Force the person applies at the end-effector in the task plane [N] (held until changed).
  void set_ee_force(const VecT& f) { ee_force_cmd_ = f; }
  /// Joint efforts applied by a wearer (exoskeleton strapped to a limb) [N] / [N m], held until
  /// changed. Adds to the end-effector force's joint effort.
  void set_external_joint_effort(const VecJ& tau) { joint_effort_cmd_ = tau; }
  /// A mass hanging from a string over a pulley, pulling the handle along unit `direction`
  /// (task plane): force m g along it, plus the mass's inertia along it. Exact for a string along
  /// one prismatic axis (Zollo Fig. 6b); other directions are refused.
  void attach_hanging_mass(double mass_kg, const VecT& direction);
  /// Adds a point mass at the end-effector (a hand holding the handle) [kg]. It sits beyond the
  /// F/T sensor, if the device has one: the sensor sees its weight and inertia.
  void add_ee_mass(double mass_kg);
  /// Rigidly attaches a body segment to the link that joint `joint` moves (a wearer's limb
  /// strapped to an exoskeleton link, a load): mass [kg], centre of mass in that link's frame
  /// [m] and principal inertia about its own centre of mass along the link frame's axes
  /// [kg m^2]. Mass, centre of mass and inertia tensor are combined exactly (parallel axes).
  /// Not real-time: call before an episode. Throws ConfigError on a bad joint or mass.
  void add_body_mass(int joint, double mass_kg, const Eigen::Vector3d& com_local,
                     const Eigen::Vector3d& inertia_diag);
  /// A test bench's clamp: the link that joint `joint` moves is held where it is (its joint gets
  /// a damping of 1e7 N m s/rad, so it creeps by microradians under any load the motors can
  /// give). For rigs that test one joint with the others fixed (Rehab-Exos Table V). Not
  /// real-time; reset() keeps it. Throws ConfigError on a bad joint.
  void clamp_link(int joint);
  /// Position of the end-effector site in the frame of its link [m] (for add_body_mass).
  Eigen::Vector3d ee_site_local() const;
  /// The unit's true task-space inertia at its present configuration, Lambda = (J M^-1 J^T)^-1
  /// (M with rotor armature and any attached masses) [kg]. Evaluation only (scoring an
  /// apparent mass); not real-time.
  MatT task_inertia();

  const Truth& truth() const { return truth_; }
  const model::DeviceConfig& config() const { return cfg_; }
  const PlantTruth& unit() const { return unit_; }
  const LuGreFriction& friction() const { return friction_; }

 private:
  void update_truth();
  void ee_jacobian();
  void update_friction_levels();
  void velocity_loop(const VecJ& reference);
  void elastic_step(double dt);
  void read_joint_torque();
  /// After a body's mass, centre of mass or inertia changed: the derived constants, and the
  /// state (at rest at the same q) back on the step1 stage the next step expects.
  void masses_changed();

  model::DeviceConfig cfg_;
  PlantTruth unit_;
  model::MjModelPtr m_;
  model::MjDataPtr d_;
  int n_ = 0;
  int site_ = -1;
  int substeps_ = 1;
  LuGreFriction friction_;
  core::RandomStream noise_;
  detail::PhysicsTally tally_;

  Command cmd_;
  std::vector<VecJ> delay_;  ///< latency line, sized at construction (no allocation in step)
  std::vector<Command::Mode> delay_mode_;  ///< the mode of each slot of the latency line
  Command::Mode interface_mode_ = Command::Mode::kCurrent;  ///< the drive's native command
  // The drive's velocity loop (CommandInterface::kJointVelocity).
  VecJ drive_count_prev_, drive_velocity_, drive_integral_, current_ref_;
  double drive_velocity_alpha_ = 1.0;
  // The F/T sensor: the mass beyond it and the handle's last velocity (for its acceleration).
  double mass_beyond_sensor_ = 0.0;
  VecT ee_velocity_prev_;
  core::RandomStream ft_noise_;
  long step_count_ = 0;
  double operating_time_ = 0.0;
  VecJ coulomb_factor_, viscous_factor_;  ///< ripple x warm-up, per joint
  VecJ cogging_effort_;                   ///< joint effort of the motor's cogging [N] / [N m]
  VecJ loop_state_;                       ///< current [A] (current mode) or effort (torque mode)
  VecJ loop_alpha_;                       ///< first-order loop gain per physics step
  VecJ loop_limit_;
  VecJ drive_limit_;  ///< a velocity drive's configured current limit on its loop [A]
  // Elastic joints: motor inertia (reflected, this unit's) and the torque sensors' noise.
  bool elastic_ = false;
  VecJ motor_inertia_;
  core::RandomStream torque_noise_;
  VecT ee_force_cmd_;
  VecJ joint_effort_cmd_;
  double hanging_mass_ = 0.0;
  VecT hanging_dir_;

  double jacp_[3 * kMaxJoints] = {};
  MatTJ J_;
  VecJ qd_, tmp_;
  Measurements meas_;
  Truth truth_;
};

}  // namespace rehab::sim
