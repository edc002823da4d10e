// Impedance estimation from force perturbations during a rhythmic movement (Fortineau 2020
// sec. III-C, IV-A, V-B) on an independent synthetic experiment: a hand (K, B, I) around a 1.2 Hz
// virtual trajectory holds the handle of an admittance-controlled robot (a mass with viscous
// damping) that applies +-4 N, 40 ms pulses at pseudo-random instants. Integrated here with RK4
// at 12 kHz (a common multiple of the 1 kHz F/T and the 120 Hz motion capture, so both sample
// the integration grid exactly), sampled with sensor noise, and fed to the estimator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "../test_util.hpp"
#include "rehab/core/random.hpp"
#include "rehab/identification/kbi_estimation.hpp"

namespace id = rehab::identification;
using rehab::kPi;
using rehab::test::near;

namespace {

struct Hand {
  double stiffness_n_per_m, damping_ns_per_m, mass_kg;
};

struct Experiment {
  Hand hand{800.0, 15.0, 1.5};
  double robot_mass_kg = 2.5;
  double robot_damping_ns_per_m = 20.0;
  double rhythm_hz = 1.2;
  double amplitude_m = 0.02;  ///< of the virtual hand trajectory
  double pulse_n = 4.0;
  double pulse_s = 0.04;
  /// The drive's torque loop: the pulse force follows its command with this time constant, so
  /// no F/T sample falls on an ideal step (which would make one sample's acceleration ambiguous).
  double actuator_lag_s = 0.001;
  double duration_s = 480.0;
  double force_noise_n = 0.08;
  double mocap_noise_m = 1e-4;
  uint64_t seed = 1;
};

struct Recording {
  std::vector<double> force_t, force, mocap_t, mocap_z;
  std::vector<double> onsets;  ///< perturbation onsets [s]
};

Recording simulate(const Experiment& e) {
  Recording rec;
  rehab::core::RandomStream schedule(e.seed, 1), force_noise(e.seed, 2), mocap_noise(e.seed, 3);
  // Onsets on the robot's 1 ms control ticks, 1.5-2.5 s apart, random sign.
  std::vector<double> sign;
  for (double t = 2.0 + schedule.uniform(); t < e.duration_s - 1.5; t += 1.5 + schedule.uniform()) {
    rec.onsets.push_back(std::round(t * 1000.0) / 1000.0);
    sign.push_back(schedule.uniform() < 0.5 ? -1.0 : 1.0);
  }
  const Hand& h = e.hand;
  const double w = 2.0 * kPi * e.rhythm_hz, total_mass = e.robot_mass_kg + h.mass_kg;
  constexpr int kRate = 6000, kForceEvery = 6, kMocapEvery = 50, kMocapOffset = 25;
  const double dt = 1.0 / kRate;
  // State: handle position z, velocity zd, pulse force p (on the robot, positive up).
  struct State {
    double z, zd, p;
  };
  struct Virtual {
    double z, zd;  // z_v, zd_v
  };
  auto virtual_at = [&](double t) {
    return Virtual{e.amplitude_m * std::sin(w * t), e.amplitude_m * w * std::cos(w * t)};
  };
  auto spring_damper = [&](const Virtual& v, const State& s) {
    return h.stiffness_n_per_m * (v.z - s.z) + h.damping_ns_per_m * (v.zd - s.zd);
  };
  // (m_r + I) zdd = K (z_v - z) + B (zd_v - zd) - b_r zd + p
  auto acceleration = [&](const Virtual& v, const State& s) {
    return (spring_damper(v, s) - e.robot_damping_ns_per_m * s.zd + s.p) / total_mass;
  };
  auto deriv = [&](const Virtual& v, const State& s, double command) {
    return State{s.zd, acceleration(v, s), (command - s.p) / e.actuator_lag_s};
  };
  auto add = [](const State& a, const State& b, double f) {
    return State{a.z + f * b.z, a.zd + f * b.zd, a.p + f * b.p};
  };
  State s{0.0, e.amplitude_m * w, 0.0};
  size_t pulse = 0;
  const long steps = std::lround(e.duration_s * kRate);
  Virtual v0 = virtual_at(0.0);
  for (long k = 0; k <= steps; ++k) {
    const double t = k * dt;
    while (pulse < rec.onsets.size() && t >= rec.onsets[pulse] + e.pulse_s - 0.5 * dt) ++pulse;
    const double command = pulse < rec.onsets.size() && t >= rec.onsets[pulse] - 0.5 * dt
                               ? sign[pulse] * e.pulse_n
                               : 0.0;
    if (k % kForceEvery == 0) {
      // The F/T sensor measures the hand on the handle: F = K (z_v - z) + B (zd_v - zd) - I zdd.
      rec.force_t.push_back(t);
      rec.force.push_back(spring_damper(v0, s) - h.mass_kg * acceleration(v0, s) +
                          e.force_noise_n * force_noise.normal());
    }
    if (k >= kMocapOffset && (k - kMocapOffset) % kMocapEvery == 0) {
      rec.mocap_t.push_back(t);
      rec.mocap_z.push_back(s.z + e.mocap_noise_m * mocap_noise.normal());
    }
    const Virtual v_half = virtual_at(t + 0.5 * dt), v1 = virtual_at(t + dt);
    const State k1 = deriv(v0, s, command);
    const State k2 = deriv(v_half, add(s, k1, 0.5 * dt), command);
    const State k3 = deriv(v_half, add(s, k2, 0.5 * dt), command);
    const State k4 = deriv(v1, add(s, k3, dt), command);
    s.z += dt / 6.0 * (k1.z + 2.0 * k2.z + 2.0 * k3.z + k4.z);
    s.zd += dt / 6.0 * (k1.zd + 2.0 * k2.zd + 2.0 * k3.zd + k4.zd);
    s.p += dt / 6.0 * (k1.p + 2.0 * k2.p + 2.0 * k3.p + k4.p);
    v0 = v1;
  }
  return rec;
}

struct Analysis {
  id::KbiSummary perturbed, control;
  int perturbations = 0;
};

Analysis analyse(const Recording& rec, const id::KbiOptions& options) {
  const id::KbiSignals signals =
      id::prepare_kbi_signals(rec.force_t, rec.force, rec.mocap_t, rec.mocap_z, options);
  std::vector<id::KbiWindow> perturbed, control;
  for (double t : rec.onsets) perturbed.push_back(id::estimate_kbi_window(signals, t, options));
  // Midway between perturbations 1.5-2.5 s apart: at least 0.75 s from both.
  for (double t : id::control_onsets(rec.onsets, 0.6))
    control.push_back(id::estimate_kbi_window(signals, t, options));
  return {id::summarize_kbi(perturbed), id::summarize_kbi(control),
          static_cast<int>(rec.onsets.size())};
}

void record(const char* key, double value) {
  ::testing::Test::RecordProperty(key, std::to_string(value));
}

}  // namespace

// The brief's targets on a realistic noise level (0.08 N force, 0.1 mm motion capture), ~240
// perturbations in 8 minutes of rhythmic movement per hand, the default options.
TEST(KbiSyntheticExperiment, RecoversHandImpedanceAndSeparatesPerturbedFromUnperturbed) {
  for (double stiffness : {400.0, 800.0, 1200.0}) {
    SCOPED_TRACE(::testing::Message() << "K = " << stiffness);
    Experiment e;
    e.hand = {stiffness, 15.0, 1.5};
    e.seed = static_cast<uint64_t>(stiffness);
    const Analysis a = analyse(simulate(e), id::KbiOptions{});
    const std::string k = "K" + std::to_string(static_cast<int>(stiffness)) + "_";
    record((k + "stiffness").c_str(), a.perturbed.stiffness_mean);
    record((k + "stiffness_rsd_pct").c_str(), a.perturbed.stiffness_rsd_pct);
    record((k + "damping").c_str(), a.perturbed.damping_mean);
    record((k + "mass").c_str(), a.perturbed.mass_mean);
    record((k + "r2").c_str(), a.perturbed.r2_mean);
    record((k + "r2_control").c_str(), a.control.r2_mean);
    EXPECT_EQ(a.perturbed.windows, a.perturbations);  // every window fits inside the record
    EXPECT_GT(a.perturbations, 200);
    EXPECT_TRUE(near(a.perturbed.stiffness_mean, stiffness, 0.0, 0.10));
    EXPECT_TRUE(near(a.perturbed.damping_mean, 15.0, 0.0, 0.25));
    EXPECT_TRUE(near(a.perturbed.mass_mean, 1.5, 0.0, 0.15));
    EXPECT_GE(a.perturbed.r2_mean, 0.9);
    EXPECT_GT(a.control.windows, 200);
    EXPECT_LT(a.control.r2_mean, 0.6);
  }
}

// Noise-free and without the rhythm, so the only error left is how the deviations are formed.
// The person-robot response to a pulse outlasts the 200 ms interval; the paper's derivatives of
// dz then disagree with the reconstruction of F (K far off, negative at delta_t = 0, as the
// paper saw for delta_t <= 5 ms); detrending the derivatives with the same reconstruction
// cancels the tail exactly, with either reconstruction and either delay.
TEST(KbiDerivatives, DetrendingCancelsTheResponseTailThatDerivativesOfDzDoNot) {
  Experiment e;
  e.amplitude_m = 0.0;
  e.force_noise_n = 0.0;
  e.mocap_noise_m = 0.0;
  e.duration_s = 30.0;
  const Recording rec = simulate(e);
  for (double delay : {0.0, 0.02}) {
    SCOPED_TRACE(::testing::Message() << "delta_t = " << delay);
    id::KbiOptions paper = id::KbiOptions::paper();
    paper.delay_s = delay;
    const Analysis literal = analyse(rec, paper);
    record(delay == 0.0 ? "paper_K_delay0" : "paper_K_delay20", literal.perturbed.stiffness_mean);
    if (delay == 0.0)
      EXPECT_LT(literal.perturbed.stiffness_mean, 0.0);
    else
      EXPECT_GT(literal.perturbed.stiffness_mean, 1.5 * e.hand.stiffness_n_per_m);

    // Only the derivative scheme changed: K, B, I within a few per cent. What is left is the
    // 120 Hz motion capture's spline interpolation error around the pulse edges, which the
    // paper's 25 Hz filter passes (K +2.4 %, B +5.4 % at delta_t = 0).
    id::KbiOptions spline = paper;
    spline.derivatives = id::KbiDerivatives::kDetrended;
    const id::KbiSummary s = analyse(rec, spline).perturbed;
    EXPECT_TRUE(near(s.stiffness_mean, e.hand.stiffness_n_per_m, 0.0, 0.05));
    EXPECT_TRUE(near(s.damping_mean, e.hand.damping_ns_per_m, 0.0, 0.10));
    EXPECT_TRUE(near(s.mass_mean, e.hand.mass_kg, 0.0, 0.05));
    // The defaults (8 Hz, polynomial): within 1 %.
    id::KbiOptions defaults;
    defaults.delay_s = delay;
    const id::KbiSummary d = analyse(rec, defaults).perturbed;
    EXPECT_TRUE(near(d.stiffness_mean, e.hand.stiffness_n_per_m, 0.0, 0.01));
    EXPECT_TRUE(near(d.damping_mean, e.hand.damping_ns_per_m, 0.0, 0.01));
    EXPECT_TRUE(near(d.mass_mean, e.hand.mass_kg, 0.0, 0.01));
    EXPECT_GT(d.r2_mean, 0.999);
  }
}

// Without perturbations and without noise, dz over a window is the reconstruction's own error
// on the rhythm (2 cm at 1.2 Hz). The paper's spline crosses the 200 ms gap with one cubic
// piece; the least-squares polynomial over the long anchors follows the curvature.
TEST(KbiVirtual, PolynomialFollowsTheRhythmAcrossTheGap) {
  Experiment e;
  e.pulse_n = 0.0;
  e.force_noise_n = 0.0;
  e.mocap_noise_m = 0.0;
  e.duration_s = 12.0;
  const Recording rec = simulate(e);
  auto max_error = [&](const id::KbiOptions& o) {
    const id::KbiSignals s =
        id::prepare_kbi_signals(rec.force_t, rec.force, rec.mocap_t, rec.mocap_z, o);
    double worst = 0.0;
    for (double t = 2.0; t < 10.0; t += 0.0371) {  // every phase of the cycle
      const id::KbiWindow w = id::estimate_kbi_window(s, t, o);
      EXPECT_TRUE(w.valid);
      for (double d : w.dz) worst = std::max(worst, std::abs(d));
    }
    return worst;
  };
  const double spline = max_error(id::KbiOptions::paper());
  const double polynomial = max_error(id::KbiOptions{});
  record("rhythm_error_spline_mm", spline * 1e3);
  record("rhythm_error_polynomial_mm", polynomial * 1e3);
  // Measured: 0.41 mm (2 % of the amplitude) against 0.12 mm.
  EXPECT_GT(spline, 3e-4);
  EXPECT_LT(polynomial, 0.5 * spline);
  EXPECT_LT(polynomial, 1.5e-4);
}

// Why the default cutoff is 8 Hz and not the paper's 25 Hz: 0.1 mm of motion capture noise
// at 120 Hz becomes an acceleration noise comparable to the perturbation's own (4 N on ~4 kg,
// ~1 m/s^2), and the fit of eq. (7) explains nothing; both signals pass the same filter, so the
// lower cutoff costs the model nothing.
TEST(KbiSignals, MocapNoiseSwampsTheAccelerationAtThePapersCutoff) {
  Experiment quiet;  // noise only: no rhythm, no perturbation, no force noise
  quiet.pulse_n = 0.0;
  quiet.force_noise_n = 0.0;
  quiet.amplitude_m = 0.0;
  quiet.duration_s = 20.0;
  const Recording noise = simulate(quiet);
  Experiment trial;
  trial.duration_s = 120.0;
  const Recording rec = simulate(trial);
  double acceleration_rms[2], r2[2], stiffness[2];
  for (int c = 0; c < 2; ++c) {
    id::KbiOptions o;
    o.filter_hz = c == 0 ? 25.0 : 8.0;
    const id::KbiSignals s =
        id::prepare_kbi_signals(noise.force_t, noise.force, noise.mocap_t, noise.mocap_z, o);
    double sum = 0.0;
    size_t count = 0;
    for (size_t k = 2000; k + 2000 < s.z.size(); ++k, ++count) {
      const double a =
          (s.z[k + 1] - 2.0 * s.z[k] + s.z[k - 1]) / (o.sample_period_s * o.sample_period_s);
      sum += a * a;
    }
    acceleration_rms[c] = std::sqrt(sum / static_cast<double>(count));
    const Analysis a = analyse(rec, o);
    r2[c] = a.perturbed.r2_mean;
    stiffness[c] = a.perturbed.stiffness_mean;
  }
  record("acceleration_noise_25hz", acceleration_rms[0]);
  record("acceleration_noise_8hz", acceleration_rms[1]);
  record("r2_25hz", r2[0]);
  record("stiffness_25hz", stiffness[0]);
  // Measured: 0.64 against 0.04 m/s^2; R^2 0.05 against 0.96; K 225 against 841 N/m (800).
  EXPECT_GT(acceleration_rms[0], 0.4);
  EXPECT_LT(acceleration_rms[1], 0.06);
  EXPECT_LT(r2[0], 0.5);
  EXPECT_GT(r2[1], 0.9);
  EXPECT_GT(std::abs(stiffness[0] - 800.0), 0.3 * 800.0);
  EXPECT_TRUE(near(stiffness[1], 800.0, 0.0, 0.1));
}

TEST(KbiWindow, NotValidWhenTheIntervalOrItsAnchorsLeaveTheData) {
  Experiment e;
  e.duration_s = 6.0;
  const Recording rec = simulate(e);
  const id::KbiOptions o;
  const id::KbiSignals s =
      id::prepare_kbi_signals(rec.force_t, rec.force, rec.mocap_t, rec.mocap_z, o);
  // Anchors of 0.5 s before t_p - 20 ms and after t_p + 180 ms.
  for (double onset : {0.3, 0.52, 5.4, 7.0, -1.0}) {
    const id::KbiWindow w = id::estimate_kbi_window(s, onset, o);
    EXPECT_FALSE(w.valid) << onset;
    EXPECT_FALSE(w.reason.empty());
    EXPECT_TRUE(w.dz.empty());
  }
  const id::KbiWindow w = id::estimate_kbi_window(s, rec.onsets.front(), o);
  ASSERT_TRUE(w.valid) << w.reason;
  EXPECT_TRUE(w.reason.empty());
  // t_p - delta_t on the grid (which starts with the motion capture, off the force's ticks).
  EXPECT_TRUE(near(w.start_s, rec.onsets.front() - 0.02, 0.5e-3 + 1e-12));
  for (const auto* v : {&w.t, &w.dz, &w.df, &w.df_fit, &w.z_virtual, &w.force_virtual})
    EXPECT_EQ(v->size(), 200u);
  EXPECT_TRUE(near(w.t.front(), w.start_s, 1e-12));
  // df_fit is the model's -(K dz + B dzd + I dzdd); its residual is what R^2 measures.
  double ss_res = 0.0, mean = 0.0, ss_tot = 0.0;
  for (size_t j = 0; j < w.df.size(); ++j) {
    ss_res += (w.df[j] - w.df_fit[j]) * (w.df[j] - w.df_fit[j]);
    mean += w.df[j] / static_cast<double>(w.df.size());
  }
  for (double d : w.df) ss_tot += (d - mean) * (d - mean);
  EXPECT_TRUE(near(w.r2, 1.0 - ss_res / ss_tot, 1e-12));
}

TEST(KbiSummary, AveragesValidWindowsOnly) {
  auto window = [](double k, double b, double i, double r2, bool valid) {
    id::KbiWindow w;
    w.stiffness_n_per_m = k;
    w.damping_ns_per_m = b;
    w.mass_kg = i;
    w.r2 = r2;
    w.valid = valid;
    return w;
  };
  const id::KbiSummary s =
      id::summarize_kbi({window(100, 10, 1, 0.9, true), window(1e6, 1e6, 1e6, -5, false),
                         window(200, 20, 2, 0.8, true), window(300, 30, 3, 0.7, true)});
  EXPECT_EQ(s.windows, 3);
  EXPECT_TRUE(near(s.stiffness_mean, 200.0, 1e-12));
  EXPECT_TRUE(near(s.damping_mean, 20.0, 1e-12));
  EXPECT_TRUE(near(s.mass_mean, 2.0, 1e-12));
  EXPECT_TRUE(near(s.r2_mean, 0.8, 1e-12));
  // Sample standard deviation 100 (n - 1), so 50 % of the mean.
  EXPECT_TRUE(near(s.stiffness_rsd_pct, 50.0, 1e-9));
  EXPECT_TRUE(near(s.damping_rsd_pct, 50.0, 1e-9));
  EXPECT_TRUE(near(s.mass_rsd_pct, 50.0, 1e-9));
  const id::KbiSummary one = id::summarize_kbi({window(100, 10, 1, 0.9, true)});
  EXPECT_EQ(one.windows, 1);
  EXPECT_TRUE(std::isnan(one.stiffness_rsd_pct));
  const id::KbiSummary none = id::summarize_kbi({window(100, 10, 1, 0.9, false)});
  EXPECT_EQ(none.windows, 0);
  EXPECT_TRUE(std::isnan(none.stiffness_mean));
  EXPECT_TRUE(std::isnan(none.r2_mean));
}

// The detection test: the threshold is the quantile (linear interpolation) of the valid control
// windows' deviation RMS; perturbed windows below it are set aside with a reason, the others kept.
TEST(KbiDetection, QuantileOfTheControlsThenRejectsWhatDoesNotStandOut) {
  auto window = [](double dz, bool valid) {  // a constant deviation: its RMS is |dz|
    id::KbiWindow w;
    w.dz.assign(200, dz);
    w.valid = valid;
    return w;
  };
  // Valid controls 1, 2, 3, 4 mm (the 9 mm one is not valid and does not count).
  const std::vector<id::KbiWindow> controls = {window(4e-3, true), window(1e-3, true),
                                               window(9e-3, false), window(-3e-3, true),
                                               window(2e-3, true)};
  EXPECT_TRUE(near(id::deviation_rms(controls[3]), 3e-3, 1e-15));
  EXPECT_TRUE(near(id::detection_threshold(controls, 0.0), 0.0, 0.0));
  EXPECT_TRUE(near(id::detection_threshold(controls, 1.0), 4e-3, 1e-15));
  EXPECT_TRUE(near(id::detection_threshold(controls, 0.5), 2.5e-3, 1e-15));
  EXPECT_TRUE(near(id::detection_threshold(controls, 0.9), 3.7e-3, 1e-15));  // 3 + 0.7 x 1
  EXPECT_TRUE(near(id::detection_threshold({}, 0.9), 0.0, 0.0));             // no controls: no test
  EXPECT_THROW(id::detection_threshold(controls, 1.5), std::invalid_argument);
  EXPECT_THROW(id::detection_threshold(controls, std::nan("")), std::invalid_argument);

  std::vector<id::KbiWindow> perturbed = {window(5e-3, true), window(-3.6e-3, true),
                                          window(3.8e-3, true), window(1e-4, false)};
  perturbed.push_back(id::KbiWindow{});  // valid but without samples: NaN RMS fails the test
  perturbed.back().valid = true;
  EXPECT_EQ(id::reject_undetected(perturbed, id::detection_threshold(controls, 0.9)), 2);
  EXPECT_TRUE(perturbed[0].valid);
  EXPECT_FALSE(perturbed[1].valid);  // 3.6 mm < 3.7 mm
  EXPECT_NE(perturbed[1].reason.find("detection test"), std::string::npos);
  EXPECT_TRUE(perturbed[2].valid);
  EXPECT_TRUE(perturbed[3].reason.empty());  // already not valid: left as it was
  EXPECT_FALSE(perturbed[4].valid);
  // A threshold of 0 keeps every valid window.
  std::vector<id::KbiWindow> all = {window(1e-6, true), window(0.0, true)};
  EXPECT_EQ(id::reject_undetected(all, 0.0), 0);
}

TEST(KbiControlOnsets, MidpointsOfLongEnoughGaps) {
  const std::vector<double> c = id::control_onsets({6.0, 1.0, 3.5, 3.0}, 0.6);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0], 2.0);   // 1 -> 3
  EXPECT_DOUBLE_EQ(c[1], 4.75);  // 3.5 -> 6; 3 -> 3.5 is too short
  EXPECT_TRUE(id::control_onsets({1.0}, 0.1).empty());
}

TEST(KbiSignals, CommonGridAndBadInput) {
  // Force from 0 to 3 s at 1 kHz, motion capture from 0.004 s to 2.5 s at 120 Hz.
  std::vector<double> ft, f, mt, mz;
  for (int k = 0; k <= 3000; ++k) {
    ft.push_back(k * 0.001);
    f.push_back(std::sin(2.0 * kPi * ft.back()));
  }
  for (int k = 0; k <= 299; ++k) {
    mt.push_back(0.004 + k / 120.0);
    mz.push_back(0.01 * std::sin(2.0 * kPi * mt.back()));
  }
  const id::KbiOptions o;
  const id::KbiSignals s = id::prepare_kbi_signals(ft, f, mt, mz, o);
  ASSERT_EQ(s.t.size(), s.z.size());
  ASSERT_EQ(s.t.size(), s.force.size());
  EXPECT_DOUBLE_EQ(s.t.front(), 0.004);
  EXPECT_LE(s.t.back(), mt.back());
  EXPECT_GT(s.t.back(), mt.back() - 0.001);
  for (size_t k = 1; k < s.t.size(); ++k) EXPECT_TRUE(near(s.t[k] - s.t[k - 1], 0.001, 1e-12));
  // A 1 Hz sine passes the 8 Hz zero-phase filter unchanged away from the ends.
  for (size_t k = 500; k + 500 < s.t.size(); ++k) {
    EXPECT_TRUE(near(s.force[k], std::sin(2.0 * kPi * s.t[k]), 1e-3));
    EXPECT_TRUE(near(s.z[k], 0.01 * std::sin(2.0 * kPi * s.t[k]), 1e-5));
  }

  using V = std::vector<double>;
  EXPECT_THROW(id::prepare_kbi_signals(ft, V(f.begin(), f.end() - 1), mt, mz, o),
               std::invalid_argument);
  V bad_t = mt;
  bad_t[10] = bad_t[9];
  EXPECT_THROW(id::prepare_kbi_signals(ft, f, bad_t, mz, o), std::invalid_argument);
  V bad_z = mz;
  bad_z[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(id::prepare_kbi_signals(ft, f, mt, bad_z, o), std::invalid_argument);
  V late_t = mt;
  for (double& t : late_t) t += 10.0;  // no overlap
  EXPECT_THROW(id::prepare_kbi_signals(ft, f, late_t, mz, o), std::invalid_argument);
  id::KbiOptions nyquist;
  nyquist.filter_hz = 500.0;
  EXPECT_THROW(id::prepare_kbi_signals(ft, f, mt, mz, nyquist), std::invalid_argument);
  for (int degree : {0, 13}) {
    id::KbiOptions bad;
    bad.polynomial_degree = degree;
    EXPECT_THROW(id::estimate_kbi_window(s, 1.0, bad), std::invalid_argument) << degree;
  }
  id::KbiOptions negative;
  negative.anchor_s = -0.1;
  EXPECT_THROW(id::estimate_kbi_window(s, 1.0, negative), std::invalid_argument);
  id::KbiSignals short_force = s;
  short_force.force.pop_back();
  EXPECT_THROW(id::estimate_kbi_window(short_force, 1.0, o), std::invalid_argument);
}
