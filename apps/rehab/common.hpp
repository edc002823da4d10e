// Shared command-line plumbing of the `rehab` subcommands: the common options (--device, --set,
// --seed, --out, --json, --keep-plot-data, --db, --no-db, --subject), strict number options
// (finite, in range, absent when not given), device loading with overrides, the staged output
// folder, output helpers and the session record of the run (docs/SESSIONS.md).
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rehab/core/error.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/output_folder.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/device_schema.hpp"

namespace rehab::experiments {
struct CrosstalkCalibration;
}

namespace rehab::cli {

/// Thrown by `rehab check` after it has printed its problems itself: exit 2, nothing more.
struct CheckFailed {};
/// Thrown by open_output() under the hidden --validate-only of add_common: the command line has
/// been checked as far as a run checks it before it starts (options, device, --set overrides,
/// features); exit 0 with nothing printed or written (`rehab sweep` checks its runs this way).
struct ValidatedOnly {};

struct CommonOptions {
  std::string device = "cbm-motus";
  std::vector<std::string> sets;
  uint64_t seed = 1;
  std::string out;
  bool overwrite = false;  ///< --overwrite: an existing non-empty --out folder is replaced whole
  bool json = false;
  bool keep_plot_data = false;
  std::string calibration;  ///< --calibration FILE|latest (experiments that use identified values)
  // Session records (docs/SESSIONS.md).
  std::string db;               ///< --db PATH; empty: the default file in the user's data folder
  bool no_db = false;           ///< --no-db: record nothing
  std::string subject = "sim";  ///< --subject CODE (pseudonymous)
  /// The experiment's subcommand ("clock", "identify friction"), set by add_common: only
  /// commands with it record a trial.
  std::string command;
  const CLI::App* app = nullptr;  ///< its subcommand (for the value of a --controller option)
  /// "crosstalk" when --calibration takes a crosstalk record (add_crosstalk_calibration).
  std::string calibration_kind;
  std::string robot;  ///< --robot udp://HOST:PORT (add_robot); empty: the in-process plant
  /// --format csv|mat of the time series under --out (add_series_format); unset: csv.
  std::optional<io::SeriesFormat> format;
  bool validate_only = false;  ///< hidden --validate-only: stop at open_output (ValidatedOnly)
};

/// --robot udp://127.0.0.1:PORT: run against a `rehab sim-server` instead of in process
/// (robot_option.cpp; the URL is checked when given).
void add_robot(CLI::App* app, CommonOptions& o);

/// Adds --device, --set, --seed, --out, --overwrite, --keep-plot-data, --json, and the
/// session-record options --db, --no-db, --subject to an experiment's subcommand.
void add_common(CLI::App* app, CommonOptions& o);
/// Adds --out DIR (with `help`) and --overwrite (replace an existing non-empty DIR whole).
void add_out(CLI::App* app, CommonOptions& o, const std::string& help);
/// Adds --format csv|mat (the time series' files under --out) to a command that writes time
/// series; a bad value is exit 2, and --format without --out is refused by open_output().
void add_series_format(CLI::App* app, CommonOptions& o);
// Every number option reads its text with core::parse_decimal or core::parse_whole_number
// (core/number_text.hpp): decimal only, no hex, no inf or nan, no surrounding spaces, overflow
// and underflow refused; a refusal names the option and the reason (exit 2).

/// A whole number in [lo, hi], digits only (so "-3" and "2.5" are refused, not wrapped or cut);
/// throws CLI::ValidationError naming the option (exit 2).
uint64_t parse_whole(const std::string& name, const std::string& s, uint64_t lo, uint64_t hi);
/// Adds --seed alone (whole number 0 .. 2^64-1, digits only).
void add_seed(CLI::App* app, uint64_t& seed);
/// A whole-number option (a count, a port): when given it must be digits only and lie in
/// [lo, hi]; when not given it stays std::nullopt.
CLI::Option* add_whole(CLI::App* app, const std::string& name, std::optional<uint64_t>& value,
                       const std::string& help, uint64_t lo, uint64_t hi);
/// A number option: when given it must be a decimal number (core::parse_decimal) in [lo, hi]
/// (exit 2 naming the option otherwise); when not given it stays std::nullopt.
CLI::Option* add_number(CLI::App* app, const std::string& name, std::optional<double>& value,
                        const std::string& help, double lo, double hi);
/// Refuses an empty value ('') of every option that takes one, in `app` and all its
/// subcommands: an empty --out, --db or --calibration would otherwise read as the option left
/// out (exit 2 naming the option). cli.cpp calls it once the subcommands are registered.
void refuse_empty_values(CLI::App& app);
/// Loads the device with the --set overrides, then `extra` (overrides made from other options,
/// each naming its option in errors).
model::Device load(const CommonOptions& o, const std::vector<model::Override>& extra = {});
/// The run's staged --out folder (checked now, before the run), or null without --out. This is
/// where an experiment starts running (so --validate-only stops here: ValidatedOnly), so it also
/// turns `--calibration latest` into the path of a private copy of the newest stored record
/// (exit 2 if there is none), and begins the run's trial in the session database (status
/// "incomplete"; cli.cpp ends it).
std::unique_ptr<io::OutputFolder> open_output(CommonOptions& o);
/// The unit of `device` this run drives, for the calibration check: the in-process simulated robot
/// is the unit --seed draws ("seed N"); across the transport (--robot) it is the unit the robot
/// reports once connected (`reported`, e.g. UdpRobot::unit_identity()), std::nullopt before.
std::optional<io::CalibrationUnit> robot_unit(
    const CommonOptions& o, const std::string& device,
    const std::optional<io::CalibrationUnit>& reported = std::nullopt);
/// Compares the unit that the --calibration record was made on with robot_unit() (one
/// comparison: io::calibration_unit_matches). Another unit: a warning on stderr; a record
/// without a unit (older format) or a robot that does not report one: a warning that it cannot
/// tell. The verdict (true, false or null) is added as "calibration_unit_matches" to the run's
/// JSON (print_json), metadata.json's result and the trial's metrics. Called by open_output()
/// (and by `rehab serve`); nothing without --calibration. A record that cannot be read, or
/// whose unit is malformed, is a ConfigError naming the file and key.
/// With --robot, open_output() leaves the check to the experiment, which calls it once the robot
/// has reported its unit (`reported`; std::nullopt: it reported none).
void check_calibration_unit(const CommonOptions& o, const std::string& device,
                            const std::optional<io::CalibrationUnit>& reported = std::nullopt);
/// `file` as messages name it: a --calibration latest copy is named by the stored calibration
/// and the database it came from, any other file by its path.
std::string calibration_source(const std::string& file);
/// Prints exactly one JSON object on stdout; throws RunFailure if stdout cannot be written.
void print_json(const nlohmann::ordered_json& j);
/// Writes metadata.json into the output folder (if any): device, parameters, seed, version,
/// command, result, and whether the run completed.
void write_metadata(io::OutputFolder* out, const CommonOptions& o, const model::Device& dev,
                    const std::string& command, const nlohmann::ordered_json& result,
                    bool completed = true);
/// Runs `run` (the simulation part of a subcommand). If it stops on a run-time failure (a safety
/// stop), the output folder still gets a metadata.json saying "completed": false with the cause,
/// is committed, and the failure goes on to the caller (exit 1).
template <typename Run>
auto record_stop(io::OutputFolder* out, const CommonOptions& o, const model::Device& dev,
                 const std::string& command, Run&& run) -> decltype(run()) {
  try {
    return run();
  } catch (const RunFailure& e) {
    if (out) {
      write_metadata(out, o, dev, command, {{"failure", e.what()}}, false);
      out->commit();
    }
    throw;
  }
}
/// --calibration FILE of the Rehab-Exos experiments: a torque-sensor crosstalk record
/// (crosstalk_calibration.json from `rehab identify crosstalk --out DIR`).
void add_crosstalk_calibration(CLI::App* app, CommonOptions& o);
/// The record of --calibration, or without it the power-on calibration of the unit --seed
/// draws, kept as crosstalk_calibration.json in the --out folder (if any).
experiments::CrosstalkCalibration crosstalk_calibration(const CommonOptions& o,
                                                        const model::Device& dev,
                                                        io::OutputFolder* out);

// --- Session records (docs/SESSIONS.md) ---------------------------------------------------------
// One trial per run (cli::run): open_output() begins it, the command notes its result, cli.cpp
// ends it. Commands that never call open_output() with add_common's options record nothing.

/// Forgets the previous run's record (cli::run, before each run: the Python module runs many).
void reset_trial_record();
/// Remembers argv, stored with the trial (cli.cpp, before parsing).
void set_command_line(int argc, char** argv);
/// argv as remembered by set_command_line (a JSON list).
nlohmann::ordered_json command_line();
/// The session database a command that records several trials itself (`rehab serve`) writes:
/// --db, else the default file; "" with --no-db, or without --db when REHAB_NO_DB is set.
std::string session_db_of(const CommonOptions& o);
/// Notes the experiment's result (stored as the trial's metrics when it ends) and stores `log`,
/// if given, as the trial's time series now, in chunks. A top-level "safety_stop" text in the
/// result (a run the supervisor stopped that still reports) becomes a safety event.
void note_result(const nlohmann::ordered_json& result, const core::TrialLog* log = nullptr);
/// Notes a calibration record of `rehab identify` (kind: friction, force-current, exo-friction),
/// stored with the trial when it completes; `--calibration latest` reads it back.
void note_calibration(const model::Device& dev, const std::string& kind,
                      const nlohmann::ordered_json& record);
/// The same for a crosstalk record (kind crosstalk).
void note_calibration(const model::Device& dev, const experiments::CrosstalkCalibration& c);
/// Ends the trial of this process, if one began: complete (normal return), safety-stop (a
/// RunFailure, whose text is stored as a safety event), or removed (a ConfigError: the run was
/// refused, not run). Throws RunFailure if the database cannot be written.
void end_trial_complete();
void end_trial_safety_stop(const std::string& cause);
void end_trial_refused();

/// "[a, a]" for a scalar applied to every task axis.
std::string repeat_list(double v, int n);
/// Names of every registered subcommand (for the unknown-subcommand message).
std::vector<std::string> subcommand_names(const CLI::App& app);

/// Registration of each subcommand (one file each).
void register_devices(CLI::App& app);
void register_params(CLI::App& app);
void register_check(CLI::App& app);
void register_ellipses(CLI::App& app);
void register_clock(CLI::App& app);
void register_reproduce(CLI::App& app);
void register_passive(CLI::App& app);
void register_active(CLI::App& app);
void register_assist(CLI::App& app);
void register_identify(CLI::App& app);             // cmd_identify.cpp (Zollo calibration)
void register_backdrive(CLI::App& app);            // cmd_backdrive.cpp (Zollo Table 2)
void register_constrained(CLI::App& app);          // cmd_constrained.cpp (Zollo Table 3)
void register_sweep(CLI::App& app);                // cmd_sweep.cpp (any experiment over many units)
void register_apparent_mass(CLI::App& app);        // cmd_apparent_mass.cpp (Zollo eq. 18-22, M_d)
void register_bounce(CLI::App& app);               // cmd_bounce.cpp (Fortineau 2020)
void register_stability_map(CLI::App& app);        // cmd_stability_map.cpp (Fortineau Fig. 4a)
void register_natural_frequencies(CLI::App& app);  // Rehab-Exos Table V
void register_wall(CLI::App& app);                 // Rehab-Exos haptic rendering
void register_transparency(CLI::App& app);         // Rehab-Exos transparency
void register_sine_test(CLI::App& app);            // Rehab-Exos dynamics compensation
void register_sessions(CLI::App& app);             // cmd_sessions.cpp (session records)
void register_rt_loop(CLI::App& app);              // cmd_rt_loop.cpp (the real-time loop)
void register_sim_server(CLI::App& app);           // cmd_sim_server.cpp (UDP device server)
void register_bench(CLI::App& app);                // cmd_bench.cpp (side-by-side speed ratios)
void register_faults(CLI::App& app);               // cmd_faults.cpp (fault-injection campaign)
void register_serve(CLI::App& app);                // cmd_serve.cpp (the therapist console)

}  // namespace rehab::cli
