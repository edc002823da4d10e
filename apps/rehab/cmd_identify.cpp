// `rehab identify friction|force-current`: the power-on calibration of Zollo 2011 (sec. 4, 6.1)
// run on the simulated robot. Writes the calibration record under --out (calibration.json),
// reusable with `--calibration FILE` by clock, backdrive and constrained.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {
namespace {

void print_vec(const std::string& label, const std::vector<double>& v, const std::string& unit) {
  std::cout << std::left << std::setw(34) << label;
  for (double x : v) std::cout << std::setw(10) << std::setprecision(4) << x;
  std::cout << unit << "\n";
}

std::vector<double> to_std(const VecJ& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

void register_identify(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "identify",
      "power-on calibration (Zollo 2011): `friction` (static friction from current ramps, eq. "
      "9-11; viscous friction by least squares, eq. 12-16) or `force-current` (force from motor "
      "current with hanging masses and an F/T sensor, eq. 22-23, thresholds of sec. 6.2). "
      "--out DIR writes DIR/calibration.json for --calibration (on the TTI-Exo: the ramp friction "
      "identification of Ugurlu 2015 sec. III-D, read by passive, active and assist)");
  sub->require_subcommand(1);

  auto* fr = sub->add_subcommand(
      "friction",
      "identify static and viscous friction per axis. JSON: static_n (mean over N trials of the "
      "breakaway force, both directions averaged), static_ci_n (Student-t 95 % half width), "
      "viscous_ns_per_m, and truth: the plant's values for scoring (static = mean of the two "
      "directions' breakaway force = coulomb x stribeck_ratio; viscous = mean of both directions)");
  auto fo = std::make_shared<CommonOptions>();
  add_common(fr, *fo);
  fr->callback([fo] {
    const auto dev = load(*fo);
    if (dev.config.command == model::CommandInterface::kJointTorque) {
      // Ugurlu 2015 sec. III-D: ramp identification of a torque-controlled exoskeleton.
      model::require_features(dev, {"velocity_estimate", "ramp_identification"},
                              "identify friction");
      const auto out = open_output(*fo);
      const auto r = experiments::identify_exo_friction(dev, fo->seed);
      const auto j = experiments::exo_friction_json(r, dev);
      note_calibration(dev, "exo-friction", experiments::exo_calibration_json(r, dev, fo->seed));
      note_result(j);
      if (out) {
        io::write_file_atomic(out->path("friction_samples.csv"),
                              experiments::exo_friction_samples_csv(r, dev));
        experiments::plot_exo_friction(r, dev, out->path("ugurlu_fig5_friction.png"),
                                       out->path("ugurlu_fig6_residual.png"), out->dir());
        io::write_file_atomic(out->path("calibration.json"),
                              experiments::exo_calibration_json(r, dev, fo->seed).dump(2) + "\n");
        write_metadata(out.get(), *fo, dev, "identify friction", j);
        out->commit();
      }
      if (fo->json)
        print_json(j);
      else
        experiments::print_exo_friction_table(r, dev, fo->seed);
      return;
    }
    model::require_features(dev, {"velocity_estimate", "zollo_calibration"}, "identify friction");
    const auto out = open_output(*fo);
    const auto rec = experiments::run_calibration(dev, fo->seed, false);
    const auto j = experiments::identify_friction_json(rec, dev);
    note_calibration(dev, "friction", experiments::calibration_json(rec));
    note_result(j);
    if (out) {
      experiments::write_calibration(rec, out->path("calibration.json"));
      write_metadata(out.get(), *fo, dev, "identify friction", j);
      out->commit();
    }
    if (fo->json) {
      print_json(j);
      return;
    }
    const auto truth = experiments::friction_truth_json(dev, fo->seed);
    std::cout << "Friction identification on " << dev.config.name << " (Zollo 2011 sec. 4), seed "
              << fo->seed << "\n";
    std::cout << std::left << std::setw(34) << "axis";
    for (const auto& jn : dev.config.joint_names) std::cout << std::setw(10) << jn;
    std::cout << "\n";
    print_vec("static friction F_s [N]", to_std(rec.static_friction.static_n), "");
    print_vec("  95 % interval +- [N]", to_std(rec.static_friction.static_ci_n), "");
    print_vec("  plant truth [N]", truth["static_n"].get<std::vector<double>>(), "");
    print_vec("  paper eq. (11) [N]", {2.02, 2.43}, "(+- 0.24, 0.32)");
    print_vec("viscous friction F_v [N s/m]", to_std(rec.viscous_friction.viscous), "");
    print_vec("  plant truth [N s/m]", truth["viscous_ns_per_m"].get<std::vector<double>>(), "");
    print_vec("  paper eq. (16) [N s/m]", {3.42, 4.59}, "");
    print_vec("sliding Coulomb level [N]", to_std(rec.viscous_friction.coulomb), "");
    print_vec("LS residual rms [N]", to_std(rec.viscous_friction.residual_rms), "");
  });

  auto* ct = sub->add_subcommand(
      "crosstalk",
      "Rehab-Exos torque sensors' crosstalk calibration (sec. II-B): 414 static poses, one "
      "network per joint (J1, J2, J4: 4 angles and the gravity torque in, 7 sigmoid units) "
      "trained on 70 %, validated on 20 %, tested on 10 %. JSON: r_test (the smallest test R), "
      "residual_rms_before_nm and residual_rms_after_nm on the test poses [N m]. With --out, "
      "the networks are kept as crosstalk_calibration.json for the experiments' --calibration");
  auto cto = std::make_shared<CommonOptions>();
  cto->device = "rehab-exos";
  add_common(ct, *cto);
  ct->callback([cto] {
    const auto dev = load(*cto);
    const auto out = open_output(*cto);
    const auto c = experiments::identify_crosstalk(dev, cto->seed);
    const auto j = experiments::crosstalk_json(c);
    note_calibration(dev, c);
    note_result(j);
    if (out) {
      experiments::plot_crosstalk(c, out->path("crosstalk.png"), out->dir());
      experiments::write_crosstalk_calibration(c, out->path("crosstalk_calibration.json"));
      write_metadata(out.get(), *cto, dev, "identify crosstalk", j);
      out->commit();
    }
    if (cto->json) {
      print_json(j);
      return;
    }
    std::cout << "Torque-sensor crosstalk on " << dev.config.name << ", " << c.poses
              << " poses, seed " << cto->seed
              << "\njoint  R (test)  residual RMS before -> after [N m]\n";
    for (const auto& cj : c.joints)
      std::cout << "  " << cj.name << "   " << cj.report.r_test << "   "
                << cj.report.rms_before_test << " -> " << cj.report.rms_after_test << "\n";
    std::cout << "  all  R >= " << c.r_test << " (paper 0.99)   " << c.residual_rms_before_nm
              << " -> " << c.residual_rms_after_nm << "\n";
  });

  auto* fc = sub->add_subcommand(
      "force-current",
      "identify the force/current lines h = slope I + intercept for motion towards x+, x-, y+, "
      "y- (eq. 22) from 500 moves in free motion and with 0.2-2 kg hanging from a pulley string, "
      "the single-axis slopes (eq. 23) and the free-motion current thresholds (sec. 6.2); "
      "mean_abs_error_n = mean |F/T - h(I)| over the moves (Fig. 8). Runs the friction "
      "identification first (the current is corrected by the identified F_v)");
  auto co = std::make_shared<CommonOptions>();
  add_common(fc, *co);
  fc->callback([co] {
    const auto dev = load(*co);
    model::require_features(dev, {"velocity_estimate", "zollo_calibration"},
                            "identify force-current");
    const auto out = open_output(*co);
    const auto rec = experiments::run_calibration(dev, co->seed, true);
    const auto j = experiments::identify_force_current_json(rec);
    note_calibration(dev, "force-current", experiments::calibration_json(rec));
    note_result(j);
    if (out) {
      experiments::write_calibration(rec, out->path("calibration.json"));
      experiments::plot_force_current(rec, out->path("fig7_regressions.png"),
                                      out->path("fig8_force_error.png"), out->dir());
      write_metadata(out.get(), *co, dev, "identify force-current", j);
      out->commit();
    }
    if (co->json) {
      print_json(j);
      return;
    }
    const auto& f = rec.force_current;
    std::cout << "Force/current relation on " << dev.config.name << " (Zollo 2011 eq. 22), "
              << f.moves << " moves, seed " << co->seed << "\n"
              << std::left << std::setw(8) << "line" << std::setw(16) << "slope [N/A]"
              << std::setw(16) << "intercept [N]" << std::setw(10) << "R"
              << "paper slope, intercept\n";
    const char* paper[4] = {"-9.84, 3.73", "-10.42, -4.73", "-10.94, 4.58", "-9.97, -5.29"};
    for (int jn = 0; jn < dev.config.dofs; ++jn)
      for (int d = 0; d < 2; ++d) {
        const double s = d == 0 ? f.model.slope_pos[jn] : f.model.slope_neg[jn];
        const double c = d == 0 ? f.model.intercept_pos[jn] : f.model.intercept_neg[jn];
        const double r = d == 0 ? f.r_pos[jn] : f.r_neg[jn];
        std::cout << std::setw(8) << (dev.config.joint_names[jn] + (d == 0 ? "+" : "-"))
                  << std::setw(16) << std::setprecision(4) << s << std::setw(16) << c
                  << std::setw(10) << r << (jn < 2 ? paper[2 * jn + d] : "") << "\n";
      }
    print_vec("single-axis slope (eq. 23) [N/A]", to_std(f.single_axis_slope),
              "(paper -10.13, -10.46)");
    print_vec("free-motion thresholds [A]", to_std(f.model.threshold_a), "(paper 0.57, 0.62)");
    std::cout << "mean |F/T - h(I)| = " << f.mean_abs_error_n
              << " N (paper: 0.30 to 1.37 N); against the true string force "
              << f.mean_abs_error_truth_n << " N\n";
  });
}

}  // namespace rehab::cli
