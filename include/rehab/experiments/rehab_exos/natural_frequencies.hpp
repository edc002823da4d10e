// The Rehab-Exos joints' natural frequencies (Rehab-Exos sec. III-A1, Table V, Fig. 6) and the
// torque sensor's stiffness from its spoke geometry (sec. II-B, eq. 1-2, Table I).
//
// The test rig, as the paper's: the arm held at a reference pose (the arm forward, the elbow
// bent), one joint at a time driven by a logarithmic chirp of motor torque while its sensor
// torque is recorded; the natural frequency is the peak of the measured frequency response
// |tau_s / tau_m| (the Bode magnitude of Fig. 6). The bench clamps the other joints' links
// (SimulatedRobot::clamp_link: a single joint on the rig, as the paper measured it) and a
// motor-side PD holds the pose: stiff on the joints not under test, weak (1 Hz) on the one under
// test, so that it does not drift and barely shifts its mode. The response is the sensor's raw
// reading (quantized, noisy, with crosstalk), as on the bench; H(f) = Y(f) / U(f) from the record's
// Fourier sums on a 0.05 Hz grid, the peak refined by a parabola through the three highest points.
//
// Closed form beside it (Table V's own): a two-mass joint, omega_n = sqrt(k_t / I_i),
// 1 / I_i = 1 / I_l + 1 / I_m, with I_l the link inertia the joint sees at the pose (the
// controller's model, M(q)_ii) and I_m the reflected motor inertia.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct JointFrequency {
  std::string name;
  int joint = 0;
  double hz = 0.0;                 ///< measured: the peak of |tau_s / tau_m| [Hz]
  double paper_hz = 0.0;           ///< Table V [Hz]
  double closed_form_hz = 0.0;     ///< sqrt(k_t / I_i) / 2 pi with the model's I_l [Hz]
  double link_inertia_kgm2 = 0.0;  ///< the model's M(q)_ii at the pose [kg m^2]
  double paper_link_inertia_kgm2 = 0.0;
  double peak_gain = 0.0;          ///< |tau_s / tau_m| at the peak [-]
  std::vector<double> f_hz, gain;  ///< the measured frequency response (for the plot)
};

/// The torque sensor's axial stiffness from eq. (1)-(2) and the series stiffness the plant uses.
struct SensorStiffness {
  double from_geometry_nm_per_rad = 0.0;  ///< eq. (1) with Table I's dimensions
  double paper_nm_per_rad = 30000.0;      ///< sec. II-B's stated value
  double q = 0.0;                         ///< Q of eq. (2)
  double series_nm_per_rad = 0.0;         ///< k_t, the joint's overall stiffness (plant default)
  /// The Harmonic Drive's stiffness that k_t implies in series with the paper's sensor:
  /// 1 / (1 / k_t - 1 / k_s).
  double implied_harmonic_drive_nm_per_rad = 0.0;
};

struct NaturalFrequencies {
  std::vector<JointFrequency> joints;
  SensorStiffness sensor;
  std::vector<double> pose_rad;
};

/// Eq. (1)-(2): k_s = E a^4 (r + L (1 - Q)) / (3 L^2 (1/2 - Q)), Q = (3 r + L) / (6 r + 3 L);
/// SI units. Throws std::invalid_argument for non-positive dimensions.
double spoke_sensor_stiffness(double youngs_modulus_pa, double beam_side_m, double inner_radius_m,
                              double beam_length_m, double* q_out = nullptr);

/// The rig on the unit `seed` draws. ConfigError when the device lacks elastic joints or the
/// experiment's keys.
NaturalFrequencies run_natural_frequencies(const model::Device& dev, uint64_t seed);
nlohmann::ordered_json natural_frequencies_json(const NaturalFrequencies& r);
/// Fig. 6: the measured Bode magnitudes with the peaks and Table V's frequencies marked.
void plot_natural_frequencies(const NaturalFrequencies& r, const std::string& png,
                              const std::string& work_dir);

}  // namespace rehab::experiments
