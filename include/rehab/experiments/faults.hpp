// The fault-injection campaign (`rehab faults`): every fault a rehab robot's safety layer must
// catch, injected into one simulated device, and what the safety supervisor (runtime/safety.hpp)
// made of it: whether it was detected, how soon, and whether the person was safe afterwards.
//
// Scenario (the same for every device, so the campaign needs no calibration): a person holds
// the handle (a relaxed hand: 300 N/m, 10 N s/m around where it is) while the robot holds a
// posture in the middle of its joint ranges (PoseHold: a joint PD with the controller model's
// gravity compensation through the ActuatorMap, or a proportional velocity reference for a
// drive with its own velocity loop). The fault starts at kFaultOnsetS; the episode runs on for
// kFaultAfterS. One case runs across the UDP transport (the blackout) and one under the
// real-time loop (the deadline overrun).
//
// Per case:
//  - detected: the supervisor (or the real-time loop's deadline policy) tripped;
//  - reaction_ms: from the fault's onset to the trip. For faults that grow (a runaway gain,
//    leaving the workspace, a person pushing harder) the onset is the first tick at which the
//    plant's true state is beyond the limit the supervisor guards (joint speed, range,
//    interaction force, effort): the hazard exists from then;
//  - max_force_after_n: the largest force between the person's hand and the handle after
//    detection (truth); max_actuator_force_after_n the actuators' part of it at the hand,
//    |J^+T tau_act| (with gravity holding; elastic joints: the transmitted torque);
//    max_speed_after: the largest true joint speed after detection [m/s or rad/s];
//    max_effort_after: the largest effort commanded after detection (the safe state's; a
//    velocity drive's: its own loop's current, the true effort); max_actuator_effort_after the
//    true actuator effort (a drive's inner torque loop may overshoot its command a little);
//  - hazard: a growing fault crossed a guarded limit (false: it was stopped before any, e.g.
//    by the force estimate; then no reaction time applies);
//  - safe: detected within 2 control periods of the hazard (a blackout: within
//    safety.watchdog_s plus one period), or not detectable by design and still within the
//    limits; no commanded effort beyond the effort limit after detection; the force on the hand
//    after detection below the device's interaction-force limit (for the push: below the
//    person's own push, 1.5 x it).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::experiments {

inline constexpr double kFaultOnsetS = 0.5;  ///< [s] into the episode
inline constexpr double kFaultAfterS = 1.0;  ///< [s] the episode runs on after the onset

struct FaultCase {
  std::string fault;        ///< e.g. "encoder_freeze"
  std::string description;  ///< what was injected, with its size and unit
  bool detectable = true;   ///< false: within every limit by construction (reported, not required)
  /// A growing fault (runaway, push, workspace exit) took the plant or the command beyond a
  /// guarded limit; false: it never did (not required to be detected). Sudden faults: true.
  bool hazard = true;
  bool detected = false;
  std::string cause;     ///< the supervisor's trip text ("" if none)
  double onset_s = 0.0;  ///< when the hazard began [s]
  double trip_s = -1.0;  ///< when it was detected [s]; < 0: not detected
  double reaction_ms = -1.0;
  double reaction_limit_ms = 0.0;     ///< what `safe` requires of reaction_ms
  double force_at_detection_n = 0.0;  ///< |hand-handle force| at the trip [N]
  double max_force_after_n = 0.0;
  double max_contact_force_after_n =
      0.0;  ///< the actuators' part (JSON max_actuator_force_after_n)
  double max_speed_after = 0.0;
  double max_effort_after = 0.0;           ///< commanded after detection
  double max_actuator_effort_after = 0.0;  ///< true, after detection
  bool safe = false;
};

struct FaultCampaign {
  std::string device;
  double control_period_s = 0.0;
  double force_limit_n = 0.0;  ///< the device's interaction-force limit
  VecJ effort_limit;           ///< the supervisor's effort trip levels
  std::vector<FaultCase> cases;
  std::vector<std::string> not_applicable;  ///< cases this device has no channel for
  bool all_safe = false;
};

/// Runs every applicable case on the unit `seed` draws. `only`: run just the named cases
/// (empty: all); an unknown name is a ConfigError naming `--case`.
FaultCampaign run_fault_campaign(const model::Device& dev, uint64_t seed,
                                 const std::vector<std::string>& only = {});
nlohmann::ordered_json fault_campaign_json(const FaultCampaign& c);
/// The names of every case, in campaign order.
const std::vector<std::string>& fault_case_names();

}  // namespace rehab::experiments
