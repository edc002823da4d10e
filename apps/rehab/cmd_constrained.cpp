// `rehab constrained`: the clock with a hanging mass under current-based impedance control
// (Zollo 2011 sec. 6.2, Table 3, Fig. 10).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_constrained(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "constrained",
      "Table 3 / Fig. 10: the clock exercise with a mass hanging from a string (pulling towards "
      "-y) under current-based impedance control, eq. (18)-(22) with h = h(I) from the "
      "force-current calibration. max_error_m: largest |x_d - x|; max_force_n: largest |h(I)|; "
      "true_max_force_n: largest true string force. Without --calibration the full power-on "
      "calibration runs first");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto mass_opt = std::make_shared<std::optional<double>>();
  auto kp_opt = std::make_shared<std::optional<double>>();
  auto kd_opt = std::make_shared<std::optional<double>>();
  add_number(sub, "--mass", *mass_opt, "hanging mass [kg], 0 to 20 (default 1)", 0.0, 20.0);
  add_number(sub, "--kp", *kp_opt,
             "task stiffness K_P [N/m] on every axis, 0 to 10000 (default 100)", 0.0, 1e4);
  add_number(sub, "--kd", *kd_opt, "task damping K_D [N s/m] on every axis, 0 to 1000 (default 10)",
             0.0, 1e3);
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify force-current`)");
  sub->callback([o, mass_opt, kp_opt, kd_opt] {
    // Table 3's conditions: 1 kg, K_P = 100 N/m, K_D = 10 N s/m unless given.
    const auto mass = std::make_shared<double>(mass_opt->value_or(1.0));
    const auto kp = std::make_shared<double>(kp_opt->value_or(100.0));
    const auto kd = std::make_shared<double>(kd_opt->value_or(10.0));
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "impedance", "clock"}, "constrained");
    if (o->calibration.empty()) model::require_features(dev, {"zollo_calibration"}, "constrained");
    const auto out = open_output(*o);
    const auto rec = record_stop(out.get(), *o, dev, "constrained (calibration)", [&] {
      return experiments::obtain_calibration(dev, o->seed, o->calibration, true);
    });
    const auto r = experiments::run_constrained(dev, o->seed, rec, *mass, *kp, *kd);
    const auto j = experiments::constrained_json(r);
    note_result(j);
    if (out) {
      out->write_series(r.episode.log, "constrained");
      // After a safety stop the stop's cause is the error; a plot that cannot be drawn is a
      // warning.
      if (const auto w = out->draw_plot(out->path("fig10_constrained.png"), r.completed, [&] {
            experiments::plot_constrained(r, dev, out->path("fig10_constrained.png"), out->dir());
          }))
        std::cerr << "rehab: warning: " << *w << std::endl;
      if (o->calibration.empty())
        experiments::write_calibration(rec, out->path("calibration.json"));
      write_metadata(out.get(), *o, dev, "constrained", j, r.completed);
      out->commit();
    }
    if (!r.completed)
      throw RunFailure(r.episode.trip.describe(dev.config) + " (constrained task aborted)");
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Constrained clock on " << dev.config.name << ": " << *mass << " kg, K_P = " << *kp
              << " N/m, K_D = " << *kd << " N s/m (clock radius " << r.radius_m << " m, shifted +"
              << r.centre_offset_m << " m in y)\n"
              << "max position error  " << std::setprecision(4) << r.max_error_m << " m\n"
              << "max force h(I)      " << r.max_force_n << " N (true " << r.true_max_force_n
              << " N)\n"
              << "paper (Table 3): 0.5 kg 0.125 m / 7.81 N and 0.117 m / 20.7 N; 1 kg 0.132 m / "
                 "8.40 N and 0.127 m / 21.41 N at K_P 40 / 100\n";
  });
}

}  // namespace rehab::cli
