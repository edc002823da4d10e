// `rehab reproduce`, Zollo 2011 sec. 4 and 6: the power-on calibration (eq. 11, 16, 22, 23,
// Fig. 7, 8), backdrivability (Table 2) and the constrained task (Table 3, Fig. 10).
#include <cmath>
#include <iterator>

#include "rehab/experiments/reproduce.hpp"
#include "rehab/experiments/zollo/apparent_mass.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/io/output.hpp"

namespace rehab::experiments {
namespace {

// Zollo 2011 eq. (11), (16), (22), (23), Table 2 and Table 3.
constexpr double kPaperStatic[2] = {2.02, 2.43}, kPaperStaticCi[2] = {0.24, 0.32};
constexpr double kPaperViscous[2] = {3.42, 4.59};
constexpr double kPaperSlope[4] = {-9.84, -10.42, -10.94, -9.97};
constexpr double kPaperIntercept[4] = {3.73, -4.73, 4.58, -5.29};
constexpr double kPaperSingle[2] = {-10.13, -10.46};
constexpr double kPaperThreshold[2] = {0.57, 0.62};
constexpr double kPaperMinForceComp = 0.26, kPaperMinForceNoComp = 3.16;
struct Table3Row {
  double mass, kp, kd, error, force;
};
constexpr Table3Row kPaperTable3[6] = {{0.0, 40, 4, 0.022, 0.0},  {0.0, 100, 10, 0.004, 0.0},
                                       {0.5, 40, 4, 0.125, 7.81}, {0.5, 100, 10, 0.117, 20.7},
                                       {1.0, 40, 4, 0.132, 8.40}, {1.0, 100, 10, 0.127, 21.41}};

}  // namespace

void reproduce_zollo_calibration(ReproduceContext& ctx) {
  auto& md = ctx.md;
  const auto dev = model::load_device("cbm-motus");
  const auto rec = run_calibration(dev, ctx.seed, true);
  write_calibration(rec, ctx.out + "/calibration.json");
  const auto truth = friction_truth_json(dev, ctx.seed);
  const auto& st = rec.static_friction;
  const auto& vf = rec.viscous_friction;
  const auto& fc = rec.force_current;
  plot_force_current(rec, ctx.fig + "/zollo_fig7_regressions.png",
                     ctx.fig + "/zollo_fig8_force_error.png", ctx.work);

  md << "### Power-on calibration (sec. 4, 6.1; eq. (11), (16), (22), (23))\n\n"
     << "The procedure of docs/CALIBRATION.md on the simulated robot: " << st.trial_points.size()
     << " current-ramp trials for static friction, " << vf.samples
     << " samples per axis of constant-velocity trials for viscous friction (QR least squares), "
     << fc.moves << " moves with 0-2 kg hanging from a string and an F/T sensor for the "
     << "force/current lines. The record is `calibration.json`. The plant's truth is shown for "
     << "scoring only (static: mean of both directions' breakaway force).\n\n"
     << "**Recovery, not validation:** the CBM-Motus plant's nominal friction is the paper's own "
     << "identified values (Coulomb 2.02 / 2.43 N, eq. (11); viscous 3.42 / 4.59 N s/m, eq. "
     << "(16)), so agreement with the paper's column recovers our input. The result is ours "
     << "against the truth of this seed's drawn unit (levels +-15 % per axis and direction, Kt "
     << "+-5 %, ripple along the travel, warm-up, cogging; truth in datasheet newtons = true / "
     << "Kt factor, what a current-based calibration identifies) and the spread over 50 units "
     << "(`rehab sweep --seeds 50 -- identify friction`).\n\n"
     << "| quantity | axis | paper | ours | unit truth (datasheet N) | unit truth (true N) "
        "|\n|---|---|---|---|---|---|\n";
  const char* ax[2] = {"x", "y"};
  for (int j = 0; j < 2; ++j)
    md << "| static friction F_s [N], eq. (11) | " << ax[j] << " | " << fixed(kPaperStatic[j], 2)
       << " ± " << fixed(kPaperStaticCi[j], 2) << " | " << fixed(st.static_n[j], 3) << " ± "
       << fixed(st.static_ci_n[j], 3) << " | "
       << fixed(truth["static_datasheet_n"][j].get<double>(), 3) << " | "
       << fixed(truth["static_n"][j].get<double>(), 3) << " |\n";
  for (int j = 0; j < 2; ++j)
    md << "| viscous friction F_v [N s/m], eq. (16) | " << ax[j] << " | "
       << fixed(kPaperViscous[j], 2) << " | " << fixed(vf.viscous[j], 3) << " | "
       << fixed(truth["viscous_datasheet_ns_per_m"][j].get<double>(), 3) << " | "
       << fixed(truth["viscous_ns_per_m"][j].get<double>(), 3) << " |\n";
  md << "\n| line, eq. (22) | paper slope [N/A] | paper intercept [N] | ours slope | ours "
        "intercept | ours R |\n|---|---|---|---|---|---|\n";
  const char* lines[4] = {"x+", "x-", "y+", "y-"};
  for (int k = 0; k < 4; ++k) {
    const int j = k / 2;
    const bool pos = k % 2 == 0;
    md << "| " << lines[k] << " | " << fixed(kPaperSlope[k], 2) << " | "
       << fixed(kPaperIntercept[k], 2) << " | "
       << fixed(pos ? fc.model.slope_pos[j] : fc.model.slope_neg[j], 3) << " | "
       << fixed(pos ? fc.model.intercept_pos[j] : fc.model.intercept_neg[j], 3) << " | "
       << fixed(pos ? fc.r_pos[j] : fc.r_neg[j], 6) << " |\n";
  }
  md << "| single axis, eq. (23), x / y | " << fixed(kPaperSingle[0], 2) << " / "
     << fixed(kPaperSingle[1], 2) << " | 0 | " << fixed(fc.single_axis_slope[0], 3) << " / "
     << fixed(fc.single_axis_slope[1], 3) << " | 0 | |\n"
     << "| free-motion threshold [A], x / y (sec. 6.2) | " << fixed(kPaperThreshold[0], 2) << " / "
     << fixed(kPaperThreshold[1], 2) << " | | " << fixed(fc.model.threshold_a[0], 3) << " / "
     << fixed(fc.model.threshold_a[1], 3) << " | | |\n\n"
     << "Our slopes are −K_t/R = −7.6 N/A, as the datasheet says they must be for a current "
     << "corrected by the model's inertia and the identified viscous friction; the intercepts "
     << "are the Coulomb friction of each direction.\n\n"
     << "**Eq. (22) on the measured current, as the paper regressed it** (the same moves and "
     << "filter, nothing taken out; reported, not used by the loop):\n\n"
     << "| line, eq. (22) | paper slope [N/A] | paper intercept [N] | measured-current slope | "
        "intercept | R | corrected-current slope | intercept "
        "|\n|---|---|---|---|---|---|---|---|\n";
  for (int k = 0; k < 4; ++k) {
    const int j = k / 2;
    const bool pos = k % 2 == 0;
    const auto& mm = fc.measured.model;
    md << "| " << lines[k] << " | " << fixed(kPaperSlope[k], 2) << " | "
       << fixed(kPaperIntercept[k], 2) << " | " << fixed(pos ? mm.slope_pos[j] : mm.slope_neg[j], 3)
       << " | " << fixed(pos ? mm.intercept_pos[j] : mm.intercept_neg[j], 3) << " | "
       << fixed(pos ? fc.measured.r_pos[j] : fc.measured.r_neg[j], 6) << " | "
       << fixed(pos ? fc.model.slope_pos[j] : fc.model.slope_neg[j], 3) << " | "
       << fixed(pos ? fc.model.intercept_pos[j] : fc.model.intercept_neg[j], 3) << " |\n";
  }
  md << "| free-motion threshold [A], x / y (sec. 6.2) | " << fixed(kPaperThreshold[0], 2) << " / "
     << fixed(kPaperThreshold[1], 2) << " | | " << fixed(fc.measured.model.threshold_a[0], 3)
     << " / " << fixed(fc.measured.model.threshold_a[1], 3) << " | | | "
     << fixed(fc.model.threshold_a[0], 3) << " / " << fixed(fc.model.threshold_a[1], 3)
     << " | |\n\n"
     << "The move means average the inertia out (each move starts and ends at rest), so the "
     << "measured current's slope is K_t/R too; its intercepts also hold the viscous force at "
     << "the moves' mean speed, and its thresholds the acceleration peaks, which is why they "
     << "sit above the corrected ones; the paper's 0.57 / 0.62 A lie between the two. The paper's "
     << "steeper slopes (−10 N/A against the datasheet's −7.6) are not explained by either "
     << "current. Force error |F/T − h(I)|, mean over the samples of the moves (" << fc.moves
     << " moves, " << fc.held_out_moves << " of them held out of the fit: every fourth "
     << "out-and-back pair of each load):\n\n"
     << "| | paper | fitted moves | held-out moves | held-out, vs the true string force |\n"
     << "|---|---|---|---|---|\n"
     << "| corrected current (ours, the loop's) | 0.30-1.37 N | " << fixed(fc.mean_abs_error_n, 3)
     << " N | " << fixed(fc.held_out_error_n, 3) << " N | " << fixed(fc.held_out_error_truth_n, 3)
     << " N |\n"
     << "| measured current (the paper's regression) | 0.30-1.37 N | | "
     << fixed(fc.measured_held_out_error_n, 3) << " N | "
     << fixed(fc.measured_held_out_error_truth_n, 3) << " N |\n\n"
     << "Held-out error over 50 units: the robustness table below (`rehab sweep --seeds 50 -- "
        "identify force-current`).\n\n"
     << "![Fig. 7](fig/zollo_fig7_regressions.png)\n\n![Fig. "
        "8](fig/zollo_fig8_force_error.png)\n\n";

  // Table 2.
  const auto friction = rec.friction_model();
  const auto bd = run_backdrive(dev, ctx.seed, friction, true);
  const auto bd_nc = run_backdrive(dev, ctx.seed, friction, false);
  md << "### Robot force performance (sec. 6.2, Table 2)\n\n"
     << "A simulated person drags the handle at " << bd.speed_mps << " m/s along ±x and ±y with "
     << "the controller at zero stiffness and damping (inverse dynamics and friction "
     << "compensation only). Minimum achievable force = mean steady hand force; breakaway = hand "
     << "force at which the handle leaves rest (at rest no velocity sign tells the compensation "
     << "which way to push, so it is the static friction either way).\n\n"
     << "| | rated | peak | max achievable | min achievable (comp.) | min achievable (not comp.) "
        "| breakaway (comp. / not) |\n|---|---|---|---|---|---|---|\n"
     << "| paper | 80 N | 200 N | 50 N | " << fixed(kPaperMinForceComp, 2) << " N | "
     << fixed(kPaperMinForceNoComp, 2) << " N | — |\n"
     << "| ours | " << fixed(dev.config.rated_torque[0] * dev.config.transmission_ratio[0], 0)
     << " N | " << fixed(dev.config.peak_joint_effort()[0], 0) << " N | "
     << fixed(dev.config.safety.max_force_n, 0) << " N | " << fixed(bd.min_force_n, 3) << " N | "
     << fixed(bd_nc.min_force_n, 3) << " N | " << fixed(bd.breakaway_force_n, 2) << " / "
     << fixed(bd_nc.breakaway_force_n, 2) << " N |\n\n";

  // Table 3.
  md << "### Current-based impedance control, constrained task (sec. 6.2, Table 3, Fig. 10)\n\n"
     << "The clock under eq. (18)-(20) with h = h(I) of eq. (22) and the threshold logic, a mass "
     << "hanging from a string pulling towards −y (placed so the loaded path fits the "
     << "workspace; the weight settles for 4 s before the clock starts). Max force: largest "
     << "|h(I)|; true: largest string force. With M_d = Λ (the device default) the h terms of "
     << "(18) and (20) cancel, so h(I) is computed in the loop and reported.\n\n"
     << "| condition | paper max error [m] | ours | paper max force [N] | ours h(I) | true |\n"
     << "|---|---|---|---|---|---|\n";
  nlohmann::ordered_json t3 = nlohmann::ordered_json::array();
  for (const auto& row : kPaperTable3) {
    const auto r = run_constrained(dev, ctx.seed, rec, row.mass, row.kp, row.kd);
    if (row.mass == 1.0 && row.kp == 40)
      plot_constrained(r, dev, ctx.fig + "/zollo_fig10a_constrained_kp40.png", ctx.work);
    if (row.mass == 1.0 && row.kp == 100)
      plot_constrained(r, dev, ctx.fig + "/zollo_fig10b_constrained_kp100.png", ctx.work);
    md << "| " << (row.mass == 0 ? std::string("no weight") : fixed(row.mass, 1) + " kg")
       << ", K_P = " << row.kp << ", K_D = " << row.kd << " | " << fixed(row.error, 3) << " | "
       << fixed(r.max_error_m, 3) << (r.completed ? "" : " (stopped)") << " | "
       << fixed(row.force, 2) << " | " << fixed(r.max_force_n, 2) << " | "
       << fixed(r.true_max_force_n, 2) << " |\n";
    t3.push_back(constrained_json(r));
  }
  md << "\nThe paper's forces exceed the hanging weight (20.7 N with 0.5 kg), which a static "
        "balance does not allow; ours follow the weight, and the current-based estimate is "
        "scored against the true string force.\n\n"
     << "![Fig. 10a](fig/zollo_fig10a_constrained_kp40.png)\n\n"
     << "![Fig. 10b](fig/zollo_fig10b_constrained_kp100.png)\n\n";
  // Table 3 again with h(I) fed back: M_d = 1 kg < Lambda, so the h terms of (18), (20) act.
  const auto dev_md = model::load_device("cbm-motus", {"controller.desired_mass_kg=1.0"});
  md << "**Table 3 with h(I) fed back** (M_d = 1 kg < Λ ≈ 2.1 kg, so the h terms of (18) and "
        "(20) no longer cancel), beside M_d = Λ:\n\n"
     << "| condition | paper max error [m] | M_d = Λ | M_d = 1 kg | paper max force [N] | M_d "
        "= Λ h(I) | M_d = 1 kg h(I) | true |\n|---|---|---|---|---|---|---|---|\n";
  nlohmann::ordered_json t3md = nlohmann::ordered_json::array();
  for (size_t i = 2; i < std::size(kPaperTable3); ++i) {
    const auto& row = kPaperTable3[i];
    const auto r = run_constrained(dev_md, ctx.seed, rec, row.mass, row.kp, row.kd);
    const auto& lam = t3[i];
    md << "| " << fixed(row.mass, 1) << " kg, K_P = " << row.kp << ", K_D = " << row.kd << " | "
       << fixed(row.error, 3) << " | " << fixed(lam["max_error_m"].get<double>(), 3) << " | "
       << fixed(r.max_error_m, 3) << (r.completed ? "" : " (stopped)") << " | "
       << fixed(row.force, 2) << " | " << fixed(lam["max_force_n"].get<double>(), 2) << " | "
       << fixed(r.max_force_n, 2) << " | " << fixed(r.true_max_force_n, 2) << " |\n";
    t3md.push_back(constrained_json(r));
  }
  md << "\nThe two differ little: the loaded clock is slow, and at rest eq. (21) reduces to "
        "K_P x~ = h whatever M_d. Neither reproduces the paper's forces (above the weight) and "
        "errors; the paper's 0.5 kg / K_P = 40 error is matched by both, its others by "
        "neither.\n\n";

  // Apparent mass with h(I) in the loop.
  md << "### Current-based impedance with h(I) in the loop: the mass the hand feels\n\n"
     << "`rehab apparent-mass`: the handle is held at the centre by eq. (18)-(20) (K_P = 100 "
        "N/m, K_D = 10 N s/m) while a simulated hand, a pure force source, pushes for 12 s "
        "with a multisine (four 2.5 N sines per axis, 0.5-4.3 Hz); F = m x'' + b x' + k x + c "
        "is fitted per axis to the hand's true force and the handle's true motion. Stable: no "
        "safety stop, velocity above the push band < 10 % (RMS) during the push, at rest after "
        "it. Force sources: h(I) (the calibration above), an ideal F/T sensor, none.\n\n"
     << "| M_d [kg] | h(I): felt [kg] | stable | F/T sensor: felt [kg] | stable | none: felt "
        "[kg] | stable |\n|---|---|---|---|---|---|---|\n";
  nlohmann::ordered_json am = nlohmann::ordered_json::array();
  double lambda_true = 0.0;
  for (double mdk : {0.0, 1.5, 1.0, 0.6}) {
    md << "| " << (mdk == 0.0 ? std::string("Λ (model)") : fixed(mdk, 1));
    for (auto src : {ForceSourceKind::kCurrent, ForceSourceKind::kSensor, ForceSourceKind::kNone}) {
      const auto r = run_apparent_mass(dev, ctx.seed, rec, mdk, src);
      lambda_true = r.lambda_true_kg.mean();
      md << " | " << fixed(r.apparent_mass_kg, 3) << " | " << (r.stable ? "yes" : "**no**");
      am.push_back(apparent_mass_json(r));
      if (mdk == 1.0 && src == ForceSourceKind::kCurrent)
        plot_apparent_mass(r, dev, ctx.fig + "/zollo_apparent_mass_current.png", ctx.work);
    }
    md << " |\n";
  }
  md << "\nThis unit's Λ (truth) is " << fixed(lambda_true, 3) << " kg. Without force feedback "
     << "the hand pushes the robot's own mass (less the sampled loop's lag: the damping term "
     << "(Λ/M_d) K_D acts on a velocity ~11 ms old, zero-order hold, encoder difference and "
     << "filter, and takes ~(Λ/M_d) K_D x 11 ms off the felt mass); h(I) and the F/T sensor "
     << "bring it to M_d (h(I)'s own lag adds a little back). The smallest stable M_d (grid from 2 "
        "kg down, then "
     << "bisection):\n\n"
     << "| force fed back | latency 0 (zero-order hold only) | one control period (10 ms) "
        "|\n|---|---|---|\n";
  const auto dev_lat = model::load_device("cbm-motus", {"sensing.latency_s=0.01"});
  nlohmann::ordered_json scans = nlohmann::ordered_json::array();
  for (auto src : {ForceSourceKind::kCurrent, ForceSourceKind::kSensor}) {
    const auto s0 = scan_desired_mass(dev, ctx.seed, rec, src);
    const auto s1 = scan_desired_mass(dev_lat, ctx.seed, rec, src);
    md << "| " << (src == ForceSourceKind::kCurrent ? "h(I), eq. (22)" : "ideal F/T sensor")
       << " | " << fixed(s0.smallest_stable_kg, 3) << " kg (unstable at "
       << fixed(s0.first_unstable_kg, 3) << ") | " << fixed(s1.smallest_stable_kg, 3)
       << " kg (unstable at " << fixed(s1.first_unstable_kg, 3) << ") |\n";
    scans.push_back(mass_scan_json(s0));
    scans.push_back(mass_scan_json(s1));
  }
  md << "\nh(I) is an acceleration-based estimate (the current only says what was commanded; "
        "the force is the acceleration it did not explain), filtered and a tick late: below "
        "about a quarter of Λ its delayed feedback, amplified by Λ/M_d - 1, sets the loop "
        "chattering through the free-motion band, with or without the extra period of "
        "latency; the ideal sensor goes four to ten times lower. The paper does not state its "
        "M_d.\n\n"
     << "![apparent mass](fig/zollo_apparent_mass_current.png)\n\n";
  ctx.summary["apparent_mass"] = {{"runs", am}, {"scans", scans}};
  ctx.summary["constrained_md_1kg"] = t3md;
  ctx.summary["calibration"] = {{"friction", identify_friction_json(rec, dev)},
                                {"force_current", identify_force_current_json(rec)}};
  ctx.summary["backdrive"] = {{"compensated", backdrive_json(bd)},
                              {"uncompensated", backdrive_json(bd_nc)}};
  ctx.summary["constrained"] = t3;
}

}  // namespace rehab::experiments
