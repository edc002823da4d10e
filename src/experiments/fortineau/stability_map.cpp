#include "rehab/experiments/fortineau/stability_map.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "rehab/estimation/butterworth.hpp"
#include "rehab/experiments/fortineau/bounce.hpp"
#include "rehab/identification/damped_modes.hpp"
#include "rehab/io/output.hpp"

namespace rehab::experiments {
namespace {

constexpr double kDuration = 5.0;      ///< [s] one test
constexpr double kPulseAt = 3.0;       ///< [s]
constexpr double kHighPassHz = 3.0;    ///< above the rhythm (E0)
constexpr double kSmoothHz = 20.0;     ///< noise low-pass of the handle's height
constexpr double kSustainedRms = 1.5;  ///< [N] before the pulse: a limit cycle
// The slow mode (the handle's motion): 1.9 s of the height at 100 Hz, a 4th-order model (two
// pairs), oscillations between 0.3 and 8 Hz, 0.2 mm and larger.
constexpr double kSlowWindow = 1.9;  ///< [s]
constexpr int kSlowDecimation = 10;
constexpr int kSlowOrder = 4;
constexpr double kSlowBand[2] = {0.3, 8.0};  ///< [Hz]
constexpr double kSlowFloorM = 2e-4;         ///< [m]
// The fast mode (the force's ringing): 0.5 s of the 8-80 Hz force at 500 Hz, a 6th-order model,
// 1 N and larger.
constexpr double kFastWindow = 0.5;  ///< [s]
constexpr int kFastDecimation = 2;
constexpr int kFastOrder = 6;
constexpr double kFastBand[2] = {8.0, 80.0};  ///< [Hz]
constexpr double kFastFloorN = 1.0;           ///< [N]

/// `seconds` of x from k0 on, every `decimation`-th sample.
std::vector<double> window(const std::vector<double>& x, size_t k0, double seconds, double dt,
                           int decimation) {
  std::vector<double> w;
  const size_t n = static_cast<size_t>(std::lround(seconds / dt));
  for (size_t k = k0; k < std::min(x.size(), k0 + n); k += decimation) w.push_back(x[k]);
  return w;
}

/// The least damped oscillatory mode inside `band` with an amplitude above `floor` (a large
/// overdamped drift must not hide a ringing one); a mode of zeta 1 (nothing to damp) when there
/// is none.
identification::DampedMode least_damped_mode(const std::vector<double>& x, double dt, int order,
                                             const double (&band)[2], double floor) {
  identification::DampedMode worst;
  if (x.size() < static_cast<size_t>(3 * order)) return worst;
  for (const auto& m : identification::fit_damped_modes(x, dt, order))
    if (m.frequency_hz >= band[0] && m.frequency_hz <= band[1] && m.amplitude >= floor &&
        m.damping_ratio < worst.damping_ratio)
      worst = m;
  return worst;
}

double rms(const std::vector<double>& t, const std::vector<double>& x, double t0, double t1) {
  double s = 0.0;
  int n = 0;
  for (size_t k = 0; k < t.size(); ++k)
    if (t[k] >= t0 && t[k] < t1) {
      s += x[k] * x[k];
      ++n;
    }
  return n > 0 ? std::sqrt(s / n) : 0.0;
}

}  // namespace

StabilityCell classify_stability(const model::Device& dev, uint64_t seed, double kp, double ki,
                                 bool co_contracted) {
  SessionOptions o;
  o.duration_s = kDuration;
  o.co_contracted = co_contracted;
  o.command = "stability-map";
  o.ball = false;
  o.rhythm = true;  // moving in rhythm, as the paper's testers did
  o.kp = kp;
  o.ki = ki;
  // The same session with and without the pulse: the simulation is deterministic (the same
  // unit, person and noise draws), so their difference is the closed loop's response to the
  // pulse alone, the person's rhythm taken out exactly.
  o.perturb = false;
  const auto base = run_session(dev, seed, o);
  o.perturb = true;
  o.single_perturbation_at_s = kPulseAt;
  const auto s = run_session(dev, seed, o);
  StabilityCell c;
  c.kp = kp;
  c.ki = ki;
  c.seed = seed;
  c.category_counts.fill(0);
  c.completed = s.completed && base.completed;
  if (!c.completed || s.perturbation_t.empty() || s.t.size() != base.t.size()) {
    c.category = "unstable";
    c.damping_ratio = std::nan("");
    c.category_counts[0] = 1;
    return c;
  }
  // A spontaneous oscillation of the loop without any pulse: the force above the rhythm.
  const double dt = dev.config.control_period_s;
  const estimation::ButterworthLowPass lp(4, kHighPassHz, dt);
  const auto low = estimation::filtfilt(lp, base.force_z);
  std::vector<double> high(base.force_z.size());
  for (size_t k = 0; k < high.size(); ++k) high[k] = base.force_z[k] - low[k];
  const double tp = s.perturbation_t.front();
  const double te = tp + dev.params.positive("exercise.bounce.perturbation.duration_s");
  c.rms_before_n = rms(base.t, high, tp - 1.0, tp + 1.5);
  size_t k0 = 0;
  while (k0 < s.t.size() && s.t[k0] < te) ++k0;

  // The slow mode: the handle's height (the paddle over its scale), difference of the two runs,
  // zero-phase low-passed at 20 Hz and decimated to 100 Hz.
  std::vector<double> height(s.paddle.size());
  for (size_t k = 0; k < height.size(); ++k)
    height[k] = (s.paddle[k] - base.paddle[k]) / s.paddle_scale;
  const auto height_smooth =
      estimation::filtfilt(estimation::ButterworthLowPass(4, kSmoothHz, dt), height);
  const auto slow = least_damped_mode(window(height_smooth, k0, kSlowWindow, dt, kSlowDecimation),
                                      dt * kSlowDecimation, kSlowOrder, kSlowBand, kSlowFloorM);
  // The fast mode: the F/T force difference above 8 Hz (minus its zero-phase low-pass), below
  // 80 Hz, decimated to 500 Hz.
  std::vector<double> response(s.force_z.size());
  for (size_t k = 0; k < response.size(); ++k) response[k] = s.force_z[k] - base.force_z[k];
  const auto response_low =
      estimation::filtfilt(estimation::ButterworthLowPass(4, kFastBand[0], dt), response);
  for (size_t k = 0; k < response.size(); ++k) response[k] -= response_low[k];
  const auto response_band =
      estimation::filtfilt(estimation::ButterworthLowPass(4, kFastBand[1], dt), response);
  const auto fast = least_damped_mode(window(response_band, k0, kFastWindow, dt, kFastDecimation),
                                      dt * kFastDecimation, kFastOrder, kFastBand, kFastFloorN);

  double peak_height = 0.0, peak_force = 0.0;
  const size_t k1 = std::min(s.t.size(), k0 + static_cast<size_t>(std::lround(kSlowWindow / dt)));
  for (size_t k = k0; k < k1; ++k) {
    peak_height = std::max(peak_height, std::abs(height_smooth[k]));
    peak_force = std::max(peak_force, std::abs(s.force_z[k] - base.force_z[k]));
  }
  c.peak_response_mm = 1e3 * peak_height;
  c.peak_response_n = peak_force;
  c.slow_frequency_hz = slow.frequency_hz;
  c.slow_damping_ratio = slow.damping_ratio;
  c.slow_amplitude_mm = 1e3 * slow.amplitude;
  c.fast_frequency_hz = fast.frequency_hz;
  c.fast_damping_ratio = fast.damping_ratio;
  c.fast_amplitude_n = fast.amplitude;
  c.damping_ratio = std::min(slow.damping_ratio, fast.damping_ratio);
  if (!std::isfinite(c.damping_ratio) || !std::isfinite(c.rms_before_n) ||
      c.rms_before_n > kSustainedRms || c.damping_ratio <= 0.0)
    c.category = "unstable";
  else if (c.damping_ratio < 0.1)
    c.category = "critical";
  else if (c.damping_ratio < 0.3)
    c.category = "badly-damped";
  else
    c.category = "well-damped";
  c.category_counts[static_cast<size_t>(category_rank(c.category))] = 1;
  return c;
}

int category_rank(const std::string& category) {
  return category == "unstable"       ? 0
         : category == "critical"     ? 1
         : category == "badly-damped" ? 2
                                      : 3;
}

StabilityCell classify_stability_worst(const model::Device& dev, uint64_t seed, int persons,
                                       double kp, double ki, bool co_contracted) {
  if (persons < 1) throw std::invalid_argument("stability map: persons must be at least 1");
  // Worse category first; within one, the smaller zeta (NaN, a run that stopped, is worst).
  const auto key = [](const StabilityCell& x) {
    return std::make_pair(category_rank(x.category),
                          std::isfinite(x.damping_ratio) ? x.damping_ratio : -1e9);
  };
  StabilityCell worst;
  std::array<int, 4> counts{};
  for (int p = 0; p < persons; ++p) {
    StabilityCell c =
        classify_stability(dev, seed + static_cast<uint64_t>(p), kp, ki, co_contracted);
    ++counts[static_cast<size_t>(category_rank(c.category))];
    if (p == 0 || key(c) < key(worst)) worst = c;
  }
  worst.category_counts = counts;
  return worst;
}

StabilityMap run_stability_map(const model::Device& dev, uint64_t seed,
                               std::vector<double> kp_values, std::vector<double> ki_values,
                               int persons) {
  StabilityMap m;
  m.persons = persons;
  if (kp_values.empty())
    kp_values = {0.001, 0.0025, 0.004, 0.006, 0.008, 0.01, 0.0125, 0.015, 0.02};
  if (ki_values.empty()) ki_values = {0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3};
  m.kp_values = kp_values;
  m.ki_values = ki_values;
  for (double kp : kp_values)
    for (double ki : ki_values) {
      m.nominal.push_back(classify_stability_worst(dev, seed, persons, kp, ki, false));
      m.co_contracted.push_back(classify_stability_worst(dev, seed, persons, kp, ki, true));
    }
  m.default_kp = dev.params.non_negative("controller.admittance.kp_m_per_ns");
  m.default_ki = dev.params.non_negative("controller.admittance.ki_m_per_ns2");
  // The device's gains: their grid cell when they lie on the grid (the runs are deterministic),
  // else runs of their own.
  for (size_t k = 0; k < m.nominal.size(); ++k)
    if (m.nominal[k].kp == m.default_kp && m.nominal[k].ki == m.default_ki) {
      m.default_nominal = m.nominal[k].category;
      m.default_co_contracted = m.co_contracted[k].category;
      return m;
    }
  m.default_nominal =
      classify_stability_worst(dev, seed, persons, m.default_kp, m.default_ki, false).category;
  m.default_co_contracted =
      classify_stability_worst(dev, seed, persons, m.default_kp, m.default_ki, true).category;
  return m;
}

nlohmann::ordered_json stability_map_json(const StabilityMap& m) {
  auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
  };
  auto cells = [&](const std::vector<StabilityCell>& v) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const auto& c : v)
      a.push_back({{"kp", c.kp},
                   {"ki", c.ki},
                   {"category", c.category},
                   {"damping_ratio", finite_or_null(c.damping_ratio)},
                   {"slow_frequency_hz", c.slow_frequency_hz},
                   {"slow_damping_ratio", finite_or_null(c.slow_damping_ratio)},
                   {"slow_amplitude_mm", c.slow_amplitude_mm},
                   {"fast_frequency_hz", c.fast_frequency_hz},
                   {"fast_damping_ratio", finite_or_null(c.fast_damping_ratio)},
                   {"fast_amplitude_n", c.fast_amplitude_n},
                   {"peak_response_mm", c.peak_response_mm},
                   {"peak_response_n", c.peak_response_n},
                   {"rms_before_n", c.rms_before_n},
                   {"completed", c.completed},
                   {"seed", c.seed},
                   {"persons_by_category",
                    {{"unstable", c.category_counts[0]},
                     {"critical", c.category_counts[1]},
                     {"badly-damped", c.category_counts[2]},
                     {"well-damped", c.category_counts[3]}}}});
    return a;
  };
  // The paper's finding (sec. IV-B): the comfortable (well-damped) set at high co-contraction
  // lies inside the nominal one. Empty sets are reported as such, not as a nesting.
  int well_nominal = 0, well_co = 0, well_co_outside = 0;
  for (size_t k = 0; k < m.nominal.size(); ++k) {
    const bool wn = m.nominal[k].category == "well-damped";
    const bool wc = m.co_contracted[k].category == "well-damped";
    well_nominal += wn;
    well_co += wc;
    well_co_outside += wc && !wn;
  }
  nlohmann::ordered_json j;
  j["persons"] = m.persons;
  j["well_damped_cells"] = {{"nominal", well_nominal},
                            {"co-contracted", well_co},
                            {"co-contracted_only", well_co_outside},
                            {"nested", well_co > 0 && well_co_outside == 0}};
  j["nominal"] = cells(m.nominal);
  j["co-contracted"] = cells(m.co_contracted);
  j["default"] = {{"kp", m.default_kp},
                  {"ki", m.default_ki},
                  {"nominal", m.default_nominal},
                  {"co-contracted", m.default_co_contracted}};
  j["units"] = {
      {"kp", "(m/s)/N"},          {"ki", "(m/s)/(N s)"},
      {"frequency", "Hz"},        {"amplitude", "mm (slow, handle height), N (fast, F/T force)"},
      {"peak_response_mm", "mm"}, {"peak_response_n", "N"},
      {"rms_before_n", "N"}};
  return j;
}

void plot_stability_map(const StabilityMap& m, const std::string& png,
                        const std::string& work_dir) {
  auto code = [](const std::string& c) {
    return c == "unstable" ? 1 : c == "critical" ? 2 : c == "badly-damped" ? 3 : 4;
  };
  std::ostringstream d;
  for (size_t k = 0; k < m.nominal.size(); ++k)
    d << m.nominal[k].kp << " " << m.nominal[k].ki << " " << code(m.nominal[k].category) << " "
      << code(m.co_contracted[k].category) << "\n";
  const std::string dat = work_dir + "/stability_map.dat";
  io::write_file_atomic(dat, d.str());
  std::ostringstream g;
  g << "set terminal pngcairo size 1300,550 font 'Sans,10'\nset output " << io::gp(png)
    << "\nset multiplot layout 1,2 title 'Stability map of the admittance gains (Fortineau Fig. "
       "4a): (i) unstable, (ii) critical, (iii) badly damped, (iv) well damped; star: the "
       "device default"
    << (m.persons > 1 ? "; each cell the worst of " + std::to_string(m.persons) + " persons"
                      : std::string())
    << "'\nset grid\nset xlabel 'Kp [(m/s)/N]'\nset ylabel 'Ki [(m/s)/(N s)]'\n"
       "set xrange [0:0.021]\nset yrange [0:0.32]\nset key outside right\n";
  for (int col : {3, 4}) {
    g << "set title '" << (col == 3 ? "nominal co-contraction" : "high co-contraction") << "'\n"
      << "plot " << io::gp(dat) << " using 1:($" << col
      << "==1?$2:1/0) with points pt 2 ps 2 lc rgb '#d62728' title '(i) unstable', '' using "
         "1:($"
      << col
      << "==2?$2:1/0) with points pt 9 ps 2 lc rgb '#ff7f0e' title '(ii) critical', '' "
         "using 1:($"
      << col
      << "==3?$2:1/0) with points pt 5 ps 1.6 lc rgb '#bcbd22' title '(iii) badly damped', "
         "'' using 1:($"
      << col << "==4?$2:1/0) with points pt 7 ps 1.6 lc rgb '#2ca02c' title '(iv) well damped', "
      << "'-' using 1:2 with points pt 3 ps 3 lw 2 lc rgb 'black' title 'default'\n"
      << m.default_kp << " " << m.default_ki << "\ne\n";
  }
  g << "unset multiplot\n";
  io::run_gnuplot(g.str(), work_dir + "/stability_map.gp");
}

}  // namespace rehab::experiments
