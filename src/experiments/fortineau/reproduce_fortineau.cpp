// RESULTS.md section of Fortineau 2020 (the ball-bouncing rig): Table I's conditions, the
// impedance estimate against the simulated person's truth (which the paper could not have), the
// person's stiffness at 400 and 1200 N/m, and the stability map of Fig. 4a.
#include <set>

#include "rehab/experiments/fortineau/bounce.hpp"
#include "rehab/experiments/fortineau/stability_map.hpp"
#include "rehab/experiments/reproduce.hpp"

namespace rehab::experiments {

void reproduce_fortineau(ReproduceContext& ctx) {
  auto& md = ctx.md;
  const auto dev = model::load_device("youbot-planar");
  const auto r = run_bounce(dev, ctx.seed, 120.0);
  plot_bounce(r, ctx.fig, ctx.work);
  const auto& s = r.session;
  const auto& dp = dev.params;
  const std::string pb = "exercise.bounce.perturbation.";
  md << "## Ball-bouncing rig (Fortineau et al. 2020), in progress\n\n"
     << "The youBot arm's joints 2-4 (`youbot-planar`), admittance controlled (Fig. 3); a "
        "simulated person (KBI hand around a phase-locked rhythm, docs/BALL_BOUNCING.md) bounces "
        "the ball for 120 s with "
     << fixed(dp.number(pb + "force_n"), 0) << " N, "
     << fixed(1000.0 * dp.number(pb + "duration_s"), 0) << " ms perturbations, each "
     << fixed(dp.number(pb + "after_impact_min_s"), 1) << "-"
     << fixed(dp.number(pb + "after_impact_max_s"), 1)
     << " s after a stroke's impact (the unperturbed control windows likewise). Issue 10 is not "
        "resolved: the person at 400 N/m loses the game, and the stability map has no "
        "well-damped cell (docs/BALL_BOUNCING.md).\n\n"
     << "### Table I: the game\n\n| | paper | ours (seed " << ctx.seed << ") |\n|---|---|---|\n"
     << "| frequency [Hz] | 0.9-1.7 | " << fixed(r.frequency_hz, 2) << " |\n"
     << "| target h [m] | 0.8-1.0 | " << fixed(s.target_height, 1) << " (apex RMS error "
     << fixed(r.apex_rms_error_m, 3) << ") |\n"
     << "| g [m/s^2], alpha | 9.81, 0.6 | 9.81, 0.6 |\n"
     << "| bounces in 120 s | | " << r.cycles << " |\n"
     << "| handle x deviation [m] | | " << fixed(r.x_deviation_max_m, 4) << " |\n\n"
     << "![session](fig/bounce_session.png)\n\n"
     << "### Impedance estimation (sec. V-B)\n\n"
     << "| | paper (one person, no truth) | ours | the simulated person's truth |\n"
     << "|---|---|---|---|\n"
     << "| K [N/m] | 1140 (RSD 27 %) | " << fixed(r.estimate.stiffness_mean, 0) << " (RSD "
     << fixed(r.estimate.stiffness_rsd_pct, 0) << " %) | " << fixed(s.stiffness_n_per_m, 0)
     << " |\n"
     << "| B [N s/m] | | " << fixed(r.estimate.damping_mean, 1) << " | "
     << fixed(s.damping_ns_per_m, 1) << " |\n"
     << "| I [kg] | | " << fixed(r.estimated_mass_kg, 2) << " | " << fixed(s.mass_kg, 2) << " |\n"
     << "| R^2 perturbed / unperturbed | 0.96 / < 0.6 | " << fixed(r.estimate.r2_mean, 2) << " / "
     << fixed(r.control.r2_mean, 2) << " |  |\n"
     << "| perturbations used | 11 | " << r.perturbations_used << " of " << r.perturbations_applied
     << " (" << r.perturbations_undetected << " below the detection threshold, "
     << fixed(1000.0 * r.detection_threshold_m, 2) << " mm RMS) | |\n\n"
     << "The estimator departs from the paper's pipeline in four documented places "
        "(derivatives of z reconstructed like z and F, a least-squares polynomial as the "
        "virtual trajectory, "
     << fixed(r.kbi.filter_hz, 0)
     << " Hz instead of 25 Hz, and a detection test that drops a perturbed window whose "
        "deviation does not stand out from the unperturbed windows' at the "
     << fixed(100.0 * r.detection_quantile, 0)
     << "th percentile), and the controller in one (the admittance's integral runs on through "
        "a perturbation): docs/BALL_BOUNCING.md.\n\n"
     << "![reconstruction](fig/bounce_reconstruction.png)\n\n"
     << "![force deviations](fig/bounce_force_deviation.png)\n\n"
     << "The person's vertical stiffness set by `--set subject.stiffness_n_per_m`:\n\n"
     << "| K set [N/m] | truth (seed's spread) | estimate | error [%] | R^2 | apex RMS error [m] "
        "|\n|---|---|---|---|---|---|\n";
  nlohmann::ordered_json variants = nlohmann::ordered_json::array();
  for (double k : {400.0, 1200.0}) {
    const auto d =
        model::load_device("youbot-planar", {"subject.stiffness_n_per_m=" + fixed(k, 0)});
    const auto v = run_bounce(d, ctx.seed, 120.0);
    md << "| " << fixed(k, 0) << " | " << fixed(v.session.stiffness_n_per_m, 0) << " | "
       << fixed(v.estimate.stiffness_mean, 0) << " | " << fixed(v.stiffness_error_pct, 1) << " | "
       << fixed(v.estimate.r2_mean, 2) << " | " << fixed(v.apex_rms_error_m, 3) << " |\n";
    variants.push_back(bounce_json(v));
  }
  const auto map = run_stability_map(dev, ctx.seed);
  plot_stability_map(map, ctx.fig + "/fortineau_fig4a_stability_map.png", ctx.work);
  std::set<std::string> seen;
  for (const auto* cells : {&map.nominal, &map.co_contracted})
    for (const auto& c : *cells) seen.insert(c.category);
  md << "\n### Stability map (sec. IV-B, Fig. 4a)\n\n"
     << seen.size() << " of the four categories appear; the default gains (Kp "
     << fixed(map.default_kp, 3) << " (m/s)/N, Ki " << fixed(map.default_ki, 2)
     << " (m/s)/(N s)) are " << map.default_nominal << " at nominal and "
     << map.default_co_contracted
     << " at high co-contraction (criterion: "
        "experiments/fortineau/stability_map.hpp).\n\n"
     << "![stability map](fig/fortineau_fig4a_stability_map.png)\n\n";
  ctx.summary["bounce"] = bounce_json(r);
  ctx.summary["bounce_stiffness_variants"] = variants;
  ctx.summary["stability_map_default"] = {{"nominal", map.default_nominal},
                                          {"co-contracted", map.default_co_contracted}};
}

}  // namespace rehab::experiments
