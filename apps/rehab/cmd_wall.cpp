// `rehab wall`: haptic rendering of a virtual wall with a joint torque controller as the inner
// loop (Rehab-Exos sec. V-B, eq. 29, Table VIII, Fig. 15-16).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/rehab_exos/haptic_rendering.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_wall(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "wall",
      "Haptic rendering of a slanted virtual wall (Rehab-Exos sec. V-B, eq. 29): an impedance "
      "loop around the chosen joint torque controller renders stiffness K and damping D while a "
      "simulated experimenter holding the handle slides on it (T1 moderate, T2 high force) and "
      "strikes it (T3 moderate, T4 fast). Scored against the hand's true force: mean force-error "
      "norm, normal-component error and angle (Fig. 16), and stability (docs/REHAB_EXOS.md)");
  auto o = std::make_shared<CommonOptions>();
  o->device = "rehab-exos";
  add_common(sub, *o);
  auto controller = std::make_shared<std::string>("jtfc1");
  sub->add_option("--controller", *controller,
                  "inner joint torque controller: jtfc1 (full state, eq. 23), jtfc2 (basic, "
                  "eq. 27) or jtfc3 (passivity based, eq. 28)")
      ->check(CLI::IsMember({"jtfc1", "jtfc2", "jtfc3"}));
  auto stiffness = std::make_shared<std::optional<double>>();
  auto damping = std::make_shared<std::optional<double>>();
  add_number(sub, "--stiffness", *stiffness, "wall stiffness K [N/m] (default 40000)", 1.0, 1e6);
  add_number(sub, "--damping", *damping, "wall damping D [N s/m] (default 10)", 0.0, 1e4);
  add_crosstalk_calibration(sub, *o);
  sub->callback([o, controller, stiffness, damping] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    const auto law = control::torque_law_from_name(*controller, "--controller");
    const auto cal = crosstalk_calibration(*o, dev, out.get());
    const auto r = experiments::run_wall(dev, o->seed, law, stiffness->value_or(40000.0),
                                         damping->value_or(10.0), cal);
    const auto j = experiments::wall_json(r);
    note_result(j);
    if (out) {
      experiments::plot_wall(r, out->path("wall.png"), out->dir());
      write_metadata(out.get(), *o, dev, "wall", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << std::fixed << std::setprecision(2) << *controller << ", K " << r.stiffness / 1000.0
              << " kN/m, D " << r.damping << " N s/m: " << (r.stable ? "stable" : "NOT stable")
              << "\n"
              << "trial  force error [N]  normal error [N]  angle [deg]  mean normal [N]  peak "
                 "[N]  peak slope [N/s]  mean slope [N/s]\n";
    for (const auto& t : r.trials)
      std::cout << std::setw(5) << t.name << std::setw(17) << t.force_error_norm_n << std::setw(18)
                << t.normal_error_n << std::setw(13) << t.angle_error_deg << std::setw(17)
                << t.mean_normal_force_n << std::setw(10) << t.peak_normal_force_n << std::setw(18)
                << t.peak_slope_n_per_s << std::setw(18) << t.mean_slope_n_per_s
                << (t.stable ? "" : "  unstable: " + t.stop_reason) << "\n";
    std::cout << "  all" << std::setw(17) << r.force_error_norm_n << std::setw(18)
              << r.normal_error_n << std::setw(13) << r.angle_error_deg << "\n";
  });
}

}  // namespace rehab::cli
