#include "common.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/core/number_text.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/io/calibration_unit.hpp"
#include "rehab/io/json_record.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/session_store.hpp"

namespace rehab::cli {
namespace {

std::string shown(const std::string& s) {
  return s.size() <= 60 ? "'" + s + "'" : "'" + s.substr(0, 40) + "...'";
}

/// The session record of the current run (cli::run; reset_trial_record() clears it before each).
/// A run is one subcommand, so it holds at most one trial; it is process-wide because cli.cpp
/// ends what a subcommand's callback began.
struct TrialRecord {
  nlohmann::ordered_json argv = nlohmann::ordered_json::array();
  std::string device;  ///< the device load() returned last (the one the run uses)
  nlohmann::ordered_json parameters;
  bool torque_device = false;
  std::unique_ptr<io::SessionStore> store;
  int64_t trial_id = 0;  ///< 0: no trial
  nlohmann::ordered_json result;
  std::vector<std::string> safety_causes;
  std::vector<io::CalibrationToStore> calibrations;
  std::string temp_dir;  ///< private copies of stored records (--calibration latest)
  /// The private copy of --calibration latest and what it is (for messages about it).
  std::string latest_file, latest_label;
  /// calibration_unit_matches of this run (true, false or null); absent (discarded) when the
  /// run reads no calibration record.
  nlohmann::ordered_json calibration_unit_matches = nlohmann::ordered_json::value_t::discarded;

  ~TrialRecord() { remove_temp_dir(); }
  void remove_temp_dir() {
    std::error_code ec;
    if (!temp_dir.empty()) std::filesystem::remove_all(temp_dir, ec);
    temp_dir.clear();
  }
};

TrialRecord& record() {
  static TrialRecord r;
  return r;
}

/// `rehab reproduce` sets REHAB_NO_DB=1 for its robustness runs: they measure the software, not
/// a subject. It only changes the default; an explicit --db still records.
bool default_db_off() {
  const char* v = std::getenv("REHAB_NO_DB");
  return v && *v && std::string(v) != "0";
}

/// Whether this run records a trial.
bool recording(const CommonOptions& o) {
  return !o.command.empty() && !o.no_db && !(o.db.empty() && default_db_off());
}

std::string db_path(const CommonOptions& o) {
  return o.db.empty() ? io::default_session_db_path() : o.db;
}

/// A private folder (0700) for the copies of stored records, removed at exit.
const std::string& temp_dir() {
  auto& r = record();
  if (r.temp_dir.empty()) {
    const char* t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/rehab-session-XXXXXX";
    if (!::mkdtemp(tmpl.data()))
      throw RunFailure("cannot create a temporary folder: " + plain_errno_reason(errno));
    r.temp_dir = tmpl;
  }
  return r.temp_dir;
}

/// The control law of an experiment: a --controller option's value, else the law it always uses.
std::string controller_of(const CommonOptions& o) {
  if (o.app)
    if (const auto* opt = o.app->get_option_no_throw("--controller")) {
      const auto& given = opt->results();
      if (!given.empty()) return given.back();
      if (!opt->get_default_str().empty()) return opt->get_default_str();
    }
  static const std::map<std::string, std::string> kLaw = {
      {"clock", "inverse-dynamics impedance"},
      {"backdrive", "inverse-dynamics impedance, K_P = K_D = 0"},
      {"apparent-mass", "inverse-dynamics impedance"},
      {"constrained", "current-based impedance"},
      {"identify friction", "calibration"},
      {"identify force-current", "calibration"},
      {"identify crosstalk", "calibration"},
      {"active", "DOB virtual spring-damper"},
      {"assist", "power assistance"},
      {"bounce", "admittance"},
      {"stability-map", "admittance"},
      {"sine-test", "JTFC1"},
      {"natural-frequencies", "open loop (torque chirp)"}};
  const auto it = kLaw.find(o.command);
  return it == kLaw.end() ? "" : it->second;
}

std::string session_error(const std::exception& e) {
  return std::string("session record: ") + e.what();
}

// Ends the open trial with `end` (once: the record forgets the trial first).
void finish_recorded_trial(TrialRecord& r, const io::TrialEnd& end) {
  const int64_t id = r.trial_id;
  r.trial_id = 0;
  try {
    r.store->finish_trial(id, end);
  } catch (const std::exception& e) {
    throw RunFailure(session_error(e));
  }
}

/// `--calibration latest`: the newest stored record of the kind this command reads, for the
/// device just loaded, copied to a private file whose path replaces the word.
int64_t resolve_latest_calibration(CommonOptions& o) {
  auto& r = record();
  std::vector<std::string> kinds;
  std::string how;
  if (o.calibration_kind == "crosstalk") {
    kinds = {"crosstalk"};
    how = "rehab identify crosstalk";
  } else if (r.torque_device) {
    kinds = {"exo-friction"};
    how = "rehab identify friction --device " + r.device;
  } else if (o.command == "constrained") {
    kinds = {"force-current"};
    how = "rehab identify force-current";
  } else {
    kinds = {"friction", "force-current"};
    how = "rehab identify friction";
  }
  const std::string path = db_path(o);
  const auto latest = [&](const io::SessionStore& s) {
    return s.latest_calibration(r.device, kinds);
  };
  std::optional<io::StoredCalibration> c;
  if (!r.store && !recording(o)) {
    // Without a trial to record (--no-db) the file is only read (a read-only view that creates
    // nothing beside it), and must exist.
    c = io::SessionStore::read_only(path, latest);
  } else {
    if (!r.store) r.store = io::SessionStore::open(path, io::SessionStore::Mode::kCreate);
    try {
      c = latest(*r.store);
    } catch (const RunFailure& e) {
      throw ConfigError(path, "", e.what());
    }
  }
  std::string list;
  for (const auto& k : kinds) list += (list.empty() ? "" : " or ") + k;
  if (!c)
    throw ConfigError("--calibration", "",
                      "latest: no " + list + " calibration of device '" + r.device +
                          "' is stored in " + path + " (`" + how + "` stores one)");
  const std::string file =
      temp_dir() + "/latest-" + c->kind + "-calibration-" + std::to_string(c->id) + ".json";
  io::write_file_atomic(file, c->record + "\n");
  o.calibration = file;
  r.latest_file = file;
  r.latest_label = c->kind + " calibration " + std::to_string(c->id) + " stored in " + path +
                   " (--calibration latest)";
  return c->id;
}

/// The result JSON with what the run adds to every experiment's result: whether the
/// calibration record belongs to the unit driven (when a record was read).
nlohmann::ordered_json with_run_notes(const nlohmann::ordered_json& j) {
  const auto& r = record();
  if (r.calibration_unit_matches.is_discarded() || !j.is_object() ||
      j.contains("calibration_unit_matches"))
    return j;
  nlohmann::ordered_json out = j;
  out["calibration_unit_matches"] = r.calibration_unit_matches;
  return out;
}

void begin_trial(const CommonOptions& o, std::optional<int64_t> calibration_id) {
  auto& r = record();
  if (!recording(o) || r.trial_id != 0) return;
  if (!r.store) r.store = io::SessionStore::open(db_path(o));
  io::TrialInfo t;
  t.subject = o.subject;
  t.experiment = o.command;
  t.device = r.device;
  t.controller = controller_of(o);
  t.parameters = r.parameters;
  t.command_line = r.argv;
  t.seed = o.seed;
  t.software_version = io::version();
  t.calibration_id = calibration_id;
  try {
    r.trial_id = r.store->begin_trial(t);
  } catch (const RunFailure& e) {
    throw RunFailure(session_error(e));
  }
}

}  // namespace

uint64_t parse_whole(const std::string& name, const std::string& s, uint64_t lo, uint64_t hi) {
  std::string why;
  const auto v = core::parse_whole_number(s, lo, hi, &why);
  if (!v) throw CLI::ValidationError(name, why);
  return *v;
}

void add_seed(CLI::App* app, uint64_t& seed) {
  app->add_option_function<std::string>(
         "--seed",
         [&seed](const std::string& s) { seed = parse_whole("--seed", s, 0, UINT64_MAX); },
         "random seed: a whole number >= 0 (same seed, same numbers; default 1)")
      ->type_name("N");
}

CLI::Option* add_whole(CLI::App* app, const std::string& name, std::optional<uint64_t>& value,
                       const std::string& help, uint64_t lo, uint64_t hi) {
  return app
      ->add_option_function<std::string>(
          name,
          [&value, name, lo, hi](const std::string& s) { value = parse_whole(name, s, lo, hi); },
          help)
      ->type_name("N");
}

CLI::Option* add_number(CLI::App* app, const std::string& name, std::optional<double>& value,
                        const std::string& help, double lo, double hi) {
  return app
      ->add_option_function<std::string>(
          name,
          [&value, name, lo, hi](const std::string& s) {
            std::string why;
            const auto v = core::parse_decimal(s, &why);
            if (!v) throw CLI::ValidationError(name, why);
            if (!(*v >= lo && *v <= hi)) {
              std::ostringstream r;
              r << "must lie in [" << lo << ", " << hi << "], got " << s;
              throw CLI::ValidationError(name, r.str());
            }
            value = *v;
          },
          help)
      ->type_name("X");
}

void refuse_empty_values(CLI::App& app) {
  for (CLI::Option* opt : app.get_options()) {
    // Flags take no value; a positional (sweep's experiment after --) is checked where it is read.
    if (opt->get_type_size() == 0 || opt->get_lnames().empty()) continue;
    // CLI11 prefixes the message with the option's name.
    opt->check(CLI::Validator(
        [](std::string& s) {
          return s.empty() ? std::string(
                                 "an empty value is not taken as absent: give a value or "
                                 "leave the option out")
                           : std::string();
        },
        "", "non-empty"));
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    refuse_empty_values(*sub);
}

void add_common(CLI::App* app, CommonOptions& o) {
  app->add_option("--device", o.device, "built-in device name or path to a device folder")
      ->capture_default_str();
  app->add_option("--set", o.sets,
                  "override a parameter by its dotted path, e.g. "
                  "--set plant.friction.coulomb=[3.0,1.5] (repeatable; see `rehab params` and "
                  "docs/CONFIG.md)");
  add_seed(app, o.seed);
  add_out(app, o,
          "write time series (CSV), metadata (JSON) and plots into this folder (all or nothing: "
          "a failed run leaves no files); an existing folder must be empty unless --overwrite");
  app->add_flag("--keep-plot-data", o.keep_plot_data,
                "keep gnuplot's scripts and data (.gp, .dat) in --out");
  app->add_flag("--json", o.json, "print exactly one JSON object on stdout");
  // Session records (docs/SESSIONS.md).
  o.app = app;
  o.command = app->get_name();
  if (app->get_parent() && app->get_parent()->get_parent())
    o.command = app->get_parent()->get_name() + " " + o.command;
  auto* db = app->add_option("--db", o.db,
                             "session database (SQLite) that records this run as a trial; "
                             "default $XDG_DATA_HOME/rehab/sessions.db, else "
                             "~/.local/share/rehab/sessions.db (docs/SESSIONS.md)")
                 ->type_name("PATH");
  auto* no_db = app->add_flag("--no-db", o.no_db, "record nothing in the session database");
  db->excludes(no_db);
  app->add_option_function<std::string>(
         "--subject",
         [&o](const std::string& s) {
           if (!io::valid_subject_code(s))
             throw CLI::ValidationError("--subject",
                                        "expected a pseudonymous code of 1-32 characters "
                                        "A-Z a-z 0-9 _ - (never a name), got " +
                                            shown(s));
           o.subject = s;
         },
         "pseudonymous code of the subject the trial is recorded under (default sim)")
      ->type_name("CODE");
  // Hidden: `rehab sweep` checks a run's command line with it before it runs or emits any.
  app->add_flag("--validate-only", o.validate_only,
                "check the command line as a run would, then exit 0 before running")
      ->group("");
}

void add_out(CLI::App* app, CommonOptions& o, const std::string& help) {
  auto* out = app->add_option("--out", o.out, help)->type_name("DIR");
  if (!o.out.empty()) out->capture_default_str();
  app->add_flag("--overwrite", o.overwrite,
                "replace an existing non-empty --out folder whole (its old files do not survive; "
                "a failed run leaves it as it was)");
}

void add_series_format(CLI::App* app, CommonOptions& o) {
  app->add_option_function<std::string>(
         "--format",
         [&o](const std::string& s) {
           try {
             o.format = io::parse_series_format(s);
           } catch (const ConfigError& e) {
             throw CLI::ValidationError("--format", e.reason());
           }
         },
         "file format of the time series under --out: csv (default) or mat (MATLAB MAT 5 file: "
         "one variable per column, `units`, `columns`; docs/LIBRARY.md)")
      ->type_name("csv|mat");
}

model::Device load(const CommonOptions& o, const std::vector<model::Override>& extra) {
  std::vector<model::Override> all;
  for (const auto& s : o.sets) all.push_back({s, ""});
  all.insert(all.end(), extra.begin(), extra.end());
  auto dev = model::load_device_with(o.device, all);
  if (!o.command.empty()) {
    auto& r = record();
    r.device = dev.config.name;
    r.parameters = dev.full_params();
    r.torque_device = dev.config.command == model::CommandInterface::kJointTorque;
  }
  return dev;
}

std::unique_ptr<io::OutputFolder> open_output(CommonOptions& o) {
  if (o.validate_only) throw ValidatedOnly{};
  std::unique_ptr<io::OutputFolder> out;
  if (o.format && o.out.empty())
    throw ConfigError("--format", "", "needs --out DIR, the folder the time series are written to");
  if (o.overwrite && o.out.empty())
    throw ConfigError("--overwrite", "", "needs --out DIR, the folder it replaces");
  if (!o.out.empty()) out = io::OutputFolder::open(o.out, o.keep_plot_data, "--out", o.overwrite);
  if (out && o.format) out->set_series_format(*o.format);
  std::optional<int64_t> calibration_id;
  if (!o.command.empty() && o.calibration == "latest")
    calibration_id = resolve_latest_calibration(o);
  begin_trial(o, calibration_id);
  // Across the transport the robot's unit is known once it has connected: the experiment checks.
  if (!record().device.empty() && o.robot.empty()) check_calibration_unit(o, record().device);
  return out;
}

std::optional<io::CalibrationUnit> robot_unit(const CommonOptions& o, const std::string& device,
                                              const std::optional<io::CalibrationUnit>& reported) {
  // The in-process plant is the simulated unit that --seed draws.
  if (o.robot.empty()) return io::CalibrationUnit{device, io::simulated_unit_identity(o.seed)};
  // Across the transport the unit is the one the robot reports (a sim-server its seed).
  return reported;
}

std::string calibration_source(const std::string& file) {
  const auto& r = record();
  return !r.latest_file.empty() && file == r.latest_file ? r.latest_label : file;
}

void check_calibration_unit(const CommonOptions& o, const std::string& device,
                            const std::optional<io::CalibrationUnit>& reported) {
  auto& r = record();
  if (o.calibration.empty()) return;
  // The record is read in full (and refused on any problem) by the experiment's reader; here
  // only its unit, before the run, so that the warning comes first.
  const io::JsonRecord rec = io::JsonRecord::read(o.calibration);
  // Another device's record (or none named) is the reader's error to report, in its words.
  if (!rec.has("device") || !rec.at("device").is_string() || rec.text("device") != device) return;
  std::optional<io::CalibrationUnit> made_on;
  if (rec.has("unit")) made_on = io::read_calibration_unit(rec, rec.text("device"));
  const auto robot = robot_unit(o, device, reported);
  const auto matches = io::calibration_unit_matches(made_on, robot);
  r.calibration_unit_matches = matches ? nlohmann::ordered_json(*matches) : nullptr;
  const std::string file = calibration_source(o.calibration);
  if (!made_on)
    std::cerr << "rehab: warning: the calibration record " << file
              << " names no unit (records written before the \"unit\" field name none): "
                 "cannot tell whether it was made on the unit this run drives"
              << (robot ? " (" + io::describe(*robot) + ")" : "")
              << "; calibration_unit_matches: null" << std::endl;
  else if (!robot)
    std::cerr << "rehab: warning: the calibration record " << file << " was made on "
              << io::describe(*made_on)
              << ", and the robot across the transport does not report its unit: cannot tell "
                 "whether they are the same; calibration_unit_matches: null"
              << std::endl;
  else if (!*matches)
    std::cerr << "rehab: warning: the calibration record " << file << " was made on "
              << io::describe(*made_on) << ", but this run drives " << io::describe(*robot)
              << ": its identified values are another unit's (calibrate this unit, or give "
                 "the record of this unit); calibration_unit_matches: false"
              << std::endl;
}

void print_json(const nlohmann::ordered_json& j_in) {
  const auto j = with_run_notes(j_in);
  std::cout << j.dump(2) << std::endl;
  if (!std::cout) throw RunFailure("cannot write to standard output");
}

void write_metadata(io::OutputFolder* out, const CommonOptions& o, const model::Device& dev,
                    const std::string& command, const nlohmann::ordered_json& result,
                    bool completed) {
  if (!out) return;
  nlohmann::ordered_json meta = io::run_metadata(dev, o.seed, command);
  meta["completed"] = completed;
  meta["result"] = with_run_notes(result);
  io::write_file_atomic(out->path("metadata.json"), meta.dump(2) + "\n");
}

std::string repeat_list(double v, int n) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (int i = 0; i < n; ++i) s << (i ? "," : "") << v;
  s << "]";
  return s.str();
}

std::vector<std::string> subcommand_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(sub->get_name());
  return names;
}

void add_crosstalk_calibration(CLI::App* app, CommonOptions& o) {
  o.calibration_kind = "crosstalk";
  app->add_option("--calibration", o.calibration,
                  "torque-sensor crosstalk record (crosstalk_calibration.json from `rehab identify "
                  "crosstalk --out DIR`, or `latest`: the newest one stored in the session "
                  "database); without it the power-on calibration (414 poses, about 10 s) runs "
                  "first");
}

experiments::CrosstalkCalibration crosstalk_calibration(const CommonOptions& o,
                                                        const model::Device& dev,
                                                        io::OutputFolder* out) {
  auto c = experiments::obtain_crosstalk(dev, o.seed, o.calibration);
  if (out && o.calibration.empty())
    experiments::write_crosstalk_calibration(c, out->path("crosstalk_calibration.json"));
  return c;
}

void reset_trial_record() {
  auto& r = record();
  r.remove_temp_dir();
  r.argv = nlohmann::ordered_json::array();
  r.device.clear();
  r.parameters = nullptr;
  r.torque_device = false;
  r.store.reset();
  r.trial_id = 0;
  r.result = nullptr;
  r.safety_causes.clear();
  r.calibrations.clear();
  r.latest_file.clear();
  r.latest_label.clear();
  r.calibration_unit_matches = nlohmann::ordered_json::value_t::discarded;
}

void set_command_line(int argc, char** argv) {
  auto& r = record();
  r.argv = nlohmann::ordered_json::array();
  for (int i = 0; i < argc; ++i) r.argv.push_back(argv[i]);
}

nlohmann::ordered_json command_line() {
  return record().argv;
}

std::string session_db_of(const CommonOptions& o) {
  if (o.no_db || (o.db.empty() && default_db_off())) return "";
  return db_path(o);
}

void note_result(const nlohmann::ordered_json& result, const core::TrialLog* log) {
  auto& r = record();
  r.result = with_run_notes(result);
  if (result.is_object() && result.contains("safety_stop") && result["safety_stop"].is_string())
    r.safety_causes.push_back(result["safety_stop"].get<std::string>());
  if (!log || r.trial_id == 0) return;
  try {
    r.store->append_samples(r.trial_id, *log);
  } catch (const RunFailure& e) {
    throw RunFailure(session_error(e));
  }
}

void note_calibration(const model::Device& dev, const std::string& kind,
                      const nlohmann::ordered_json& record_json) {
  auto& r = record();
  if (r.trial_id == 0) return;
  r.calibrations.push_back({dev.config.name, kind, record_json});
}

void note_calibration(const model::Device& dev, const experiments::CrosstalkCalibration& c) {
  if (record().trial_id == 0) return;
  // The record's only writer writes a file; read it back rather than copy its format here.
  const std::string file = temp_dir() + "/crosstalk_calibration.json";
  experiments::write_crosstalk_calibration(c, file);
  std::ifstream in(file);
  auto j = nlohmann::ordered_json::parse(in, nullptr, false);
  in.close();
  std::error_code ec;
  std::filesystem::remove(file, ec);
  if (j.is_discarded()) throw RunFailure("session record: cannot read back " + file);
  note_calibration(dev, "crosstalk", j);
}

void end_trial_complete() {
  auto& r = record();
  if (r.trial_id == 0) return;
  io::TrialEnd end;
  end.status = r.safety_causes.empty() ? io::TrialStatus::kComplete : io::TrialStatus::kSafetyStop;
  end.metrics = r.result;
  end.safety_causes = r.safety_causes;
  // A calibration the supervisor cut short is not one to reuse.
  if (r.safety_causes.empty()) end.calibrations = r.calibrations;
  finish_recorded_trial(r, end);
}

void end_trial_safety_stop(const std::string& cause) {
  auto& r = record();
  if (r.trial_id == 0) return;
  io::TrialEnd end;
  end.status = io::TrialStatus::kSafetyStop;
  end.metrics = r.result;
  end.safety_causes = r.safety_causes;
  end.safety_causes.push_back(cause);
  finish_recorded_trial(r, end);
}

void end_trial_refused() {
  auto& r = record();
  if (r.trial_id == 0) return;
  const int64_t id = r.trial_id;
  r.trial_id = 0;
  try {
    r.store->delete_trial(id);
  } catch (const std::exception& e) {
    throw RunFailure(session_error(e));
  }
}

}  // namespace rehab::cli
