// The stability map of the admittance gains (Fortineau 2020 sec. IV-B, Fig. 4): for each (Kp, Ki)
// of a grid the person moves the handle in rhythm (no ball) at nominal and at high
// co-contraction; one 4 N perturbation at t = 3 s excites the closed loop, and its response is
// sorted into the paper's four categories by a criterion of ours (the paper sorted by feel and by
// eye, Fig. 4b). The session runs twice, with and without the pulse: the simulation is
// deterministic (same unit, person, noise), so the difference of the two runs is the loop's
// response to the pulse alone. That response has two modes, each read by the matrix pencil
// method (identification/damped_modes.hpp) from the end of the pulse on:
//   - slow: the handle's motion (the admittance against the arm's stiffness, 1-3 Hz), from the
//     handle height (20 Hz zero-phase low-pass, 1.9 s at 100 Hz, order 4, 0.3-8 Hz, >= 0.2 mm);
//   - fast: the force's ringing (the hand's mass against the velocity loop and the 30 Hz F/T
//     filter, 20-30 Hz), from the F/T force (8-80 Hz zero-phase band, 0.5 s at 500 Hz, order 6,
//     >= 1 N). A 20 Hz smoother of the force, as an earlier reading used, hides it.
// Of each the least damped mode in its band above its floor counts (none: zeta 1); zeta is the
// smaller of the two.
// E0 is the RMS of the run without pulse above 3 Hz (the force minus its zero-phase 4th-order
// Butterworth low-pass):
//   - unstable:     a safety stop in either run, zeta <= 0 (growing), or a sustained
//                   oscillation without any pulse (E0 > 1.5 N);
//   - critical:     zeta < 0.1 (each half cycle keeps more than 73 %);
//   - badly damped: zeta < 0.3 (more than 37 %);
//   - well damped:  zeta >= 0.3.
// Over several persons (seeds seed, seed + 1, ...: each its own unit, person and noise) a cell
// takes the worst person's category and modes: the gains must suit every participant (sec.
// IV-B: "robust enough to remain stable when in contact with a large range of stiffnesses").
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct StabilityCell {
  double kp = 0.0, ki = 0.0;
  std::string category;        ///< unstable, critical, badly-damped, well-damped
  double damping_ratio = 1.0;  ///< the smaller of the two modes' zeta
  double slow_frequency_hz = 0.0, slow_damping_ratio = 1.0, slow_amplitude_mm = 0.0;
  double fast_frequency_hz = 0.0, fast_damping_ratio = 1.0, fast_amplitude_n = 0.0;
  double peak_response_mm = 0.0;  ///< the handle height's largest deviation [mm]
  double peak_response_n = 0.0;   ///< the F/T force's largest deviation [N]
  double rms_before_n = 0.0;      ///< E0 [N]
  bool completed = true;
  uint64_t seed = 0;  ///< the person (seed) whose response this is: over several, the worst
  /// How many of the persons fell in each category: unstable, critical, badly-damped,
  /// well-damped.
  std::array<int, 4> category_counts{};
};

/// 0 unstable, 1 critical, 2 badly-damped, 3 well-damped (worse is lower).
int category_rank(const std::string& category);

struct StabilityMap {
  std::vector<double> kp_values, ki_values;
  std::vector<StabilityCell> nominal, co_contracted;
  double default_kp = 0.0, default_ki = 0.0;
  std::string default_nominal, default_co_contracted;  ///< categories of the device's gains
  int persons = 1;                                     ///< seeds per cell, the worst counts
};

/// The grid Kp in [0.001, 0.02] (m/s)/N and Ki in [0.02, 0.3] (m/s)/(N s) (Fig. 4a's axes) unless
/// given; the same persons (seeds seed .. seed + persons - 1) in both conditions, each cell the
/// worst of them. Throws std::invalid_argument for persons < 1.
StabilityMap run_stability_map(const model::Device& dev, uint64_t seed,
                               std::vector<double> kp_values = {},
                               std::vector<double> ki_values = {}, int persons = 1);
/// The worst of `persons` persons from `seed` on (category, then zeta), with the counts.
StabilityCell classify_stability_worst(const model::Device& dev, uint64_t seed, int persons,
                                       double kp, double ki, bool co_contracted);
StabilityCell classify_stability(const model::Device& dev, uint64_t seed, double kp, double ki,
                                 bool co_contracted);
nlohmann::ordered_json stability_map_json(const StabilityMap& m);
void plot_stability_map(const StabilityMap& m, const std::string& png, const std::string& work_dir);

}  // namespace rehab::experiments
