// `rehab reproduce`, Zollo 2011 sec. 4 and 6: the power-on calibration (eq. 11, 16, 22, 23,
// Fig. 7, 8), backdrivability (Table 2) and the constrained task (Table 3, Fig. 10).
#include <cmath>

#include "rehab/experiments/calibration.hpp"
#include "rehab/experiments/reproduce.hpp"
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
     << "are the Coulomb friction of each direction. The paper's steeper slopes (−10 N/A) and "
     << "larger intercepts come from regressing the raw current. Mean |F/T − h(I)| over all "
     << "moves: " << fixed(fc.mean_abs_error_n, 3) << " N (paper: 0.30 to 1.37 N); against the "
     << "true string force " << fixed(fc.mean_abs_error_truth_n, 3) << " N.\n\n"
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
  ctx.summary["calibration"] = {{"friction", identify_friction_json(rec, dev)},
                                {"force_current", identify_force_current_json(rec)}};
  ctx.summary["backdrive"] = {{"compensated", backdrive_json(bd)},
                              {"uncompensated", backdrive_json(bd_nc)}};
  ctx.summary["constrained"] = t3;
}

}  // namespace rehab::experiments
