// `rehab backdrive`: the resistance a patient feels (Zollo 2011 Table 2, minimum achievable force).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_backdrive(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "backdrive",
      "Table 2: a simulated person drags the handle at 0.02 m/s along +-x and +-y with the "
      "controller at zero stiffness (K_P = K_D = 0, inverse dynamics, identified friction "
      "compensation unless --no-friction-comp). min_force_n = mean steady hand force; "
      "breakaway_force_n = hand force at which the handle leaves rest (reported, not a target: "
      "at rest no velocity sign tells the compensation which way to push). Without "
      "--calibration the power-on friction calibration runs first");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto no_comp = std::make_shared<bool>(false);
  sub->add_flag("--no-friction-comp", *no_comp, "switch friction compensation off");
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify`) to use instead of "
                  "calibrating now");
  sub->callback([o, no_comp] {
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "impedance", "endpoint_subject"},
                            "backdrive");
    if (o->calibration.empty()) model::require_features(dev, {"zollo_calibration"}, "backdrive");
    const auto out = open_output(*o);
    const auto rec = record_stop(out.get(), *o, dev, "backdrive (calibration)", [&] {
      return experiments::obtain_calibration(dev, o->seed, o->calibration, false);
    });
    const auto r = experiments::run_backdrive(dev, o->seed, rec.friction_model(), !*no_comp);
    const auto j = experiments::backdrive_json(r);
    note_result(j);
    if (out) {
      for (size_t i = 0; i < r.drags.size(); ++i)
        out->write_series(r.drags[i].log, "backdrive_" + std::to_string(i));
      if (o->calibration.empty())
        experiments::write_calibration(rec, out->path("calibration.json"));
      write_metadata(out.get(), *o, dev, "backdrive", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Backdrivability of " << dev.config.name << " at " << r.speed_mps
              << " m/s, zero stiffness, friction compensation " << (*no_comp ? "off" : "on") << "\n"
              << std::left << std::setw(11) << "direction" << std::setw(22) << "steady force [N]"
              << "breakaway force [N]\n";
    for (size_t i = 0; i < r.drag_names.size(); ++i)
      std::cout << std::setw(11) << r.drag_names[i] << std::setw(22) << std::setprecision(4)
                << r.drag_force_n[i] << r.breakaway_n[i] << "\n";
    std::cout << std::setw(11) << "mean" << std::setw(22) << r.min_force_n << r.breakaway_force_n
              << "\npaper (Table 2): min achievable force 0.26 N compensated, 3.16 N not\n";
  });
}

}  // namespace rehab::cli
