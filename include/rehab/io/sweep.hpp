// The library part of `rehab sweep` (docs/SWEEP.md): one experiment subcommand run over many
// seeds, each run a child `rehab` process whose JSON result is flattened into dotted numeric
// fields and summarized (median, p95, min, max, mean, n) across the successful runs.
//
// Everything the CLI needs that can be tested without starting processes lives here: parsing and
// drawing `--vary KEY=LO:HI`, the job list (one argument vector per seed), POSIX shell quoting
// of emitted job lines, classifying a finished child (success or a failure with a reason), the
// record a job leaves in a results folder and the aggregation. The in-process sweep and
// `--collect` build the same `RunOutcome`s and call the same `aggregate`, so their metrics are
// the same numbers.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "rehab/core/yaml.hpp"
#include "rehab/io/json_record.hpp"
#include "rehab/io/process.hpp"

namespace rehab::io {

inline constexpr uint64_t kMaxSweepSeeds = 10000;  ///< --seeds maximum
inline constexpr int kMaxSweepJobs = 1024;         ///< --jobs maximum
inline constexpr double kDefaultSweepTimeoutS = 3600.0;
inline constexpr double kMinSweepTimeoutS = 0.001;  ///< --timeout-s range
inline constexpr double kMaxSweepTimeoutS = 604800.0;
inline constexpr size_t kMaxReasonChars = 300;

// The limits of every JSON text a sweep reads: a run's stdout and, under --collect, each file of a
// results folder (docs/SWEEP.md). They are the strict readers' limits: the size of a calibration
// record (io/json_record.hpp) and the nesting of a device file (core/yaml.hpp); a run's result is
// a few levels deep and at most a few thousand numbers.
inline constexpr size_t kMaxSweepRecordBytes = kMaxRecordBytes;
inline constexpr int kMaxSweepRecordDepth = core::kMaxYamlDepth;  ///< nested objects and lists
inline constexpr size_t kMaxSweepRecordValues = 100000;           ///< values in one record
/// Keys of one object: nlohmann's ordered_json (which keeps the metrics in document order) finds a
/// key by a linear search, so an object of n keys costs n^2 / 2 comparisons to parse (100000 keys:
/// minutes; 1000: a millisecond). A result's objects hold tens of keys.
inline constexpr size_t kMaxSweepRecordKeys = 1000;
/// Different metrics over all the runs (the aggregate's "metrics" object, an ordered_json too).
inline constexpr size_t kMaxSweepMetrics = 10000;

// --- flattening and statistics -------------------------------------------------------------------

/// One numeric leaf of a JSON result by dotted path (`estimate.stiffness_n_per_m`,
/// `max_error_deg.0`).
struct Field {
  std::string path;
  double value = 0.0;
};

/// Every numeric leaf of `j` in document order: object keys joined with '.', list entries by
/// index. Booleans, strings and nulls are skipped (a boolean is not a quantity to take a median
/// of). A scalar `j` gives one field with the empty path.
std::vector<Field> flatten_numeric(const nlohmann::ordered_json& j);

/// The p-quantile (0 <= p <= 1) of ascending `sorted` values, linear interpolation between order
/// statistics (numpy's default, Hyndman-Fan type 7): h = (n-1)p, x[floor h] + (h - floor h)
/// (x[floor h + 1] - x[floor h]). Requires a non-empty input.
double quantile_sorted(const std::vector<double>& sorted, double p);

struct Summary {
  size_t n = 0;
  double median = 0.0, p95 = 0.0, min = 0.0, max = 0.0, mean = 0.0;
};

/// Summary of a non-empty set of values (any order).
Summary summarize(std::vector<double> values);

// --- --vary
// ---------------------------------------------------------------------------------------

struct VarySpec {
  std::string key;
  double lo = 0.0, hi = 0.0;
  bool integer = false;  ///< an integer key: a whole number drawn uniformly in [ceil lo, floor hi]
};

/// Parses `KEY=LO:HI`. Throws ConfigError naming --vary when the text has no '=' or ':', LO or HI
/// is not a finite number or LO > HI. With `check_schema`, KEY must also be a scalar number key
/// of the device schema (see `rehab params`): list keys are refused (docs/SWEEP.md).
VarySpec parse_vary(const std::string& text, bool check_schema = true);

/// The value of `v` in the run of `seed`: uniform in [lo, hi], from a generator seeded by the seed
/// and a hash of the key only, so the same (seed, key) gives the same value in every sweep,
/// in-process or emitted, whatever the other keys and the order of the --vary options.
double draw_vary(uint64_t seed, const VarySpec& v);

/// Shortest text that reads back as exactly `v` (std::to_chars), e.g. "0.1234", "1e-05".
std::string format_number(double v);

// --- jobs
// -----------------------------------------------------------------------------------------

/// What to sweep, as given on the command line.
struct SweepPlan {
  std::vector<std::string> experiment;  ///< the subcommand words, e.g. {"identify", "friction"}
  std::vector<std::string> command;     ///< everything after `--`, unchanged
  uint64_t first_seed = 1;
  uint64_t runs = 0;
  std::vector<VarySpec> vary;
  double timeout_s = kDefaultSweepTimeoutS;

  std::string experiment_name() const;  ///< the words joined by a space
};

/// One run: its seed, the drawn `--set` values and the child's arguments (without the program).
struct SweepJob {
  uint64_t seed = 0;
  std::vector<std::pair<std::string, double>> values;  ///< key, drawn value (in --vary order)
  std::vector<std::string> args;  ///< command + --seed S --json + --set KEY=VALUE ...
};

/// The jobs of a plan in seed order.
std::vector<SweepJob> make_jobs(const SweepPlan& plan);

// --- outcomes
// -------------------------------------------------------------------------------------

/// A finished run as the aggregation sees it: what `run_process` returned, or what a job left in
/// a results folder.
struct RunOutcome {
  uint64_t seed = 0;
  bool recorded = true;  ///< false: an emitted job left no record (did not run or finish)
  bool started = true;
  int exit_code = 0;  ///< -1 if a signal ended the child
  int signal = 0;
  bool timed_out = false;
  double timeout_s = 0.0;
  std::string out, err;
  std::string error;  ///< why the child could not be started
};

/// Runs one job: `exe job.args...` with the plan's timeout; never throws for a child's failure.
RunOutcome run_job(const std::string& exe, const SweepJob& job, double timeout_s);

/// Runs `jobs` on `workers` threads, one child process of `exe` each at a time; the outcomes
/// are in job order whatever the number of workers. `on_finished` (optional) is called after each
/// run from the worker that ran it, one call at a time.
std::vector<RunOutcome> run_jobs(const std::string& exe, const std::vector<SweepJob>& jobs,
                                 int workers, double timeout_s,
                                 const std::function<void(const RunOutcome&)>& on_finished = {});

/// The exit status reported for an outcome: the exit code, 128 + the signal number when a signal
/// ended the child (the shell's convention), -1 when it never ran.
int reported_exit(const RunOutcome& o);

/// `text` parsed as JSON within the record limits (at most kMaxSweepRecordBytes, objects and lists
/// nested at most kMaxSweepRecordDepth deep, at most kMaxSweepRecordValues values, at most
/// kMaxSweepRecordKeys keys in an object), checked by a first pass that builds nothing. A discarded
/// value when the text is not JSON or exceeds a limit;
/// `*limit` (when given) then says which limit ("nested deeper than 16 levels (limit)"), or is
/// empty for text that is simply not JSON.
nlohmann::ordered_json parse_record_json(const std::string& text, std::string* limit = nullptr);

/// Empty if the outcome is a success (exit 0 and stdout exactly one JSON object within the record
/// limits, stored in `*result` when given); otherwise the failure's reason: the last non-empty
/// line of stderr (trimmed, at most kMaxReasonChars, valid UTF-8), or a description when stderr
/// says nothing.
std::string failure_reason(const RunOutcome& o, nlohmann::ordered_json* result = nullptr);

/// The aggregate JSON object of a sweep: experiment, runs, first_seed, last_seed, succeeded,
/// command, varied, failures (in seed order) and metrics (each flattened field in order of first
/// appearance: median, p95, min, max, mean, n). `outcomes` are in job order.
nlohmann::ordered_json aggregate(const SweepPlan& plan, const std::vector<SweepJob>& jobs,
                                 const std::vector<RunOutcome>& outcomes);

/// The readable form of an aggregate (the table without --json): one row per metric with its
/// unit taken from the name's suffix (`_m`, `_n`, `_deg`, ...), then the failures.
std::string format_table(const nlohmann::ordered_json& aggregate);

/// The unit a metric name carries in its suffix ("m" for `mean_error_m`, "N/m" for
/// `estimate.stiffness_n_per_m`, "deg" for `max_error_deg.0`), or "" when it carries none.
std::string unit_of(const std::string& metric);

// --- emitted jobs and --collect
// --------------------------------------------------------------------

/// One word quoted for a POSIX shell: unchanged when it holds only [A-Za-z0-9_@%+:,./-] (and is
/// not empty), else in single quotes with each ' written as '\''.
std::string shell_quote(const std::string& word);
/// Words quoted and joined by spaces.
std::string shell_join(const std::vector<std::string>& words);

/// The record of one emitted job in a results folder: `<dir>/seed-S.json` (the child's stdout,
/// verbatim), `<dir>/seed-S.err` (its stderr) and, written last, `<dir>/seed-S.exit` (a JSON
/// object: exit, signal, timed_out, timeout_s, started, error). Missing .exit = not recorded.
std::string job_stem(const std::string& dir, uint64_t seed);
/// Writes the record of `o` (atomically, file by file, .exit last). Throws RunFailure.
void write_job_record(const std::string& stem, const RunOutcome& o);
/// Reads the record of `seed` from `dir`: recorded = false when the .exit file is missing, or
/// when it is readable but malformed (`error` then names the file and key). Every file of the
/// record must be a regular file (a symbolic link is refused without being opened) of at most
/// kMaxSweepRecordBytes, and its JSON within the record limits: otherwise ConfigError naming the
/// file (a crafted or damaged results folder, not a run's outcome).
RunOutcome read_job_record(const std::string& dir, uint64_t seed);

/// The manifest of an emitted sweep (`<dir>/sweep.json`): the plan and every job.
nlohmann::ordered_json plan_manifest(const SweepPlan& plan, const std::vector<SweepJob>& jobs);
/// The plan back from a manifest, checked whole: the format, no unknown keys, whole numbers for
/// `first_seed` and `runs` (in range), a `timeout_s` in the --timeout-s range, every vary a key of
/// the device schema with finite LO <= HI, and a jobs list that is the plan's own (one job per
/// run, each with the plan's seed, drawn values and arguments). Throws ConfigError naming `source`
/// and the key (`first_seed`, `vary.0.lo`, `jobs.3.seed`) otherwise.
SweepPlan plan_from_manifest(const nlohmann::ordered_json& manifest, const std::string& source);

/// Reads `<dir>/sweep.json` and every job record and aggregates them like the in-process sweep,
/// one record at a time (the texts of a record are dropped once it is counted). Throws
/// ConfigError naming --collect when the folder or its manifest is missing, and naming the file
/// (and key) when the manifest or a record is malformed or beyond the record limits.
nlohmann::ordered_json collect(const std::string& dir);

}  // namespace rehab::io
