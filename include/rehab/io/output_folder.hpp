// The one place where a run's output files are written. `--out DIR` is checked before the run
// (not a file, creatable, writable, gnuplot on PATH for the plots); the run writes into a staging
// folder beside DIR (`.DIR.rehab-XXXXXX`, same file system); commit() then moves the files into
// DIR: the whole folder in one rename when DIR is new, else file by file after checking that no
// destination is in the way. A run that fails before commit() leaves nothing: the staging folder
// and any parent folders it created are removed. Intermediate plot files (.gp, .dat, .log) are
// dropped at commit unless kept with --keep-plot-data. Time series go through write_series(),
// in the format --format chose (CSV, or MATLAB MAT through libmatio: docs/LIBRARY.md).
#pragma once

#include <memory>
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
  /// Checks `target` and creates the staging folder. Throws ConfigError naming `option`.
  static std::unique_ptr<OutputFolder> open(const std::string& target, bool keep_plot_data,
                                            const std::string& option = "--out");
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
  /// Moves everything into the target. Throws ConfigError if a destination is in the way
  /// (nothing is moved then) and RunFailure if the file system fails midway.
  void commit();

 private:
  OutputFolder() = default;
  std::string target_, staging_, option_;
  bool keep_plot_data_ = false;
  SeriesFormat format_ = SeriesFormat::kCsv;
  bool committed_ = false;
  std::vector<std::string> created_parents_;  ///< folders open() created, deepest first
};

/// Intermediate plot files that stay only with --keep-plot-data.
bool is_plot_scratch(const std::string& filename);

}  // namespace rehab::io
