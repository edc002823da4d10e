// The real-time loop's test tick: a simulated device holding its start posture in-process, the
// tick `rehab rt-loop`, the fault campaign's deadline-overrun case and the tick benchmark run
// under runtime::run_rt_loop. It lives in task/, above runtime/ and sim/: runtime/ is the code
// that runs on hardware too, and never includes sim/.
#pragma once

#include <cstdint>
#include <memory>

#include "rehab/model/device.hpp"
#include "rehab/runtime/safety.hpp"

namespace rehab::task {

/// One control tick of a simulated built-in (or any) device holding its start posture,
/// in-process, as the real-time loop runs it: the shared control tick (runtime::ControlTick:
/// plant.read() -> velocity estimate -> posture hold -> SafetySupervisor::filter() ->
/// plant.write()), then the plant's physics substeps. Each tick advances the plant by its own
/// control period of simulated time, whatever the loop's wall-clock rate.
/// Start: the mid-range of the joint limits (safety.joint_position_min/max), at rest. The hold:
///  - current and torque drives: tau = g^(q) + K_p (q0 - q) - K_d qd^ (the controller model's
///    gravity at the encoder angles), K_p = M_jj w^2, K_d = 2 M_jj w with M(q0) (rotor armature
///    included) and w = 2 pi kHoldHz (critically damped, far below every device's control rate
///    and elastic mode); its change per tick slewed to half the supervisor's
///    safety.max_effort_rate (the supervisor judges the first command against zero effort);
///    through control::ActuatorMap (saturated below the trip level);
///  - velocity drives (kJointVelocity): a zero velocity reference, held by the drive's own loop.
/// Neither hold estimates an interaction force (the supervisor gets none, as from every
/// controller that makes none).
class SimulatedHoldTick {
 public:
  static constexpr double kHoldHz = 2.0;  ///< the posture hold's natural frequency [Hz]

  /// The unit `seed` draws from dev's design (sim::draw_unit), sensor noise seeded by `seed`.
  SimulatedHoldTick(const model::Device& dev, uint64_t seed);
  ~SimulatedHoldTick();
  SimulatedHoldTick(const SimulatedHoldTick&) = delete;
  SimulatedHoldTick& operator=(const SimulatedHoldTick&) = delete;

  /// One tick; false once the supervisor has tripped (the plant then gets the safe state's
  /// command). Real-time safe.
  bool operator()();
  /// The loop's deadline policy stopped the run: trips the supervisor (kDeadlineMiss, `misses`
  /// against `limit`) and sends the safe state's command (runtime::ControlTick::stop).
  /// Real-time safe.
  void deadline_stop(long misses, long limit);

  bool tripped() const;
  const runtime::TripRecord& trip() const;
  const VecJ& start_configuration() const;
  /// The plant's simulated time [s].
  double simulated_time() const;
  /// The largest |q - q0| over the ticks so far [m] or [rad] (how well the posture was held).
  double max_deviation() const;
  int substeps() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rehab::task
