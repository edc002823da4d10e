// Shared command-line plumbing of the `rehab` subcommands: the common options (--device, --set,
// --seed, --out, --json), device loading with overrides, and output helpers.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::cli {

struct CommonOptions {
  std::string device = "cbm-motus";
  std::vector<std::string> sets;
  uint64_t seed = 1;
  std::string out;
  bool json = false;
  std::string calibration;  ///< --calibration FILE (experiments that use identified values)
};

/// Adds --device, --set, --seed, --out, --json to a subcommand.
void add_common(CLI::App* app, CommonOptions& o);
/// Loads the device with the --set overrides (and `extra` overrides applied after them).
model::Device load(const CommonOptions& o, const std::vector<std::string>& extra = {});
/// Prints exactly one JSON object on stdout.
void print_json(const nlohmann::ordered_json& j);
/// Writes metadata.json under --out (if given) for a run.
void write_metadata(const CommonOptions& o, const model::Device& dev, const std::string& command,
                    const nlohmann::ordered_json& result);
/// "[a, a]" for a scalar applied to every task axis.
std::string repeat_list(double v, int n);

/// Registration of each subcommand (one file each).
void register_devices(CLI::App& app);
void register_params(CLI::App& app);
void register_ellipses(CLI::App& app);
void register_clock(CLI::App& app);
void register_reproduce(CLI::App& app);
void register_passive(CLI::App& app);
void register_active(CLI::App& app);
void register_assist(CLI::App& app);
void register_identify(CLI::App& app);     // cmd_identify.cpp (Zollo calibration)
void register_backdrive(CLI::App& app);    // cmd_backdrive.cpp (Zollo Table 2)
void register_constrained(CLI::App& app);  // cmd_constrained.cpp (Zollo Table 3)

}  // namespace rehab::cli
