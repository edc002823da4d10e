// `rehab apparent-mass`: the mass a hand feels at the handle under impedance control with force
// feedback (Zollo 2011 eq. 18-22): h(I) from the motor currents, an ideal F/T sensor, or none.
#include <cmath>
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/apparent_mass.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_apparent_mass(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "apparent-mass",
      "The mass the hand feels: the handle is held by eq. (18)-(20) with M_d = --desired-mass "
      "while a simulated hand (a pure force source) pushes with a 12 s multisine (4 x 2.5 N per "
      "axis, 0.5-4.3 Hz); F = m x'' + b x' + k x + c is fitted per axis to the hand's true force "
      "and the handle's true motion. --force-source current feeds back h(I) of eq. (22), sensor "
      "an ideal F/T sensor, none h = 0 (then the hand feels Lambda). stable: no safety stop, the "
      "handle velocity above the push band under 10 % (RMS) during the push, and the handle at "
      "rest (RMS speed < 2 mm/s) in the last second. --scan lowers M_d from 2 "
      "kg until unstable and reports the smallest stable M_d. Without --calibration the "
      "power-on calibration runs first");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto md_opt = std::make_shared<std::optional<double>>();
  auto source = std::make_shared<std::string>("current");
  auto scan = std::make_shared<bool>(false);
  add_number(sub, "--desired-mass", *md_opt,
             "M_d [kg], 0 for Lambda(q) (no inertia shaping); default: the device's "
             "controller.desired_mass_kg",
             0.0, 100.0);
  sub->add_option("--force-source", *source,
                  "h fed back: current (h(I), eq. 22), sensor (ideal F/T sensor), none (h = 0); "
                  "default current")
      ->check(CLI::IsMember({"current", "sensor", "none"}));
  sub->add_flag("--scan", *scan,
                "find the smallest stable M_d (grid 2 kg down to 0.05 kg, then bisection); "
                "--desired-mass is then not used");
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify force-current`)");
  sub->callback([o, md_opt, source, scan] {
    const auto kind = experiments::parse_force_source(*source, "--force-source");
    if (*scan && md_opt->has_value())
      throw ConfigError("", "--scan", "--scan tries its own M_d; drop --desired-mass");
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "impedance"}, "apparent-mass");
    if (o->calibration.empty())
      model::require_features(dev, {"zollo_calibration"}, "apparent-mass");
    const double md = md_opt->value_or(dev.params.non_negative("controller.desired_mass_kg"));
    const auto out = open_output(*o);
    const bool need_fc = kind == experiments::ForceSourceKind::kCurrent;
    const auto rec = record_stop(out.get(), *o, dev, "apparent-mass (calibration)", [&] {
      return experiments::obtain_calibration(dev, o->seed, o->calibration, need_fc);
    });
    if (*scan) {
      const auto s = experiments::scan_desired_mass(dev, o->seed, rec, kind);
      const auto j = experiments::mass_scan_json(s);
      note_result(j);
      if (out) {
        if (o->calibration.empty())
          experiments::write_calibration(rec, out->path("calibration.json"));
        write_metadata(out.get(), *o, dev, "apparent-mass --scan", j);
        out->commit();
      }
      if (o->json) {
        print_json(j);
        return;
      }
      std::cout << "Apparent mass scan on " << dev.config.name << ", " << *source
                << " force feedback, latency " << s.runs.front().latency_s << " s\n"
                << std::left << std::setw(16) << "M_d [kg]" << std::setw(20) << "apparent [kg]"
                << "stable\n";
      for (const auto& r : s.runs)
        std::cout << std::setw(16) << std::setprecision(4) << r.desired_mass_kg << std::setw(20)
                  << r.apparent_mass_kg << (r.stable ? "yes" : "no") << "\n";
      std::cout << "smallest stable M_d: " << s.smallest_stable_kg << " kg\n";
      return;
    }
    const auto r = experiments::run_apparent_mass(dev, o->seed, rec, md, kind);
    // A safety stop is this experiment's finding (the loop went unstable), not a failed run:
    // it is reported as stable = false with its cause.
    auto j = experiments::apparent_mass_json(r);
    if (!r.completed) j["safety_stop"] = r.episode.trip.describe(dev.config);
    note_result(j);
    if (out) {
      out->write_series(r.episode.log, "apparent_mass");
      if (r.completed)
        experiments::plot_apparent_mass(r, dev, out->path("apparent_mass.png"), out->dir());
      if (o->calibration.empty())
        experiments::write_calibration(rec, out->path("calibration.json"));
      write_metadata(out.get(), *o, dev, "apparent-mass", j, r.completed);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Apparent mass on " << dev.config.name << ", " << *source
              << " force feedback, M_d = " << r.desired_mass_kg << " kg"
              << (r.desired_is_lambda ? " (Lambda of the model)" : "") << "\n";
    if (!r.completed) {
      std::cout << "stable              no: " << j["safety_stop"].get<std::string>() << "\n";
      return;
    }
    std::cout << std::setprecision(4) << "identified mass     " << r.apparent_mass_kg
              << " kg (per axis";
    for (int a = 0; a < r.mass_kg.size(); ++a) std::cout << " " << r.mass_kg[a];
    std::cout << "; unit's Lambda";
    for (int a = 0; a < r.lambda_true_kg.size(); ++a) std::cout << " " << r.lambda_true_kg[a];
    std::cout << " kg)\nstable              " << (r.stable ? "yes" : "no") << " (RMS speed at rest "
              << r.quiet_rms_velocity_mps << " m/s)\n"
              << "force fed back      RMS error " << r.force_rms_error_n << " N\n";
  });
}

}  // namespace rehab::cli
