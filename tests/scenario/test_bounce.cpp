// Issue 10 (in progress): the ball-bouncing commands exist with the issue's JSON keys, and the
// parts that are physics rather than targets hold: the stability map's highest Kp is unstable in
// both conditions (the hand's mass through Kp: |L| = Kp I w exceeds 1 beyond the 30 Hz filter's
// -180 deg, docs/BALL_BOUNCING.md), and the person's truth is the device file's person, scaled
// by co-contraction. Of the issue's targets, those that held on every one of the 100 units
// measured are asserted on the first three seeds; the perturbed R^2 >= 0.9 (1 of 300 below), the
// 400 N/m person and the stability map are not met (docs/BALL_BOUNCING.md).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../test_util.hpp"
#include "rehab/experiments/fortineau/bounce.hpp"
#include "rehab/experiments/fortineau/stability_map.hpp"
#include "rehab/model/device.hpp"

using nlohmann::json;
using rehab::test::cli_json;

TEST(Bounce, JsonCarriesTheIssueKeys) {
  const auto j = cli_json("bounce --device youbot-planar --duration 30 --seed 2");
  for (const char* k : {"frequency_hz", "apex_rms_error_m", "cycles", "perturbations_used",
                        "x_deviation_max_m", "estimate", "unperturbed_r2_mean", "truth"})
    EXPECT_TRUE(j.contains(k)) << k;
  for (const char* k : {"stiffness_n_per_m", "damping_ns_per_m", "mass_kg", "r2_mean",
                        "rsd_stiffness_pct", "stiffness_error_pct"})
    EXPECT_TRUE(j["estimate"].contains(k)) << k;
  for (const char* k : {"stiffness_n_per_m", "damping_ns_per_m", "mass_kg"})
    EXPECT_TRUE(j["truth"][k].is_number()) << k;
  EXPECT_GT(int(j["cycles"]), 0);
}

TEST(Bounce, TheSubjectKeysSetThePersonsTruth) {
  // One number sets every axis; the seed's person-to-person spread is switched off here.
  const auto j = cli_json(
      "bounce --device youbot-planar --duration 12 --set subject.stiffness_n_per_m=400 --set "
      "subject.damping_ns_per_m=12 --set subject.mass_kg=1.2 --set "
      "subject.rhythmic.impedance_spread=0");
  EXPECT_DOUBLE_EQ(double(j["truth"]["stiffness_n_per_m"]), 400.0);
  EXPECT_DOUBLE_EQ(double(j["truth"]["damping_ns_per_m"]), 12.0);
  EXPECT_DOUBLE_EQ(double(j["truth"]["mass_kg"]), 1.2);
  const auto c = cli_json(
      "bounce --device youbot-planar --duration 12 --co-contracted --set "
      "subject.stiffness_n_per_m=400 --set subject.rhythmic.impedance_spread=0");
  EXPECT_DOUBLE_EQ(double(c["truth"]["stiffness_n_per_m"]), 400.0 * 2.5);
}

namespace {
// The delay of `t` after the last stroke's impact before it (a stroke: an impact at least 0.2 s
// after the one before, not a re-hit), or a negative number when no stroke precedes it.
double delay_after_stroke(const std::vector<double>& impacts, double t) {
  double stroke = -1.0, last = -1e9;
  for (double i : impacts) {
    if (i > t) break;
    if (i - last >= 0.2) stroke = i;
    last = i;
  }
  return stroke < 0.0 ? -1.0 : t - stroke;
}
}  // namespace

TEST(Bounce, PerturbationsAndTheirControlsShareThePaddleCyclePhaseBand) {
  // The device's band (0.2-0.5 s after a stroke's impact): every pulse and every unperturbed
  // control window starts within it, one control tick of slack, so that the two differ by the
  // pulse alone; the pulses keep the device's minimum interval.
  const auto dev = rehab::model::load_device("youbot-planar");
  const double lo = dev.params.number("exercise.bounce.perturbation.after_impact_min_s");
  const double hi = dev.params.number("exercise.bounce.perturbation.after_impact_max_s");
  const double gap = dev.params.number("exercise.bounce.perturbation.min_interval_s");
  const double tick = dev.config.control_period_s;
  const auto r = rehab::experiments::run_bounce(dev, 3, 40.0);
  const auto& s = r.session;
  ASSERT_GE(s.perturbation_t.size(), 5u);
  for (size_t k = 0; k < s.perturbation_t.size(); ++k) {
    const double d = delay_after_stroke(s.impact_t, s.perturbation_t[k]);
    EXPECT_GE(d, lo - tick) << "pulse " << k;
    EXPECT_LE(d, hi + tick) << "pulse " << k;
    if (k > 0) {
      EXPECT_GE(s.perturbation_t[k] - s.perturbation_t[k - 1], gap);
    }
  }
  ASSERT_GE(r.control_windows.size(), 3u);
  for (const auto& w : r.control_windows) {
    const double d = delay_after_stroke(s.impact_t, w.onset_s);
    EXPECT_GE(d, lo - tick) << "control at " << w.onset_s;
    EXPECT_LE(d, hi + tick) << "control at " << w.onset_s;
  }
  // The per-window table (bounce --out's bounce_windows.csv): a row per window, each onset's
  // delay after its stroke as above, and as many used perturbed rows as the summary averaged.
  std::istringstream csv(rehab::experiments::bounce_windows_csv(r));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("onset_s,kind,since_impact_s,force_n,stiffness_n_per_m", 0), 0u) << line;
  size_t rows = 0;
  int used = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    ASSERT_GE(f.size(), 10u) << line;
    const double onset = std::stod(f[0]);
    EXPECT_NEAR(std::stod(f[2]), delay_after_stroke(s.impact_t, onset), 1e-6) << line;
    if (f[1] == "perturbed" && f[9] == "1") ++used;
    ++rows;
  }
  EXPECT_EQ(rows, r.windows.size() + r.control_windows.size());
  EXPECT_EQ(used, r.estimate.windows);
}

TEST(Bounce, APhaseBandWhoseEndPrecedesItsStartIsRefused) {
  std::string err;
  const int code = rehab::test::run_cli(
      "bounce --device youbot-planar --duration 12 --set "
      "exercise.bounce.perturbation.after_impact_min_s=0.5 --set "
      "exercise.bounce.perturbation.after_impact_max_s=0.2",
      nullptr, &err);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("exercise.bounce.perturbation.after_impact_max_s"), std::string::npos) << err;
}

TEST(Bounce, TheNominalPersonPlaysAndIsEstimatedWithinTheIssuesBoundsOnSeedsOneToThree) {
  // The issue's Done-when: rhythm in [0.9, 1.7] Hz, apex RMS error <= 0.1 m over 120 s, handle x
  // within 5 mm; K within 15 % and B within 25 % of the person's truth; the unperturbed windows'
  // R^2 clearly below the perturbed ones' (here: by at least 0.1; 100 units gave >= 0.15).
  const auto dev = rehab::model::load_device("youbot-planar");
  for (uint64_t seed : {1, 2, 3}) {
    const auto r = rehab::experiments::run_bounce(dev, seed, 120.0);
    const auto j = rehab::experiments::bounce_json(r);
    EXPECT_GE(r.frequency_hz, 0.9) << seed;
    EXPECT_LE(r.frequency_hz, 1.7) << seed;
    EXPECT_LE(r.apex_rms_error_m, 0.1) << seed;
    EXPECT_LE(r.x_deviation_max_m, 0.005) << seed;
    EXPECT_LE(double(j["estimate"]["stiffness_error_pct"]), 15.0) << seed;
    EXPECT_LE(double(j["estimate"]["damping_error_pct"]), 25.0) << seed;
    EXPECT_LE(double(j["unperturbed_r2_mean"]), double(j["estimate"]["r2_mean"]) - 0.1) << seed;
  }
}

TEST(StabilityMap, HighestKpIsUnstableInBothConditions) {
  const auto dev = rehab::model::load_device("youbot-planar");
  const auto m = rehab::experiments::run_stability_map(dev, 1, {0.004, 0.02}, {0.05, 0.2});
  const auto j = rehab::experiments::stability_map_json(m);
  const std::set<std::string> allowed = {"unstable", "critical", "badly-damped", "well-damped"};
  for (const char* cond : {"nominal", "co-contracted"}) {
    ASSERT_EQ(j[cond].size(), 4u);
    for (const auto& c : j[cond]) {
      EXPECT_TRUE(allowed.count(c["category"].get<std::string>())) << c.dump();
      ASSERT_TRUE(c.contains("kp") && c.contains("ki"));
      if (double(c["kp"]) == 0.02) {
        EXPECT_EQ(c["category"], "unstable") << cond << c.dump();
      }
    }
  }
}

TEST(StabilityMap, OverSeveralPersonsEachCellIsItsWorstPerson) {
  // Identity: the cell over persons 1 and 2 is the worse of the two single-person cells (by
  // category, then zeta), and its counts are theirs.
  const auto dev = rehab::model::load_device("youbot-planar");
  using rehab::experiments::category_rank;
  for (bool co : {false, true}) {
    const auto a = rehab::experiments::classify_stability(dev, 1, 0.004, 0.05, co);
    const auto b = rehab::experiments::classify_stability(dev, 2, 0.004, 0.05, co);
    const auto w = rehab::experiments::classify_stability_worst(dev, 1, 2, 0.004, 0.05, co);
    const auto& worse = std::make_pair(category_rank(b.category), b.damping_ratio) <
                                std::make_pair(category_rank(a.category), a.damping_ratio)
                            ? b
                            : a;
    EXPECT_EQ(w.category, worse.category) << co;
    EXPECT_EQ(w.seed, worse.seed) << co;
    EXPECT_DOUBLE_EQ(w.damping_ratio, worse.damping_ratio) << co;
    int total = 0;
    for (int n : w.category_counts) total += n;
    EXPECT_EQ(total, 2);
    EXPECT_GE(w.category_counts[static_cast<size_t>(category_rank(a.category))], 1);
    EXPECT_GE(w.category_counts[static_cast<size_t>(category_rank(b.category))], 1);
  }
  EXPECT_THROW(rehab::experiments::classify_stability_worst(dev, 1, 0, 0.004, 0.05, false),
               std::invalid_argument);
}

TEST(StabilityMap, NestingIsReadFromTheCategories) {
  // The JSON's nesting summary on hand-made maps: nested only when some co-contracted cell is
  // well damped and none of them lies outside the nominal well-damped set.
  auto map = [](std::vector<std::string> nominal, std::vector<std::string> co) {
    rehab::experiments::StabilityMap m;
    for (size_t k = 0; k < nominal.size(); ++k) {
      rehab::experiments::StabilityCell n, c;
      n.category = nominal[k];
      c.category = co[k];
      m.nominal.push_back(n);
      m.co_contracted.push_back(c);
    }
    return rehab::experiments::stability_map_json(m)["well_damped_cells"];
  };
  const auto inside =
      map({"well-damped", "well-damped", "critical"}, {"well-damped", "badly-damped", "critical"});
  EXPECT_TRUE(inside["nested"].get<bool>());
  EXPECT_EQ(inside["nominal"], 2);
  EXPECT_EQ(inside["co-contracted"], 1);
  const auto outside = map({"well-damped", "critical"}, {"well-damped", "well-damped"});
  EXPECT_FALSE(outside["nested"].get<bool>());
  EXPECT_EQ(outside["co-contracted_only"], 1);
  const auto empty = map({"well-damped", "critical"}, {"badly-damped", "critical"});
  EXPECT_FALSE(empty["nested"].get<bool>());
}
