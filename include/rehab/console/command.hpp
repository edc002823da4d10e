// The therapist console's commands as the HTTP routes receive them (docs/CONSOLE.md): a request
// body (JSON text) and the device's limits in, a validated command or a message out. Pure
// functions, no state: the routes call them before anything reaches the control tick, so a
// malformed or out-of-range request is refused with its reason and changes nothing. Every number
// must be finite and within the device's range (console.kp_range_n_per_m, console.kd_range_ns_per_m
// and the workspace of device.yaml); unknown keys, wrong types and bodies over
// kMaxRequestBodyBytes are refused too.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rehab/core/types.hpp"

namespace rehab::console {

/// The largest request body the console reads [bytes] (every command fits in a few hundred).
inline constexpr size_t kMaxRequestBodyBytes = 4096;

enum class ExerciseKind { kClock, kCircle, kBall };
enum class ControllerKind { kImpedance, kCompliance };

/// "clock", "circle", "ball"; "impedance", "compliance": the names of the HTTP contract.
const char* name(ExerciseKind e);
const char* name(ControllerKind c);
/// Every exercise and controller the console runs, in the order the page lists them.
const std::vector<ExerciseKind>& all_exercises();
const std::vector<ControllerKind>& all_controllers();

/// What a request is validated against: the device's console ranges and workspace.
struct CommandLimits {
  int task_dims = 2;
  double kp_min_n_per_m = 0.0, kp_max_n_per_m = 0.0;    ///< task stiffness K_P [N/m]
  double kd_min_ns_per_m = 0.0, kd_max_ns_per_m = 0.0;  ///< task damping K_D [N s/m]
  VecT x_min, x_max;  ///< the box a patient's intended hand position must lie in [m]
};

/// POST /api/start {"exercise":"clock","controller":"impedance","kp":..,"kd":..}; the same
/// stiffness and damping on every task axis.
struct StartCommand {
  ExerciseKind exercise = ExerciseKind::kClock;
  ControllerKind controller = ControllerKind::kImpedance;
  double kp_n_per_m = 0.0;
  double kd_ns_per_m = 0.0;
};

/// POST /api/patient {"x":[..]}: the simulated person's intended hand position [m]; {"x":null}
/// lets go (the hand then only follows the handle).
struct PatientCommand {
  bool release = false;
  VecT x;
};

/// A validated command, or the reason it was refused (a message for the operator).
template <typename T>
struct Validated {
  std::optional<T> value;
  std::string error;
};

Validated<StartCommand> parse_start(std::string_view body, const CommandLimits& limits);
Validated<PatientCommand> parse_patient(std::string_view body, const CommandLimits& limits);
/// The commands without parameters (stop, estop, reset): an empty body or an empty object.
/// Returns "" when acceptable, else the reason.
std::string check_no_parameters(std::string_view body);

}  // namespace rehab::console
