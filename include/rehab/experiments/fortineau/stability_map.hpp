// The stability map of the admittance gains (Fortineau 2020 sec. IV-B, Fig. 4): for each (Kp, Ki)
// of a grid the person moves the handle in rhythm (no ball) at nominal and at high
// co-contraction; one 4 N perturbation at t = 3 s excites the closed loop, and the vertical
// force's response is sorted into the paper's four categories by a criterion of ours (the paper
// sorted by feel and by eye, Fig. 4b). The session runs twice, with and without the pulse: the
// simulation is deterministic (same unit, person, noise), so the difference of the two forces is
// the loop's response to the pulse alone. Its oscillation is measured by the half-cycle decay d
// = |second extremum| / |largest extremum| (opposite signs, after the pulse, noise low-passed at
// 20 Hz), zeta = -ln d / sqrt(pi^2 + ln^2 d) for a damped oscillation. E0 is the RMS of the run
// without pulse above 3 Hz (the force minus its zero-phase 4th-order Butterworth low-pass):
//   - unstable:     a safety stop in either run, d >= 1 (growing), or a sustained oscillation
//                   without any pulse (E0 > 1.5 N);
//   - critical:     zeta < 0.1 (each half cycle keeps more than 73 %);
//   - badly damped: zeta < 0.3 (more than 37 %);
//   - well damped:  zeta >= 0.3, or no oscillation above the noise (extrema < 0.3 N).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct StabilityCell {
  double kp = 0.0, ki = 0.0;
  std::string category;          ///< unstable, critical, badly-damped, well-damped
  double decay_ratio = 0.0;      ///< d, the half-cycle decay of the response
  double damping_ratio = 1.0;    ///< zeta from d
  double peak_response_n = 0.0;  ///< the response's largest extremum [N]
  double rms_before_n = 0.0;     ///< E0 [N]
  bool completed = true;
};

struct StabilityMap {
  std::vector<double> kp_values, ki_values;
  std::vector<StabilityCell> nominal, co_contracted;
  double default_kp = 0.0, default_ki = 0.0;
  std::string default_nominal, default_co_contracted;  ///< categories of the device's gains
};

/// The grid Kp in [0.001, 0.02] (m/s)/N and Ki in [0.02, 0.3] (m/s)/(N s) (Fig. 4a's axes) unless
/// given; the same person (seed) in both conditions.
StabilityMap run_stability_map(const model::Device& dev, uint64_t seed,
                               std::vector<double> kp_values = {},
                               std::vector<double> ki_values = {});
StabilityCell classify_stability(const model::Device& dev, uint64_t seed, double kp, double ki,
                                 bool co_contracted);
nlohmann::ordered_json stability_map_json(const StabilityMap& m);
void plot_stability_map(const StabilityMap& m, const std::string& png, const std::string& work_dir);

}  // namespace rehab::experiments
