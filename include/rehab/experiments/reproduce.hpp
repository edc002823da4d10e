// `rehab reproduce`: runs every implemented experiment of the reference papers on the simulated
// devices and writes RESULTS.md (our figures beside the paper's, per table) with the plots under
// fig/. It grows with each implemented paper section.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace rehab::experiments {

/// What every section of RESULTS.md writes into.
struct ReproduceContext {
  std::string out;   ///< output folder
  std::string fig;   ///< OUT/fig: the PNGs RESULTS.md links as fig/NAME.png
  std::string work;  ///< OUT/work: scratch files (plot data, scripts)
  uint64_t seed = 1;
  uint64_t sweep_seeds = 50;        ///< units of the robustness table (0: no table)
  int sweep_jobs = 1;               ///< child processes at a time for it
  std::string exe;                  ///< the rehab binary the robustness runs start
  std::string nominal_calibration;  ///< the nominal unit's calibration.json (clock section)
  int exos_people = 10;             ///< Rehab-Exos transparency: simulated people (Table VI: 10)
  int exos_circles = 10;            ///< ... and circles each (10)
  std::ostringstream md;            ///< RESULTS.md text
  nlohmann::ordered_json summary;   ///< headline figures (reproduce --json)
};

/// One section per paper part, each in its own source file, run in this order.
void reproduce_zollo_design(ReproduceContext& ctx);  // Zollo 2011 sec. 3 (ellipses)
void reproduce_zollo_clock(ReproduceContext& ctx);   // Zollo 2011 Table 1 (clock)
// Zollo 2011 sec. 4, 6.1-6.2: eq. (11), (16), (22), Tables 2-3, Fig. 7, 8, 10
void reproduce_zollo_calibration(ReproduceContext& ctx);
// Ugurlu 2015 (TTI-Exo): eq. (9)-(10), Fig. 5, 6, 11, 12, 13 (reproduce_ugurlu.cpp)
void reproduce_ugurlu(ReproduceContext& ctx);
// Fortineau 2020 (ball bouncing): Table I, sec. V-B, Fig. 4a-7 (fortineau/reproduce_fortineau.cpp)
void reproduce_fortineau(ReproduceContext& ctx);
// Rehab-Exos: Table V, sec. II-B, Fig. 10, Table VI-VIII, Fig. 13, 16
// (rehab_exos/reproduce_rehab_exos.cpp)
void reproduce_rehab_exos(ReproduceContext& ctx);
// Every headline over ctx.sweep_seeds drawn units, as `rehab sweep` runs them
// (reproduce_robustness.cpp)
void reproduce_robustness(ReproduceContext& ctx);

/// How `reproduce` runs the robustness table.
struct RobustnessOptions {
  uint64_t units = 50;  ///< drawn units (0: no table)
  int jobs = 1;         ///< child processes at a time
  std::string exe;      ///< the rehab binary (core::rehab_executable() from the CLI)
};

/// The size of the slowest section (Rehab-Exos transparency, about 2.5 min at 10 x 10).
struct ReproduceScale {
  int exos_people = 10;
  int exos_circles = 10;
};

/// How `reproduce` runs the paper sections (every section but the robustness table).
struct SectionOptions {
  /// 1: one after another in this process; more: that many child processes at a time, each
  /// `exe reproduce --section NAME`, merged in RESULTS.md order (the same bytes either way).
  int jobs = 1;
  std::string exe;              ///< the rehab binary the children run (jobs > 1)
  bool keep_plot_data = false;  ///< the children keep their .gp/.dat too (--keep-plot-data)
};

/// Writes OUT/RESULTS.md and OUT/fig/*.png; returns the headline figures as JSON.
/// `shown_out` is the folder name printed in RESULTS.md (the files go to `out_dir`, a staging
/// folder); empty: `out_dir`. The robustness table runs after every paper section: it needs the
/// clock section's nominal calibration, and it keeps `robustness.jobs` children busy itself.
nlohmann::ordered_json reproduce(const std::string& out_dir, uint64_t seed,
                                 const std::string& shown_out = "",
                                 const RobustnessOptions& robustness = {0, 1, ""},
                                 const ReproduceScale& scale = {},
                                 const SectionOptions& sections = {});

/// The paper sections' names in RESULTS.md order (`rehab reproduce --section NAME`).
std::vector<std::string> section_names();

/// Runs the paper section `name` alone into `out_dir` (its figures in fig/, scratch in work/,
/// any record it keeps where the full run keeps it) and writes `out_dir`/section.json: its
/// markdown, its summary entries and the files later sections read (`nominal_calibration`,
/// relative to `out_dir`). Throws ConfigError for an unknown name.
void reproduce_section(const std::string& name, const std::string& out_dir, uint64_t seed,
                       const ReproduceScale& scale = {});

/// The fragment file reproduce_section leaves in its folder.
inline constexpr const char* kSectionFragment = "section.json";

/// Fixed-point number for tables.
std::string fixed(double v, int precision = 4);

}  // namespace rehab::experiments
