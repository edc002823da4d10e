// The therapist console's session (docs/CONSOLE.md): one simulated device in interaction with a
// simulated person, under a task-space controller and the safety supervisor, run by the
// real-time loop (runtime::run_rt_loop) at the device's control period on a thread of its own.
// The HTTP routes (console/server.hpp) talk to it only through lock-free hand-offs
// (console/handoff.hpp): commands go into a fixed ring the tick drains at its start, the tick
// publishes a fixed-size StateSnapshot through a seqlock at its end. The tick (read, velocity
// estimate, reference, controller update, force estimate, supervisor filter, write, record,
// physics substeps with the person acting) allocates nothing, takes no lock and throws nothing.
//  - The emergency stop trips the supervisor (TripCause::kEmergencyStop, trip_external) in the
//    first tick after it was received, so the device's safe state is the supervisor's own.
//  - Reset clears a latched fault through SafetySupervisor::reset(), only while the supervisor
//    holds the safe state and the handle is at rest; the controller then holds where the handle
//    stands.
//  - Stopped, the controller holds the last reference point; started, the reference moves from
//    there to the exercise's start with a minimum-jerk approach, then runs the exercise.
//  - "Play the patient": the simulated person (human::EndpointSubject, the device file's subject
//    block) pulls the handle towards an intended position the page sets; let go, the hand rests
//    on the handle without force.
//  - The ball game (Fortineau 2020 sec. II-A, task::BallGame): the controller holds the handle at
//    the clock's centre with the chosen stiffness while the person bounces a virtual ball on a
//    paddle that follows the handle's height (task axis 2) times kBallScale.
//  - Each started exercise is a trial; when it ends (done, stopped or by a fault) a recorder
//    thread stores it with its time series in the session store (io/session_store.hpp), unless
//    the session records nothing.
// The controllers see only measurements and calibration values; the true hand force in the
// snapshot comes from the simulation's truth for display ("simulation truth") and scoring only.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "rehab/console/command.hpp"
#include "rehab/core/types.hpp"
#include "rehab/model/device.hpp"
#include "rehab/runtime/safety.hpp"

namespace rehab::experiments {
struct CalibrationRecord;
}

namespace rehab::console {

/// The tick's state, as published every tick (trivially copyable: the seqlock copies words).
struct StateSnapshot {
  uint64_t tick = 0;         ///< ticks run since the session started
  double t = 0.0;            ///< simulated time [s]
  double wall_time_s = 0.0;  ///< CLOCK_REALTIME when published [s since the epoch]
  int32_t task_dims = 0, dofs = 0;
  ExerciseKind exercise = ExerciseKind::kClock;  ///< the running or last started exercise
  ControllerKind controller = ControllerKind::kImpedance;
  bool running = false;         ///< an exercise (or its approach) is under way
  bool patient_active = false;  ///< the simulated person pulls towards x_patient
  bool tripped = false;         ///< the supervisor latched a fault
  bool torque_off = false;      ///< tripped, and the safe state sends zero effort on each joint
  double kp_n_per_m = 0.0, kd_ns_per_m = 0.0;
  double exercise_t = 0.0;  ///< time into the exercise [s] (< 0 during the approach)
  double exercise_duration_s = 0.0;
  double error_m = 0.0;      ///< |x_des - x| of the handle (simulation truth) [m]
  runtime::TripRecord trip;  ///< the latched fault (cause kNone: none)
  /// The last e-stop request's arrival at the server to its trip [s]; < 0: none.
  double estop_latency_s = -1.0;
  /// Ticks started from the last e-stop's hand-over to the tick (its push into the command ring)
  /// to its trip, that one included: 1 when the tick after the hand-over applied it (0 when it
  /// fell just before a tick's commands were read); < 0: none.
  int64_t estop_ticks = -1;
  int64_t trial_id = -1;             ///< the trial being recorded (-1: none)
  bool ball = false;                 ///< the ball game runs: the four values below hold
  double ball_z_m = 0.0;             ///< the ball's height in the game [m]
  double paddle_z_m = 0.0;           ///< the paddle's height in the game [m]
  double ball_last_apex_m = 0.0;     ///< the height the ball reaches after the last hit [m]
  int32_t ball_impacts = 0;          ///< hits so far (impacts sending the ball 2 cm or more up)
  double x[kMaxTask] = {};           ///< the handle, forward kinematics of the encoders [m]
  double x_des[kMaxTask] = {};       ///< the reference [m]
  double x_patient[kMaxTask] = {};   ///< the person's intended hand position [m]
  double force_est[kMaxTask] = {};   ///< hand force estimated from motor currents [N]
  double force_true[kMaxTask] = {};  ///< hand force, simulation truth (display only) [N]
  double command[kMaxJoints] = {};   ///< the command sent, after the supervisor (its unit)
  double current[kMaxJoints] = {};   ///< measured motor currents [A]
};

struct SessionOptions {
  uint64_t seed = 1;    ///< the unit drawn and the sensors' noise
  std::string db_path;  ///< session database; empty: record nothing
  std::string subject = "sim";
  nlohmann::ordered_json command_line = nlohmann::ordered_json::array();
  /// The control thread asks for SCHED_FIFO (at `priority`) and mlockall; refused, it runs
  /// anyway with one warning on stderr (runtime::RtLoopOptions::realtime).
  bool realtime = true;
  int priority = 80;
};

/// What a command led to, once the tick applied it: 200, or 409 (refused in this state: a fault
/// is latched, an exercise runs, the handle still moves) or 503 (the tick did not answer) with
/// the reason.
struct Outcome {
  int status = 200;
  std::string error;
};

class ConsoleSession {
 public:
  /// `dev` must have the impedance, clock, endpoint_subject and console blocks (ConfigError
  /// otherwise). `calibration`: the unit's power-on calibration (friction and force-current),
  /// whose friction the controllers compensate and whose lines estimate the hand force.
  ConsoleSession(const model::Device& dev, const experiments::CalibrationRecord& calibration,
                 const SessionOptions& options);
  ~ConsoleSession();
  ConsoleSession(const ConsoleSession&) = delete;
  ConsoleSession& operator=(const ConsoleSession&) = delete;

  /// Starts the control thread (real-time loop at the control period) and the recorder thread.
  /// Without it the session is stepped by hand (tests: submit(), step(), outcome()).
  void start_threads();
  /// Stops both threads (a running trial is stored as stopped); idempotent.
  void stop_threads();

  // --- commands from the HTTP threads: validated already, applied by the next tick ----------
  Outcome start(const StartCommand& c);
  Outcome stop();
  /// `arrival_ns`: when the request arrived (CLOCK_MONOTONIC, runtime::detail::now_ns; the
  /// server's accept or the first byte of a keep-alive request), from which the state's
  /// estop_latency_s runs; 0: now.
  Outcome estop(int64_t arrival_ns = 0);
  Outcome reset();
  Outcome patient(const PatientCommand& c);

  StateSnapshot snapshot() const;
  /// GET /api/state: {"t","device","exercise","running","fault","x","force_n", ...}.
  nlohmann::ordered_json state_json(const StateSnapshot& s) const;
  /// GET /api/info: what the page draws to scale and offers (exercises, ranges, workspace).
  nlohmann::ordered_json info_json() const;
  const CommandLimits& limits() const;
  const model::DeviceConfig& config() const;
  double control_period_s() const;
  /// Trials stored so far by this session.
  uint64_t trials_saved() const;
  bool recording() const;
  /// GET /api/sessions: the store's sessions and trials ({"sessions":[]} when recording none).
  nlohmann::ordered_json sessions_json() const;
  /// GET /api/trials/<id>: the trial in full with its time series (at most max_rows rows,
  /// evenly thinned). nullopt for an unknown id or when recording none.
  std::optional<nlohmann::ordered_json> trial_json(int64_t id, size_t max_rows = 2000) const;

  // --- stepping by hand (tests; only without start_threads) ---------------------------------
  enum class RequestKind : int32_t { kStart, kStop, kEstop, kReset, kPatient };
  /// Queues a command (as the routes do) and returns its sequence number; 0 if the ring is
  /// full.
  uint64_t submit_start(const StartCommand& c, int64_t trial_id = -1);
  /// `arrival_ns` as for estop().
  uint64_t submit(RequestKind kind, int64_t arrival_ns = 0);
  uint64_t submit_patient(const PatientCommand& c);
  /// One control tick on the caller's thread. Real-time safe.
  void step();
  /// The outcome of command `seq` once a tick applied it.
  std::optional<Outcome> outcome(uint64_t seq) const;
  /// Stores the trials that ended (what the recorder thread does every few ms).
  void store_finished_trials();

  struct Impl;

 private:
  Outcome wait_for(uint64_t seq) const;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rehab::console
