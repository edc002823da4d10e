// Run outputs under --out DIR: the time series (CSV with a header naming each signal and its
// unit), a metadata JSON (device, every parameter, seed, version, command line) and gnuplot PNGs.
// Every file is written to a temporary name and renamed into place, so a failed run leaves no
// half-written file behind.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/core/trial_log.hpp"
#include "rehab/model/device.hpp"

namespace rehab::io {

/// Creates DIR (and parents). Throws ConfigError naming --out if it cannot.
void ensure_dir(const std::string& dir);
/// Writes `content` to `path` atomically (temp file + rename). Throws RunFailure.
void write_file_atomic(const std::string& path, const std::string& content);
/// Renames the finished temporary file `tmp` to `path` (the last step of an atomic write);
/// removes `tmp` and throws RunFailure if it cannot.
void move_into_place(const std::string& tmp, const std::string& path);
/// CSV of a log; header cells read `name [unit]`.
void write_csv(const core::TrialLog& log, const std::string& path);
/// MATLAB MAT file (version 5, zlib-compressed) of a log, written atomically: one double column
/// vector per column under its name made a MATLAB identifier (mat_variable_names), plus
/// `units` (a struct: variable name -> unit text) and `columns` (a cell of the original
/// `name [unit]` headers, in column order). `load(path)` in MATLAB gives the columns. Throws
/// RunFailure.
void write_mat(const core::TrialLog& log, const std::string& path);
/// The MAT variable names of a log's columns: characters other than letters, digits and '_'
/// become '_', a name not starting with a letter gets an 'x' in front, names are cut to 63
/// characters, and a name already taken (or `units`, `columns`) gets _2, _3, ... Names that are
/// identifiers already (all of rehab's) stay as they are.
std::vector<std::string> mat_variable_names(const core::TrialLog& log);
/// Metadata of a run.
nlohmann::ordered_json run_metadata(const model::Device& dev, uint64_t seed,
                                    const std::string& command);
/// Version string of this build.
std::string version();

/// A gnuplot string literal of `text` (single quotes, ' doubled): gnuplot does no backquote
/// command substitution inside single quotes, so any path is safe in a script.
std::string gp(const std::string& text);

/// Runs gnuplot on `script` (which must `set output` itself). Throws RunFailure on failure.
void run_gnuplot(const std::string& script, const std::string& script_path);

}  // namespace rehab::io
