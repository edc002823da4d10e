// The one place where a run's output files are written. `--out DIR` is checked before the run:
// no control character in the name, not the file-system root, not a file, not a dangling symbolic
// link, creatable, writable, gnuplot on PATH for the plots; an existing DIR must be empty unless
// `--overwrite` replaces it whole. The run writes into a staging folder beside DIR (same file
// system) named `.DIR.rehab-BOOT-PID-START-XXXXXX` after its owner (the boot id's first 8 hex
// digits, the process id and its start time in clock ticks since boot); commit() then moves the
// folder into place in one rename (onto DIR when it is new or empty), or with --overwrite swaps it
// with the old DIR in one atomic exchange and removes the old content. A run that fails before
// commit() leaves nothing: the staging folder and any parent folders it created are removed, by
// the destructor or, on SIGINT/SIGTERM, by remove_staging_folders_for_exit(). open() also removes
// the staging folders in DIR's parent whose owner process is dead (a SIGKILLed run's). Intermediate
// plot files (.gp, .dat, .log) are dropped at commit unless kept with --keep-plot-data. Time series
// go through write_series(), in the format --format chose (CSV, or MATLAB MAT through libmatio:
// docs/LIBRARY.md).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace rehab::core {
class TrialLog;
}

namespace rehab::io {

/// File format of the time series under --out (--format csv|mat).
enum class SeriesFormat { kCsv, kMat };
/// "csv" or "mat"; anything else is a ConfigError naming `option`.
SeriesFormat parse_series_format(const std::string& text, const std::string& option = "--format");

class OutputFolder {
 public:
  /// Checks `target` and creates the staging folder. Throws ConfigError naming `option`. With
  /// `overwrite` an existing non-empty folder is accepted and replaced whole at commit.
  static std::unique_ptr<OutputFolder> open(const std::string& target, bool keep_plot_data,
                                            const std::string& option = "--out",
                                            bool overwrite = false);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Path of `file` (may hold subfolders, e.g. "fig/a.png") in the staging folder.
  std::string path(const std::string& file) const;
  /// Creates a subfolder of the staging folder; returns its path.
  std::string subfolder(const std::string& name) const;
  const std::string& target() const { return target_; }
  /// The staging folder itself (scratch files of the plots go here).
  const std::string& dir() const { return staging_; }
  bool keep_plot_data() const { return keep_plot_data_; }
  void set_series_format(SeriesFormat f) { format_ = f; }
  SeriesFormat series_format() const { return format_; }
  /// Writes a time series as `stem`.csv or `stem`.mat (the folder's format); returns the path.
  std::string write_series(const core::TrialLog& log, const std::string& stem) const;
  /// Draws a plot into `file` (in this folder) with `draw`. Unless `required` (false: the run
  /// ended in a safety stop, whose cause must stay the error) a failure to draw removes what the
  /// plot left (`file`, its data) and comes back as "FILE not drawn: REASON" for a warning;
  /// otherwise it goes on to the caller. Returns nothing when the plot was drawn.
  std::optional<std::string> draw_plot(const std::string& file, bool required,
                                       const std::function<void()>& draw) const;
  /// Moves everything into the target. Throws ConfigError if the target was filled by someone
  /// else during the run (nothing is moved then) and RunFailure if the file system fails.
  void commit();

 private:
  OutputFolder() = default;
  std::string target_, staging_, option_;
  bool keep_plot_data_ = false;
  bool overwrite_ = false;
  SeriesFormat format_ = SeriesFormat::kCsv;
  bool committed_ = false;
  std::vector<std::string> created_parents_;  ///< folders open() created, deepest first
};

/// Intermediate plot files that stay only with --keep-plot-data.
bool is_plot_scratch(const std::string& filename);

/// Removes the staging folder of every OutputFolder of this process that is not committed, and
/// the parent folders they created if empty; a commit in progress finishes first, and no folder
/// is opened or committed afterwards (the calls wait). For the SIGINT/SIGTERM watcher of the
/// `rehab` program (apps/rehab/cli.cpp) just before it ends the process with _exit(). Not
/// async-signal-safe: call it from a thread, never from a signal handler.
void remove_staging_folders_for_exit();

/// Whether `name` is a staging folder's name (`.X.rehab-BOOT-PID-START-XXXXXX`) whose owner is
/// no longer running on this machine: another boot, no such process, a zombie, or a process of
/// that id started at another time. False for any other name and when it cannot be told.
bool is_stale_staging_name(const std::string& name);

}  // namespace rehab::io
