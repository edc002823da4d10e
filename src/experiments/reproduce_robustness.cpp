// The robustness section of RESULTS.md: each headline over many drawn units (issue 8), run as
// `rehab sweep` runs them (a child `rehab` process per seed, all sweeps' runs on all cores), and
// summarized per seed so that paired quantities (a reduction of one controller against another
// on the same unit) are formed unit by unit before the median and p95 are taken.
#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <map>

#include "rehab/core/error.hpp"
#include "rehab/experiments/reproduce.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/io/sweep.hpp"

namespace rehab::experiments {
namespace {

using Json = nlohmann::ordered_json;

/// One experiment run over the units: its name (the key of its results) and its command.
struct Study {
  std::string name;
  std::vector<std::string> command;
};

/// Per seed, the successful runs' JSON of every study; failures listed.
struct StudyRuns {
  std::map<uint64_t, Json> by_seed;
  std::vector<std::string> failures;  ///< "seed S: exit E: reason"
};

/// The largest entry of a JSON list of numbers (the worst joint, axis or direction).
double worst(const Json& list) {
  double m = -std::numeric_limits<double>::infinity();
  for (const auto& v : list) m = std::max(m, v.get<double>());
  return m;
}

/// One row of the table: a quantity formed per unit from one or more studies.
struct Row {
  std::string device, quantity, paper, target;
  std::vector<std::string> studies;  ///< those it needs, all on the same seed
  std::function<double(const std::vector<const Json*>&)> value;
  double limit = std::numeric_limits<double>::quiet_NaN();  ///< the p95 target, NaN: none
  bool upper = true;                                        ///< the target is a p95 ceiling
  int precision = 4;
};

}  // namespace

void reproduce_robustness(ReproduceContext& ctx) {
  if (ctx.sweep_seeds == 0) return;
  if (ctx.exe.empty())
    throw RunFailure("reproduce: the robustness sweeps need the rehab binary (context exe)");
  if (ctx.nominal_calibration.empty())
    throw RunFailure("reproduce: the robustness runs need the clock section's nominal calibration");
  std::vector<std::string> stale = {"clock", "--device", "cbm-motus", "--calibration",
                                    ctx.nominal_calibration};
  for (const auto& kv : drifted_friction_overrides()) {
    stale.push_back("--set");
    stale.push_back(kv);
  }
  auto plus = [](std::vector<std::string> c, const std::string& set) {
    c.push_back("--set");
    c.push_back(set);
    return c;
  };
  const std::vector<std::string> bounce = {"bounce", "--device", "youbot-planar", "--duration",
                                           "120"};
  const std::vector<Study> studies = {
      {"clock", {"clock", "--device", "cbm-motus"}},
      {"clock_latency", {"clock", "--device", "cbm-motus", "--set", "sensing.latency_s=0.01"}},
      {"clock_measured",
       {"clock", "--device", "cbm-motus", "--set", "controller.friction_velocity=measured"}},
      {"clock_adapted",
       {"clock", "--device", "cbm-motus", "--set", "controller.friction_adaptation=true"}},
      {"clock_stale", stale},
      {"clock_stale_adapted", plus(stale, "controller.friction_adaptation=true")},
      {"cbm_friction", {"identify", "friction", "--device", "cbm-motus"}},
      {"backdrive", {"backdrive", "--device", "cbm-motus"}},
      {"cbm_force_current", {"identify", "force-current", "--device", "cbm-motus"}},
      {"apparent_current",
       {"apparent-mass", "--device", "cbm-motus", "--desired-mass", "1.0", "--force-source",
        "current"}},
      {"apparent_none",
       {"apparent-mass", "--device", "cbm-motus", "--desired-mass", "1.0", "--force-source",
        "none"}},
      {"exo_friction", {"identify", "friction", "--device", "tti-exo"}},
      {"passive_proposed", {"passive", "--device", "tti-exo", "--controller", "proposed"}},
      {"passive_pid", {"passive", "--device", "tti-exo", "--controller", "pid"}},
      {"active_stiff", {"active", "--device", "tti-exo", "--spring", "stiff"}},
      {"active_soft", {"active", "--device", "tti-exo", "--spring", "soft"}},
      {"assist_1",
       {"assist", "--device", "tti-exo", "--mode", "full", "--load-kg", "1", "--estimate-load"}},
      {"assist_3",
       {"assist", "--device", "tti-exo", "--mode", "full", "--load-kg", "3", "--estimate-load"}},
      {"assist_5",
       {"assist", "--device", "tti-exo", "--mode", "full", "--load-kg", "5", "--estimate-load"}},
      {"assist_5_gravity",
       {"assist", "--device", "tti-exo", "--mode", "gravity", "--load-kg", "5"}},
      {"assist_5_noexo", {"assist", "--device", "tti-exo", "--mode", "no-exo", "--load-kg", "5"}},
      {"bounce", bounce},
      // The stiffness variants (issue 10: "the same accuracy" at 400 and 1200 N/m).
      {"bounce_k400", plus(bounce, "subject.stiffness_n_per_m=400")},
      {"bounce_k1200", plus(bounce, "subject.stiffness_n_per_m=1200")},
      {"exos_frequencies", {"natural-frequencies", "--device", "rehab-exos"}},
      {"exos_wall_40k",
       {"wall", "--device", "rehab-exos", "--controller", "jtfc1", "--stiffness", "40000",
        "--damping", "10"}},
      {"assist_5_paper",
       {"assist", "--device", "tti-exo", "--mode", "full", "--load-kg", "5", "--set",
        "exercise.assist.full_carries_arm_weight=false"}},
  };

  // Every study's jobs in one list, so that both cores stay busy across studies.
  std::vector<io::SweepJob> jobs;
  std::vector<size_t> owner;
  for (size_t k = 0; k < studies.size(); ++k) {
    io::SweepPlan plan;
    plan.command = studies[k].command;
    plan.first_seed = ctx.seed;
    plan.runs = ctx.sweep_seeds;
    for (auto& j : io::make_jobs(plan)) {
      jobs.push_back(std::move(j));
      owner.push_back(k);
    }
  }
  size_t done = 0, last_decile = 0;
  const auto outcomes = io::run_jobs(
      ctx.exe, jobs, ctx.sweep_jobs, io::kDefaultSweepTimeoutS, [&](const io::RunOutcome&) {
        const size_t decile = ++done * 10 / jobs.size();
        if (decile != last_decile || done == jobs.size()) {
          last_decile = decile;
          std::cerr << "reproduce: robustness runs " << done << "/" << jobs.size() << std::endl;
        }
      });
  std::map<std::string, StudyRuns> runs;
  for (size_t i = 0; i < jobs.size(); ++i) {
    auto& r = runs[studies[owner[i]].name];
    Json result;
    const std::string why = io::failure_reason(outcomes[i], &result);
    if (why.empty())
      r.by_seed[jobs[i].seed] = std::move(result);
    else
      r.failures.push_back("seed " + std::to_string(jobs[i].seed) + ": exit " +
                           std::to_string(io::reported_exit(outcomes[i])) + ": " + why);
  }

  auto field = [](const char* key) {
    return [key](const std::vector<const Json*>& j) { return (*j[0])[key].get<double>(); };
  };
  // An estimate a unit did not give (null in its JSON, e.g. no usable window) counts as the
  // worst value: +inf for an error, -inf for an R².
  auto estimate_or = [](const char* key, double missing) {
    return [key, missing](const std::vector<const Json*>& j) {
      const Json& v = (*j[0])["estimate"][key];
      return v.is_number() ? v.get<double>() : missing;
    };
  };
  const double inf = std::numeric_limits<double>::infinity();
  auto worst_of = [](const char* a, const char* b) {
    return [a, b](const std::vector<const Json*>& j) { return worst((*j[0])[a][b]); };
  };
  auto worst_entry = [](const char* key) {
    return [key](const std::vector<const Json*>& j) { return worst((*j[0])[key]); };
  };
  auto load_error = [](double load) {
    return [load](const std::vector<const Json*>& j) {
      return 100.0 * std::abs((*j[0])["load_estimate_kg"].get<double>() - load) / load;
    };
  };
  auto reduction = [](const char* key) {  // 1 - study0 / study1, per joint, the smallest [%]
    return [key](const std::vector<const Json*>& j) {
      double least = std::numeric_limits<double>::infinity();
      const auto &a = (*j[0])[key], &b = (*j[1])[key];
      for (size_t k = 0; k < a.size(); ++k)
        least = std::min(least, 100.0 * (1.0 - a[k].get<double>() / b[k].get<double>()));
      return least;
    };
  };
  auto ratio = [](const char* key) {  // study0 / study1
    return [key](const std::vector<const Json*>& j) {
      return (*j[0])[key].get<double>() / (*j[1])[key].get<double>();
    };
  };
  auto effort_reduction = [](const std::vector<const Json*>& j) {
    return 100.0 *
           (1.0 - (*j[0])["effort_rms"].get<double>() / (*j[1])["effort_rms"].get<double>());
  };
  auto nested = [](const char* a, const char* b) {
    return [a, b](const std::vector<const Json*>& j) { return (*j[0])[a][b].get<double>(); };
  };
  // |felt - expected| / expected [%]; an unstable run counts as infinitely far.
  auto felt_error = [](bool against_lambda) {
    return [against_lambda](const std::vector<const Json*>& j) {
      const Json& r = *j[0];
      if (!r["stable"].get<bool>() || r["apparent_mass_kg"].is_null())
        return std::numeric_limits<double>::infinity();
      double expected = r["desired_mass_kg"].get<double>();
      if (against_lambda) {
        expected = 0.0;
        for (const auto& v : r["lambda_true_kg"]) expected += v.get<double>();
        expected /= static_cast<double>(r["lambda_true_kg"].size());
      }
      return 100.0 * std::abs(r["apparent_mass_kg"].get<double>() - expected) / expected;
    };
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Row> rows = {
      {"CBM-Motus",
       "clock mean position error [m]",
       "0.0020 (Table 1 mean)",
       "p95 ≤ 0.0022",
       {"clock"},
       field("mean_error_m"),
       0.0022,
       true,
       5},
      {"CBM-Motus",
       "the same, 10 ms measurement-to-actuation latency [m]",
       "—",
       "p95 ≤ 0.0022",
       {"clock_latency"},
       field("mean_error_m"),
       0.0022,
       true,
       5},
      {"CBM-Motus",
       "the same, friction compensated on the measured velocity (eq. 18) [m]",
       "0.0020",
       "",
       {"clock_measured"},
       field("mean_error_m"),
       nan,
       true,
       5},
      {"CBM-Motus",
       "the same, with online friction adaptation [m]",
       "— (ours)",
       "",
       {"clock_adapted"},
       field("mean_error_m"),
       nan,
       true,
       5},
      {"CBM-Motus",
       "adapted / not adapted on the same unit [-]",
       "— (ours)",
       "p95 ≤ 1.05",
       {"clock_adapted", "clock"},
       ratio("mean_error_m"),
       1.05,
       true,
       3},
      {"CBM-Motus",
       "stale calibration (Coulomb +30 %, viscous −30 % since) [m]",
       "—",
       "",
       {"clock_stale"},
       field("mean_error_m"),
       nan,
       true,
       5},
      {"CBM-Motus",
       "stale calibration with online friction adaptation [m]",
       "— (ours)",
       "p95 ≤ 0.0022",
       {"clock_stale_adapted"},
       field("mean_error_m"),
       0.0022,
       true,
       5},
      {"CBM-Motus",
       "static friction vs the unit's truth (datasheet N), worse axis [%]",
       "—",
       "p95 ≤ 5",
       {"cbm_friction"},
       worst_of("score", "static_abs_error_pct"),
       5.0,
       true,
       2},
      {"CBM-Motus",
       "viscous friction vs the unit's truth (datasheet N s/m), worse axis [%]",
       "—",
       "p95 ≤ 5",
       {"cbm_friction"},
       worst_of("score", "viscous_abs_error_pct"),
       5.0,
       true,
       2},
      {"CBM-Motus",
       "minimum achievable force [N]",
       "0.26 (Table 2)",
       "p95 ≤ 0.5",
       {"backdrive"},
       field("min_force_n"),
       0.5,
       true,
       3},
      {"CBM-Motus",
       "force from current, mean error on held-out moves [N]",
       "0.30-1.37 (Fig. 8)",
       "p95 ≤ 0.3",
       {"cbm_force_current"},
       field("held_out_mean_abs_error_n"),
       0.3,
       true,
       3},
      {"CBM-Motus",
       "the same, lines on the measured current as the paper regressed it [N]",
       "0.30-1.37 (Fig. 8)",
       "",
       {"cbm_force_current"},
       nested("measured_current", "held_out_mean_abs_error_n"),
       nan,
       true,
       3},
      {"CBM-Motus",
       "felt mass with h(I) fed back, M_d = 1 kg: error vs M_d [%] (unstable = inf)",
       "—",
       "p95 ≤ 25",
       {"apparent_current"},
       felt_error(false),
       25.0,
       true,
       1},
      {"CBM-Motus",
       "felt mass with no force fed back, M_d = 1 kg: error vs the unit's Λ [%]",
       "—",
       "p95 ≤ 10",
       {"apparent_none"},
       felt_error(true),
       10.0,
       true,
       1},
      {"TTI-Exo",
       "drive torque gain vs the unit's truth, worse joint [%]",
       "— (ours)",
       "",
       {"exo_friction"},
       worst_of("score", "drive_gain_abs_error_pct"),
       nan,
       true,
       3},
      {"TTI-Exo",
       "stiction vs the unit's truth, worst joint and direction [%]",
       "eq. (9)-(10)",
       "p95 ≤ 5",
       {"exo_friction"},
       worst_of("score", "stiction_abs_error_pct"),
       5.0,
       true,
       2},
      {"TTI-Exo",
       "viscous friction vs the unit's truth, worst joint and direction [%]",
       "eq. (9)-(10)",
       "p95 ≤ 5",
       {"exo_friction"},
       worst_of("score", "viscous_abs_error_pct"),
       5.0,
       true,
       2},
      {"TTI-Exo",
       "'proposed' max joint error, worse joint [deg]",
       "≤ 0.25 (Fig. 12)",
       "p95 ≤ 0.25",
       {"passive_proposed"},
       worst_entry("max_error_deg"),
       0.25,
       true,
       4},
      {"TTI-Exo",
       "peak-to-peak error reduction vs 'pid' on the same unit, worse joint [%]",
       "85-93",
       "p5 ≥ 85",
       {"passive_proposed", "passive_pid"},
       reduction("peak_to_peak_error_deg"),
       85.0,
       false,
       1},
      {"TTI-Exo",
       "DOB torque estimate error, stiff spring, worse joint [%]",
       "≤ 5 (Fig. 11)",
       "p95 ≤ 5",
       {"active_stiff"},
       worst_entry("torque_estimate_error_pct"),
       5.0,
       true,
       2},
      {"TTI-Exo",
       "DOB torque estimate error, soft spring, worse joint [%]",
       "≤ 5 (Fig. 11)",
       "p95 ≤ 5",
       {"active_soft"},
       worst_entry("torque_estimate_error_pct"),
       5.0,
       true,
       2},
      {"TTI-Exo",
       "weighed 1 kg load error [%]",
       "(not done)",
       "p95 ≤ 10",
       {"assist_1"},
       load_error(1.0),
       10.0,
       true,
       2},
      {"TTI-Exo",
       "weighed 3 kg load error [%]",
       "(not done)",
       "p95 ≤ 10",
       {"assist_3"},
       load_error(3.0),
       10.0,
       true,
       2},
      {"TTI-Exo",
       "weighed 5 kg load error [%]",
       "(not done)",
       "p95 ≤ 10",
       {"assist_5"},
       load_error(5.0),
       10.0,
       true,
       2},
      {"TTI-Exo",
       "ζ: effort reduction, the paper's Case 3 vs no exoskeleton (5 kg) [%]",
       "72-85",
       "",
       {"assist_5_paper", "assist_5_noexo"},
       effort_reduction,
       nan,
       false,
       1},
      {"TTI-Exo",
       "φ: effort reduction, the paper's Case 3 vs Case 2 (gravity, 5 kg) [%]",
       "17-25",
       "",
       {"assist_5_paper", "assist_5_gravity"},
       effort_reduction,
       nan,
       false,
       1},
      {"TTI-Exo",
       "ζ with our full assistance (also the arm's weight; 5 kg, weighed) [%]",
       "—",
       "",
       {"assist_5", "assist_5_noexo"},
       effort_reduction,
       nan,
       false,
       1},
      {"TTI-Exo",
       "φ with our full assistance [%]",
       "—",
       "",
       {"assist_5", "assist_5_gravity"},
       effort_reduction,
       nan,
       false,
       1},
      {"youbot-planar",
       "ball bouncing: apex RMS error over 120 s [m]",
       "—",
       "p95 ≤ 0.1",
       {"bounce"},
       field("apex_rms_error_m"),
       0.1,
       true,
       3},
      {"youbot-planar",
       "person's stiffness estimate, error against the truth [%]",
       "— (no truth; 1140 N/m, RSD 27 %)",
       "p95 ≤ 15",
       {"bounce"},
       [](const std::vector<const Json*>& j) {
         return (*j[0])["estimate"]["stiffness_error_pct"].get<double>();
       },
       15.0,
       true,
       1},
      {"youbot-planar",
       "mean R² of the perturbed windows [-]",
       "0.96",
       "p5 ≥ 0.9",
       {"bounce"},
       [](const std::vector<const Json*>& j) {
         return (*j[0])["estimate"]["r2_mean"].get<double>();
       },
       0.9,
       false,
       2},
      {"youbot-planar",
       "mean R², perturbed minus unperturbed windows [-]",
       "≥ 0.36 (0.96 against < 0.6)",
       "",
       {"bounce"},
       [](const std::vector<const Json*>& j) {
         return (*j[0])["estimate"]["r2_mean"].get<double>() -
                (*j[0])["unperturbed_r2_mean"].get<double>();
       },
       nan,
       false,
       2},
      {"youbot-planar",
       "person at 1200 N/m: stiffness error [%]",
       "—",
       "p95 ≤ 15",
       {"bounce_k1200"},
       estimate_or("stiffness_error_pct", inf),
       15.0,
       true,
       1},
      {"youbot-planar",
       "person at 1200 N/m: mean R² of the perturbed windows [-]",
       "—",
       "p5 ≥ 0.9",
       {"bounce_k1200"},
       estimate_or("r2_mean", -inf),
       0.9,
       false,
       2},
      {"youbot-planar",
       "person at 400 N/m: apex RMS error [m]",
       "—",
       "p95 ≤ 0.1",
       {"bounce_k400"},
       field("apex_rms_error_m"),
       0.1,
       true,
       3},
      {"youbot-planar",
       "person at 400 N/m: stiffness error [%]",
       "—",
       "p95 ≤ 15",
       {"bounce_k400"},
       estimate_or("stiffness_error_pct", inf),
       15.0,
       true,
       1},
      {"Rehab-Exos",
       "natural frequency against Table V, worst of J1, J2, J4 [%]",
       "19.39 / 18.35 / 39.68 Hz",
       "p95 ≤ 5",
       {"exos_frequencies"},
       [](const std::vector<const Json*>& j) {
         double w = 0.0;
         for (const auto& f : (*j[0])["joints"])
           w = std::max(w, std::abs(f["error_percent"].get<double>()));
         return w;
       },
       5.0,
       true,
       1},
      {"Rehab-Exos",
       "virtual wall 40 kN/m, 10 N s/m, JTFC1: force-error norm [N]",
       "≈ 10 (Fig. 16)",
       "p95 ≤ 10",
       {"exos_wall_40k"},
       field("force_error_norm_n"),
       10.0,
       true,
       1},
      {"Rehab-Exos",
       "the same: normal component [N]",
       "≈ 5 (Fig. 16)",
       "",
       {"exos_wall_40k"},
       field("normal_error_n"),
       nan,
       true,
       1},
      {"Rehab-Exos",
       "the same: contact ticks whose commands the drives cut [%]",
       "—",
       "",
       {"exos_wall_40k"},
       [](const std::vector<const Json*>& j) {
         return 100.0 * (*j[0])["saturated_fraction"].get<double>();
       },
       nan,
       true,
       1},
  };

  auto& md = ctx.md;
  md << "## Robustness over drawn units (`rehab sweep`)\n\n"
     << "Each headline on " << ctx.sweep_seeds << " drawn units (seeds " << ctx.seed << " to "
     << ctx.seed + ctx.sweep_seeds - 1
     << "; each a different unit of the design and a different person), every run a child "
        "process as `rehab sweep --seeds "
     << ctx.sweep_seeds
     << " -- COMMAND` starts it. A per-unit quantity takes the worst joint, axis or direction of "
        "that unit; a reduction compares two runs on the same unit (reductions are shown "
        "positive; their target is on the 5th percentile, the worst 5 % of units). This is the "
        "result where a plant default is a paper's identified value.\n\n"
     << "| device | quantity | paper | median | p95 (p5 for a reduction) | worst | target | "
        "failures |\n|---|---|---|---|---|---|---|---|\n";
  Json table = Json::array();
  for (const auto& row : rows) {
    std::vector<double> values;
    size_t failed = 0;
    for (const auto& s : row.studies) failed = std::max(failed, runs[s].failures.size());
    for (const auto& [seed, j0] : runs[row.studies[0]].by_seed) {
      std::vector<const Json*> js{&j0};
      for (size_t k = 1; k < row.studies.size(); ++k) {
        const auto it = runs[row.studies[k]].by_seed.find(seed);
        if (it == runs[row.studies[k]].by_seed.end()) break;
        js.push_back(&it->second);
      }
      if (js.size() == row.studies.size()) values.push_back(row.value(js));
    }
    if (values.empty()) throw RunFailure("reproduce: every run of " + row.studies[0] + " failed");
    std::sort(values.begin(), values.end());
    const double median = io::quantile_sorted(values, 0.5);
    const double tail = io::quantile_sorted(values, row.upper ? 0.95 : 0.05);
    const double extreme = row.upper ? values.back() : values.front();
    const bool holds = std::isnan(row.limit) || (row.upper ? tail <= row.limit : tail >= row.limit);
    md << "| " << row.device << " | " << row.quantity << " | " << row.paper << " | "
       << fixed(median, row.precision) << " | " << fixed(tail, row.precision) << " | "
       << fixed(extreme, row.precision) << " | "
       << (row.target.empty() ? "—" : row.target + (holds ? " ✓" : " ✗")) << " | " << failed
       << " |\n";
    table.push_back({{"device", row.device},
                     {"quantity", row.quantity},
                     {"units", values.size()},
                     {"median", median},
                     {row.upper ? "p95" : "p5", tail},
                     {"worst", extreme},
                     {"target_holds", holds}});
  }
  md << "\n";
  std::vector<std::string> all_failures;
  for (const auto& s : studies)
    for (const auto& f : runs[s.name].failures) all_failures.push_back(s.name + ", " + f);
  if (!all_failures.empty()) {
    md << "Failed runs:\n\n";
    for (const auto& f : all_failures) md << "- " << f << "\n";
    md << "\n";
  }
  ctx.summary["robustness"] = {
      {"units", ctx.sweep_seeds}, {"rows", table}, {"failures", all_failures}};
}

}  // namespace rehab::experiments
