// `rehab reproduce` section: TTI-Exo (Ugurlu et al. 2015), every result beside the paper's.
#include <algorithm>
#include <cmath>

#include "rehab/experiments/reproduce.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/sim/friction.hpp"

namespace rehab::experiments {

void reproduce_ugurlu(ReproduceContext& ctx) {
  auto& md = ctx.md;
  const auto dev = model::load_device("tti-exo");
  const auto& cfg = dev.config;
  const uint64_t seed = ctx.seed;
  md << "## TTI-Exo (Ugurlu et al. 2015)\n\n"
     << "Two-joint sagittal-plane exoskeleton arm, torque-commanded drives with an inner torque "
     << "loop (200 Hz), 800 000 counts/rev encoders and nothing else; the controller model's "
     << "masses are 3 % off; the wearer's arm (Winter's table, person-to-person variation by "
     << "seed) is strapped to the links. See docs/TTI_EXO.md.\n\n";

  // Friction identification, eq. (9)-(10), Fig. 5-6.
  const auto fr = identify_exo_friction(dev, seed);
  plot_exo_friction(fr, dev, ctx.fig + "/ugurlu_fig5_friction.png",
                    ctx.fig + "/ugurlu_fig6_residual.png", ctx.work);
  sim::LuGreFriction truth(fr.unit.friction);
  const double paper[2][4] = {{0.368, 0.067, 0.236, 0.056}, {0.355, 0.078, 0.225, 0.068}};
  md << "### Ramp friction identification (sec. III-D, eq. 9-10, Fig. 5-6)\n\n"
     << "First the drives' torque gains (delivered / datasheet torque; ours, the paper takes the "
        "commanded torque as delivered, docs/TTI_EXO.md): dithered holds without a wearer, empty "
        "and with a known "
     << fixed(fr.drive.mass_kg, 1)
     << " kg mass at the hand, give g = " << fixed(fr.drive.gain[0], 4) << ", "
     << fixed(fr.drive.gain[1], 4) << " (unit truth " << fixed(fr.unit.torque_constant_factor[0], 4)
     << ", " << fixed(fr.unit.torque_constant_factor[1], 4)
     << "); every controller then commands through them. "
     << "Each joint swept alone at constant speeds 0.03-2 rad/s in both directions; Ceres fit of "
     << "stiction, Stribeck and viscous terms per direction plus the model's gravity error. The "
     << "plant's nominal design is the paper's eq. (9)-(10) with a Stribeck rise (1.5 x below "
        "~0.05 rad/s), so agreement with the paper's column is a recovery of our input; the "
        "real result is ours against the truth of this seed's drawn unit (levels +-15 % per "
        "joint and direction, torque gain +-3 %, per-body mass and centre-of-mass errors), "
        "and the robustness over 50 units (`rehab sweep --seeds 50 -- identify friction "
        "--device tti-exo`).\n\n"
     << "| joint | dir | stiction paper [N m] | truth | ours | viscous paper [N m s/rad] | truth | "
        "ours |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (int j = 0; j < 2; ++j)
    for (int d = 0; d < 2; ++d) {
      const double sg = d == 0 ? 1.0 : -1.0;
      const auto& f = fr.fits[j];
      md << "| " << cfg.joint_names[j] << " | " << (d == 0 ? "+" : "-") << " | "
         << fixed(paper[j][2 * d], 3) << " | " << fixed(truth.coulomb(j, sg), 3) << " | "
         << fixed(d == 0 ? f.stiction_pos : f.stiction_neg, 3) << " | "
         << fixed(paper[j][2 * d + 1], 3) << " | " << fixed(truth.viscous(j, sg), 3) << " | "
         << fixed(d == 0 ? f.viscous_pos : f.viscous_neg, 3) << " |\n";
    }
  md << "\nIdentified gravity error κ (plant/model − 1): " << fixed(fr.fits[0].gravity_error, 4)
     << ", " << fixed(fr.fits[1].gravity_error, 4) << " (nominal design "
     << fixed(dev.plant.positive("mass_scale") / dev.params.positive("model.mass_scale") - 1.0, 4)
     << " = plant.mass_scale / model.mass_scale - 1; a drawn unit's own bodies move it).\n\n![Fig. "
        "5](fig/ugurlu_fig5_friction.png)\n\n![Fig. "
        "6](fig/ugurlu_fig6_residual.png)\n\n";

  // Patient-passive, Fig. 12.
  const auto pid = run_passive(dev, seed, false, fr.calibration());
  const auto prop = run_passive(dev, seed, true, fr.calibration());
  plot_passive(pid, prop, dev, ctx.fig + "/ugurlu_fig12_passive_error.png", ctx.work);
  md << "### Patient-passive task (sec. IV-B2, Fig. 12)\n\n"
     << "Sine of 5 deg at 0.3 Hz on both joints, relaxed wearer, scored after 2 s.\n\n"
     << "| quantity | paper | ours shoulder | ours elbow |\n|---|---|---|---|\n"
     << "| 'proposed' max error [deg] | ≤ 0.25 | " << fixed(prop.max_error_deg[0], 4) << " | "
     << fixed(prop.max_error_deg[1], 4) << " |\n"
     << "| 'pid' peak-to-peak error [deg] | 0.80 ± 0.08 | "
     << fixed(pid.peak_to_peak_error_deg[0], 4) << " | " << fixed(pid.peak_to_peak_error_deg[1], 4)
     << " |\n"
     << "| 'proposed' peak-to-peak error [deg] | 0.23 ± 0.01 | "
     << fixed(prop.peak_to_peak_error_deg[0], 4) << " | "
     << fixed(prop.peak_to_peak_error_deg[1], 4) << " |\n"
     << "| reduction vs 'pid' | 85-91 % (shoulder), 86-93 % (elbow) | "
     << fixed(100 * (1 - prop.peak_to_peak_error_deg[0] / pid.peak_to_peak_error_deg[0]), 1)
     << " % | "
     << fixed(100 * (1 - prop.peak_to_peak_error_deg[1] / pid.peak_to_peak_error_deg[1]), 1)
     << " % |\n\n"
     << "Our 'pid' errors are smaller than the paper's: the simulated joint has only the "
        "identified friction and the arm's weight to reject, no backlash or cable forces.\n\n"
     << "![Fig. 12](fig/ugurlu_fig12_passive_error.png)\n\n";

  // Patient-active, Fig. 11.
  const auto stiff = run_active(dev, seed, true, fr.calibration());
  const auto soft = run_active(dev, seed, false, fr.calibration());
  plot_active(stiff, soft, dev, ctx.fig + "/ugurlu_fig11_human_torque.png", ctx.work);
  plot_active_effort(stiff, soft, dev, ctx.fig + "/ugurlu_fig10_muscle_activity.png", ctx.work);
  md << "### Patient-active task (sec. IV-B1, eq. 13-14, Fig. 11)\n\n"
     << "Virtual spring-damper, wearer moving up and down about the rest (3 s period); DOB "
        "estimate against the true strap torque (muscle torque minus the arm's own dynamics).\n\n"
     << "| quantity | paper (participant #3, elbow) | ours shoulder | ours elbow "
        "|\n|---|---|---|---|\n"
     << "| estimate error, stiff [%] | ≤ 5 | " << fixed(stiff.error_pct[0], 2) << " | "
     << fixed(stiff.error_pct[1], 2) << " |\n"
     << "| estimate error, soft [%] | ≤ 5 | " << fixed(soft.error_pct[0], 2) << " | "
     << fixed(soft.error_pct[1], 2) << " |\n"
     << "| torque p2p soft vs stiff | −44 % | "
     << fixed(100 * (soft.p2p_est[0] / stiff.p2p_est[0] - 1), 1) << " % | "
     << fixed(100 * (soft.p2p_est[1] / stiff.p2p_est[1] - 1), 1) << " % |\n"
     << "| torque RMS soft vs stiff | −35 % | "
     << fixed(100 * (soft.rms_est[0] / stiff.rms_est[0] - 1), 1) << " % | "
     << fixed(100 * (soft.rms_est[1] / stiff.rms_est[1] - 1), 1) << " % |\n"
     << "| muscle activity RMS soft vs stiff (Fig. 10) | lower for soft (every participant) | "
     << fixed(100 * (soft.effort_rms[0] / stiff.effort_rms[0] - 1), 1) << " % | "
     << fixed(100 * (soft.effort_rms[1] / stiff.effort_rms[1] - 1), 1) << " % |\n\n"
     << "![Fig. 11](fig/ugurlu_fig11_human_torque.png)\n\n"
     << "![Fig. 10](fig/ugurlu_fig10_muscle_activity.png)\n\n";

  // Power assistance, Fig. 13, and the weighed load.
  using M = AssistMode;
  std::vector<AssistRun> runs;
  for (M m : {M::kNoExo, M::kGravity, M::kFull})
    runs.push_back(run_assist(dev, seed, m, 5.0, false, fr.calibration()));
  plot_assist(runs, ctx.fig + "/ugurlu_fig13_effort.png", ctx.work);
  md << "### Power assistance with a 5 kg dumbbell (sec. IV-B3, Fig. 13)\n\n"
     << "Effort = RMS muscle torque / maximum voluntary torque (stands in for normalized EMG).\n\n"
     << "| case | effort (ours) |\n|---|---|\n";
  for (const auto& r : runs)
    md << "| " << assist_mode_name(r.mode) << " | " << fixed(r.effort_rms, 4) << " |\n";
  md << "\n| comparison | paper | ours |\n|---|---|---|\n"
     << "| full vs no exoskeleton (ζ) | −72 to −85 % | "
     << fixed(100 * (runs[2].effort_rms / runs[0].effort_rms - 1), 1) << " % |\n"
     << "| full vs gravity only (φ) | −17 to −25 % | "
     << fixed(100 * (runs[2].effort_rms / runs[1].effort_rms - 1), 1) << " % |\n\n"
     << "Case 2 (gravity) compensates the robot and the tip weight, as the paper's; our full "
        "assistance also carries the strapped arm's weight, which the paper's Case 3 leaves to "
        "the wearer, hence reductions larger than the paper's (the five-participant table below "
        "gives the paper's Case 3 too). Effort here is the whole muscle torque of a simulated "
        "wearer, not the biceps EMG of a person, and the simulated friction and inertia are of "
        "the form the model compensates.\n\n";
  md << "Unknown load (`--estimate-load`, the limitation named in sec. VI): tare and loaded "
        "holds under position control, mass from the change of the residual.\n\n"
     << "| true load [kg] | estimate [kg] | effort, known | effort, estimated "
        "|\n|---|---|---|---|\n";
  nlohmann::ordered_json loads = nlohmann::ordered_json::array();
  for (double load : {1.0, 3.0, 5.0}) {
    const auto known = run_assist(dev, seed, M::kFull, load, false, fr.calibration());
    const auto est = run_assist(dev, seed, M::kFull, load, true, fr.calibration());
    md << "| " << fixed(load, 1) << " | " << fixed(est.load_estimate_kg, 3) << " | "
       << fixed(known.effort_rms, 4) << " | " << fixed(est.effort_rms, 4) << " |\n";
    loads.push_back({{"load_kg", load}, {"estimate_kg", est.load_estimate_kg}});
  }
  md << "\n![Fig. 13](fig/ugurlu_fig13_effort.png)\n\n";

  // Five participants, as the paper reports them: each seed a different person and unit.
  constexpr int kParticipants = 5;
  std::vector<double> pid_p2p, prop_p2p, reduction, case2, case3, case3p, zeta, phi, zeta_p, phi_p,
      soft_err;
  const auto paper_case3 =
      model::load_device("tti-exo", {"exercise.assist.full_carries_arm_weight=false"});
  for (int k = 0; k < kParticipants; ++k) {
    const uint64_t s = seed + static_cast<uint64_t>(k);
    const auto cal = identify_exo_friction(dev, s).calibration();
    const auto a = run_passive(dev, s, false, cal), b = run_passive(dev, s, true, cal);
    for (int j = 0; j < 2; ++j) {
      pid_p2p.push_back(a.peak_to_peak_error_deg[j]);
      prop_p2p.push_back(b.peak_to_peak_error_deg[j]);
      reduction.push_back(100 * (1 - b.peak_to_peak_error_deg[j] / a.peak_to_peak_error_deg[j]));
    }
    const auto act = run_active(dev, s, false, cal);
    soft_err.push_back(std::max(act.error_pct[0], act.error_pct[1]));
    const auto c1 = run_assist(dev, s, M::kNoExo, 5.0, false, cal);
    const auto c2 = run_assist(dev, s, M::kGravity, 5.0, false, cal);
    const auto c3 = run_assist(dev, s, M::kFull, 5.0, false, cal);
    const auto c3p = run_assist(paper_case3, s, M::kFull, 5.0, false, cal);
    case2.push_back(c2.effort_rms);
    case3.push_back(c3.effort_rms);
    case3p.push_back(c3p.effort_rms);
    zeta.push_back(100 * (1 - c3.effort_rms / c1.effort_rms));
    phi.push_back(100 * (1 - c3.effort_rms / c2.effort_rms));
    zeta_p.push_back(100 * (1 - c3p.effort_rms / c1.effort_rms));
    phi_p.push_back(100 * (1 - c3p.effort_rms / c2.effort_rms));
  }
  auto mean_sd = [](const std::vector<double>& v, int prec) {
    double m = 0, q = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) q += (x - m) * (x - m) / (v.size() - 1);
    return fixed(m, prec) + " ± " + fixed(std::sqrt(q), prec);
  };
  auto range = [](const std::vector<double>& v, int prec) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return fixed(*lo, prec) + " to " + fixed(*hi, prec);
  };
  md << "### Five participants (sec. IV-C)\n\n"
     << "Seeds " << seed << " to " << seed + kParticipants - 1
     << ", each a different simulated person on a different drawn unit, each unit calibrated "
        "first; mean ± SD (sample) over participants and both joints, and the range, as the "
        "paper reports its five.\n\n"
     << "| quantity | paper | ours, mean ± SD | ours, range |\n|---|---|---|---|\n"
     << "| 'pid' peak-to-peak error [deg] | 0.80 ± 0.08 | " << mean_sd(pid_p2p, 3) << " | "
     << range(pid_p2p, 3) << " |\n"
     << "| 'proposed' peak-to-peak error [deg] | 0.23 ± 0.01 | " << mean_sd(prop_p2p, 4) << " | "
     << range(prop_p2p, 4) << " |\n"
     << "| peak-to-peak reduction [%] | 85-93 | " << mean_sd(reduction, 1) << " | "
     << range(reduction, 1) << " |\n"
     << "| DOB torque error, soft spring, worse joint [%] | ≤ 5 (participant #3) | "
     << mean_sd(soft_err, 2) << " | " << range(soft_err, 2) << " |\n"
     << "| effort, Case 2 (gravity) | 0.17 ± 0.01 (EMG RMS) | " << mean_sd(case2, 4) << " | "
     << range(case2, 4) << " |\n"
     << "| effort, Case 3 as the paper's (the arm left to the wearer) | 0.13 ± 0.01 (EMG RMS) | "
     << mean_sd(case3p, 4) << " | " << range(case3p, 4) << " |\n"
     << "| ζ, Case 3 vs Case 1 [%] | 72-85 | " << mean_sd(zeta_p, 1) << " | " << range(zeta_p, 1)
     << " |\n"
     << "| φ, Case 3 vs Case 2 [%] | 17-25 | " << mean_sd(phi_p, 1) << " | " << range(phi_p, 1)
     << " |\n"
     << "| effort, our full assistance (also the arm's weight) | — | " << mean_sd(case3, 4) << " | "
     << range(case3, 4) << " |\n"
     << "| ζ with it [%] | — | " << mean_sd(zeta, 1) << " | " << range(zeta, 1) << " |\n"
     << "| φ with it [%] | — | " << mean_sd(phi, 1) << " | " << range(phi, 1) << " |\n\n"
     << "The paper's effort is normalized biceps EMG, ours the RMS muscle torque over both "
        "joints / maximum voluntary torque: the levels are not comparable, the reductions "
        "are.\n\n";
  ctx.summary["ugurlu"] = {
      {"friction", exo_friction_json(fr, dev)},
      {"passive", {{"pid", passive_json(pid)}, {"proposed", passive_json(prop)}}},
      {"active", {{"stiff", active_json(stiff)}, {"soft", active_json(soft)}}},
      {"assist",
       {{"no-exo", assist_json(runs[0])},
        {"gravity", assist_json(runs[1])},
        {"full", assist_json(runs[2])}}},
      {"load_estimates", loads},
      {"participants",
       {{"zeta_pct", zeta_p},
        {"phi_pct", phi_p},
        {"zeta_pct_arm_carried", zeta},
        {"phi_pct_arm_carried", phi}}}};
}

}  // namespace rehab::experiments
