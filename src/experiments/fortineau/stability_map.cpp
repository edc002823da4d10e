#include "rehab/experiments/fortineau/stability_map.hpp"

#include <cmath>
#include <sstream>

#include "rehab/estimation/butterworth.hpp"
#include "rehab/experiments/fortineau/bounce.hpp"
#include "rehab/io/output.hpp"

namespace rehab::experiments {
namespace {

constexpr double kDuration = 5.0;        ///< [s] one test
constexpr double kPulseAt = 3.0;         ///< [s]
constexpr double kHighPassHz = 3.0;      ///< above the rhythm
constexpr double kSmoothHz = 20.0;       ///< noise low-pass of the response
constexpr double kResponseWindow = 2.0;  ///< [s] after the pulse
constexpr double kNoiseRms = 0.3;        ///< [N] extrema below this are noise
constexpr double kSustainedRms = 1.5;    ///< [N] before the pulse: a limit cycle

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
  c.completed = s.completed && base.completed;
  if (!c.completed || s.perturbation_t.empty() || s.t.size() != base.t.size()) {
    c.category = "unstable";
    c.decay_ratio = std::nan("");
    return c;
  }
  // A spontaneous oscillation of the loop without any pulse: the force above the rhythm.
  const estimation::ButterworthLowPass lp(4, kHighPassHz, dev.config.control_period_s);
  const auto low = estimation::filtfilt(lp, base.force_z);
  std::vector<double> high(base.force_z.size()), response(s.force_z.size());
  for (size_t k = 0; k < high.size(); ++k) high[k] = base.force_z[k] - low[k];
  for (size_t k = 0; k < response.size(); ++k) response[k] = s.force_z[k] - base.force_z[k];
  const double tp = s.perturbation_t.front();
  const double te = tp + dev.params.positive("exercise.bounce.perturbation.duration_s");
  c.rms_before_n = rms(base.t, high, tp - 1.0, tp + 1.5);
  // The response's oscillation: its extrema after the pulse (noise taken out by a zero-phase
  // 20 Hz low-pass); the largest one, then the next of opposite sign: their ratio d is the
  // half-cycle decay, exp(-pi zeta / sqrt(1 - zeta^2)) for a damped oscillation.
  const estimation::ButterworthLowPass smooth(4, kSmoothHz, dev.config.control_period_s);
  const auto r = estimation::filtfilt(smooth, response);
  size_t k0 = 0;
  while (k0 < s.t.size() && s.t[k0] < te) ++k0;
  const size_t k1 = std::min(
      s.t.size(),
      k0 + static_cast<size_t>(std::lround(kResponseWindow / dev.config.control_period_s)));
  size_t kmax = k0;
  for (size_t k = k0; k < k1; ++k)
    if (std::abs(r[k]) > std::abs(r[kmax])) kmax = k;
  c.peak_response_n = k1 > k0 ? std::abs(r[kmax]) : 0.0;
  // The alternating extrema from the largest on (up to four half cycles, each above the noise):
  // d is their mean half-cycle ratio, (|p_n| / |p_1|)^(1 / (n - 1)).
  double first = std::abs(r[kmax]), last = first, sign = r[kmax];
  int extrema = 1;
  for (size_t k = kmax + 1; k + 1 < k1 && extrema < 5; ++k) {
    const bool extremum = (r[k] - r[k - 1]) * (r[k + 1] - r[k]) <= 0.0;
    if (!extremum || r[k] * sign >= 0.0) continue;
    if (std::abs(r[k]) < kNoiseRms) break;
    last = std::abs(r[k]);
    sign = r[k];
    ++extrema;
  }
  const double opposite = extrema >= 2 ? last : 0.0;
  c.decay_ratio = extrema >= 2 ? std::pow(last / first, 1.0 / (extrema - 1)) : 0.0;
  const double l = -std::log(std::max(c.decay_ratio, 1e-12));
  c.damping_ratio = c.decay_ratio > 0.0 ? l / std::sqrt(kPi * kPi + l * l) : 1.0;
  if (c.rms_before_n > kSustainedRms || c.decay_ratio >= 1.0)
    c.category = "unstable";
  else if (c.peak_response_n < kNoiseRms || opposite < kNoiseRms)
    c.category = "well-damped";  // no oscillation above the noise
  else if (c.damping_ratio < 0.1)
    c.category = "critical";
  else if (c.damping_ratio < 0.3)
    c.category = "badly-damped";
  else
    c.category = "well-damped";
  return c;
}

StabilityMap run_stability_map(const model::Device& dev, uint64_t seed,
                               std::vector<double> kp_values, std::vector<double> ki_values) {
  StabilityMap m;
  if (kp_values.empty())
    kp_values = {0.001, 0.0025, 0.004, 0.006, 0.008, 0.01, 0.0125, 0.015, 0.02};
  if (ki_values.empty()) ki_values = {0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3};
  m.kp_values = kp_values;
  m.ki_values = ki_values;
  for (double kp : kp_values)
    for (double ki : ki_values) {
      m.nominal.push_back(classify_stability(dev, seed, kp, ki, false));
      m.co_contracted.push_back(classify_stability(dev, seed, kp, ki, true));
    }
  m.default_kp = dev.params.non_negative("controller.admittance.kp_m_per_ns");
  m.default_ki = dev.params.non_negative("controller.admittance.ki_m_per_ns2");
  m.default_nominal = classify_stability(dev, seed, m.default_kp, m.default_ki, false).category;
  m.default_co_contracted =
      classify_stability(dev, seed, m.default_kp, m.default_ki, true).category;
  return m;
}

nlohmann::ordered_json stability_map_json(const StabilityMap& m) {
  auto cells = [](const std::vector<StabilityCell>& v) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const auto& c : v)
      a.push_back(
          {{"kp", c.kp},
           {"ki", c.ki},
           {"category", c.category},
           {"decay_ratio", std::isfinite(c.decay_ratio) ? nlohmann::ordered_json(c.decay_ratio)
                                                        : nlohmann::ordered_json()},
           {"damping_ratio", c.damping_ratio},
           {"peak_response_n", c.peak_response_n},
           {"rms_before_n", c.rms_before_n},
           {"completed", c.completed}});
    return a;
  };
  nlohmann::ordered_json j;
  j["nominal"] = cells(m.nominal);
  j["co-contracted"] = cells(m.co_contracted);
  j["default"] = {{"kp", m.default_kp},
                  {"ki", m.default_ki},
                  {"nominal", m.default_nominal},
                  {"co-contracted", m.default_co_contracted}};
  j["units"] = {{"kp", "(m/s)/N"}, {"ki", "(m/s)/(N s)"}};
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
       "device default'\nset grid\nset xlabel 'Kp [(m/s)/N]'\nset ylabel 'Ki [(m/s)/(N s)]'\n"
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
