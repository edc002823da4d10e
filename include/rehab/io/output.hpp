// Run outputs under --out DIR: the time series (CSV with a header naming each signal and its
// unit), a metadata JSON (device, every parameter, seed, version, command line) and gnuplot PNGs.
// Every file is written to a temporary name and renamed into place, so a failed run leaves no
// half-written file behind.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "rehab/core/trial_log.hpp"
#include "rehab/model/device.hpp"

namespace rehab::io {

/// Creates DIR (and parents). Throws ConfigError naming --out if it cannot.
void ensure_dir(const std::string& dir);
/// Writes `content` to `path` atomically (temp file + rename). Throws RunFailure.
void write_file_atomic(const std::string& path, const std::string& content);
/// CSV of a log; header cells read `name [unit]`.
void write_csv(const core::TrialLog& log, const std::string& path);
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
