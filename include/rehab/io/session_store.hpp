// Crash-safe session records (docs/SESSIONS.md): one SQLite file holds the subjects (by
// pseudonymous code only, never a name), their sessions (one per subject and UTC day), the trials
// (experiment, device, controller, every parameter, seed, software version, UTC start and end,
// status, metrics), the calibrations that `--calibration latest` reuses, the safety events and
// the trials' time series in chunks.
//
// Crash safety: the file is in WAL mode with synchronous=NORMAL, and every change is one short
// transaction. A trial is inserted as "incomplete" before the experiment runs and set to
// "complete" or "safety-stop" when it ends, so a killed process leaves a trial that says
// "incomplete" and every earlier commit intact. Time series go in chunks of kSampleChunkRows rows,
// one transaction each: a crash loses at most the chunk in flight.
//
// The schema carries its version in `PRAGMA user_version`; open() applies the migrations after
// the file's version in order (migration 1 creates everything) and refuses a file newer than this
// build. Every statement is prepared with bound parameters; no SQL is built from input.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rehab/core/error.hpp"
#include "rehab/core/trial_log.hpp"

namespace rehab::io {

/// The schema version this build writes (the number of migrations).
inline constexpr int kSessionSchemaVersion = 1;
/// Rows of a time series per stored chunk (one transaction each).
inline constexpr size_t kSampleChunkRows = 2000;
/// How long a writer waits for another process's transaction (parallel `rehab sweep` runs).
inline constexpr int kSessionBusyTimeoutMs = 30000;

/// One step of the schema: SQL run in one transaction to go from version - 1 to `version`.
struct SchemaMigration {
  int version = 0;
  std::string sql;
};
/// The migrations of this build, in order (migration k has version k). Append, never edit.
const std::vector<SchemaMigration>& session_migrations();

enum class TrialStatus { kIncomplete, kComplete, kSafetyStop };
/// "incomplete", "complete", "safety-stop".
std::string to_string(TrialStatus s);

/// True for a pseudonymous subject code: 1-32 characters of A-Z a-z 0-9 _ -.
bool valid_subject_code(const std::string& code);
/// The default file: $XDG_DATA_HOME/rehab/sessions.db (an absolute XDG_DATA_HOME), else
/// $HOME/.local/share/rehab/sessions.db. Throws ConfigError if neither variable is usable.
std::string default_session_db_path();
/// Now as UTC ISO 8601 with milliseconds, e.g. 2025-03-01T09:30:12.345Z.
std::string utc_now();

/// What a trial is started with.
struct TrialInfo {
  std::string subject = "sim";  ///< pseudonymous code (valid_subject_code)
  std::string experiment;       ///< the subcommand, e.g. "clock", "identify friction"
  std::string device;           ///< the device's name
  std::string controller;       ///< the control law it runs ("" if none)
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();   ///< every parameter
  nlohmann::ordered_json command_line = nlohmann::ordered_json::array();  ///< argv
  uint64_t seed = 1;
  std::string software_version;
  std::optional<int64_t> calibration_id;  ///< the stored calibration it used (--calibration latest)
};

/// A calibration record to store.
struct CalibrationToStore {
  std::string device, kind;  ///< kind: friction, force-current, exo-friction, crosstalk
  nlohmann::ordered_json record;
};

/// How a trial ended.
struct TrialEnd {
  TrialStatus status = TrialStatus::kComplete;
  nlohmann::ordered_json metrics;          ///< null: none
  std::vector<std::string> safety_causes;  ///< each becomes a safety event
  std::vector<CalibrationToStore> calibrations;
};

struct StoredCalibration {
  int64_t id = 0;
  std::string device, kind, created_utc;
  std::optional<int64_t> trial_id;
  std::string record;  ///< the JSON text
};

/// A trial's time series as stored: row-major values.
struct SampleTable {
  std::vector<std::string> names, units;
  std::vector<double> values;  ///< rows() x names.size()
  size_t chunks = 0;
  size_t rows() const { return names.empty() ? 0 : values.size() / names.size(); }
};

class SessionStore {
 public:
  enum class Mode {
    kCreate,    ///< create the file (and its folders) if missing; read and write
    kExisting,  ///< the file must exist; read and write
    /// The file must exist; read only, and nothing is created beside it (the `rehab sessions`
    /// readers). Without a -wal file beside it no connection has it open and every commit is
    /// in the main file, so it is opened immutable (`?immutable=1`: no locks, no -shm, no -wal;
    /// a read-only file in a read-only folder reads). With one, a writer has it open (or one
    /// was killed before its last checkpoint): it is opened read-only through that -wal and its
    /// -shm (SQLITE_OPEN_READONLY), so the newest commits are seen. A newer or older schema is
    /// refused, as a reader cannot migrate.
    kReadOnly
  };
  /// Opens (and, unless kReadOnly, migrates) the file. Throws ConfigError(path, "", reason) when
  /// it cannot be opened, is not an SQLite file, is another program's database (its
  /// application_id or its tables), has a newer schema than this build, or, for a writer, is
  /// read-only or lies in a read-only folder: all problems of the --db given (exit 2).
  static std::unique_ptr<SessionStore> open(const std::string& path, Mode mode = Mode::kCreate);
  /// The same with another migration list (tests of the migration mechanism).
  static std::unique_ptr<SessionStore> open(const std::string& path, Mode mode,
                                            const std::vector<SchemaMigration>& migrations);
  ~SessionStore();
  SessionStore(const SessionStore&) = delete;
  SessionStore& operator=(const SessionStore&) = delete;

  const std::string& path() const { return path_; }
  /// False when this is an immutable view (kReadOnly without a -wal) and a writer has since
  /// opened or changed the file: what was read may be inconsistent (read_only() reads again).
  bool unchanged_since_open() const;
  /// Runs `read(store)` on a kReadOnly view of `path`; if a writer changed the file meanwhile,
  /// opens a fresh view and reads again (three views at most). An SQLite failure of the read is
  /// a damaged file: ConfigError naming the path (exit 2).
  template <typename Read>
  static auto read_only(const std::string& path, Read&& read)
      -> decltype(read(std::declval<const SessionStore&>()));
  /// PRAGMA user_version of the open file.
  int schema_version() const;
  /// "ok" or SQLite's list of problems.
  std::string integrity_check() const;

  // --- writing (each call one transaction; RunFailure on an SQLite failure) ---
  /// Inserts the trial as "incomplete" with started_utc = now, under the session of its subject
  /// and today's UTC date (created if needed). Returns the trial id.
  int64_t begin_trial(const TrialInfo& t);
  /// Sets status, metrics and ended_utc = now, adds the safety events and calibrations.
  void finish_trial(int64_t trial_id, const TrialEnd& end);
  /// Removes a trial that never ran (refused for its configuration) with its samples and events.
  void delete_trial(int64_t trial_id);
  int64_t add_safety_event(int64_t trial_id, const std::string& cause,
                           std::optional<double> t_s = std::nullopt);
  int64_t add_calibration(const CalibrationToStore& c, std::optional<int64_t> trial_id = {});
  /// Appends rows (each columns.size() values) to the trial's time series in chunks of
  /// kSampleChunkRows, one transaction each. The columns must match those stored before.
  /// Throws ConfigError on a row of the wrong length.
  void append_samples(int64_t trial_id, const std::vector<std::string>& columns,
                      const std::vector<std::vector<double>>& rows);
  /// The same for a TrialLog (names and units kept).
  void append_samples(int64_t trial_id, const core::TrialLog& log);

  // --- reading (ConfigError for an unknown id) ---
  /// {"sessions":[{id, subject, day_utc, started_utc, trials:[{id, experiment, device,
  /// controller, seed, status, started_utc, ended_utc, metrics}]}]}
  nlohmann::ordered_json list_json() const;
  /// One trial in full: parameters, command line, version, times, status, metrics, safety
  /// events, calibration used, time-series summary.
  nlohmann::ordered_json trial_json(int64_t trial_id) const;
  /// One session with each of its trials in full.
  nlohmann::ordered_json session_json(int64_t session_id) const;
  /// The newest stored calibration of one of `kinds` for `device`.
  std::optional<StoredCalibration> latest_calibration(const std::string& device,
                                                      const std::vector<std::string>& kinds) const;
  std::vector<StoredCalibration> calibrations() const;
  SampleTable samples(int64_t trial_id) const;
  /// The CSV files of export_csv as (relative name, content), read in full. ConfigError if the
  /// file cannot be read (damaged).
  std::vector<std::pair<std::string, std::string>> export_tables() const;
  /// Writes sessions.csv, trials.csv, safety_events.csv, calibrations.csv and
  /// samples/trial_<id>.csv into `dir` (created if missing). Everything is read first; each file
  /// is written to a temporary name and renamed at the end, so an error leaves no partial file.
  /// Returns the files written (relative to dir).
  std::vector<std::string> export_csv(const std::string& dir) const;
  /// The writing half of export_csv: `files` (from export_tables) into `dir`.
  static std::vector<std::string> write_export(
      const std::vector<std::pair<std::string, std::string>>& files, const std::string& dir);

  struct Impl;

 private:
  SessionStore() = default;
  std::vector<std::pair<std::string, std::string>> read_tables() const;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

template <typename Read>
auto SessionStore::read_only(const std::string& path, Read&& read)
    -> decltype(read(std::declval<const SessionStore&>())) {
  for (int view = 1;; ++view) {
    const auto store = open(path, Mode::kReadOnly);
    try {
      auto result = read(static_cast<const SessionStore&>(*store));
      if (store->unchanged_since_open() || view == 3) return result;
    } catch (const RunFailure& e) {
      if (store->unchanged_since_open() || view == 3) throw ConfigError(path, "", e.what());
    } catch (const ConfigError&) {
      if (store->unchanged_since_open() || view == 3) throw;
    }
  }
}

}  // namespace rehab::io
