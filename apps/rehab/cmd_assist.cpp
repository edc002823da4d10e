// `rehab assist`: power assistance on the TTI-Exo (Ugurlu 2015 sec. IV-B3, Fig. 13): the wearer
// lifts a dumbbell up and down; no exoskeleton, gravity compensation of robot, arm and load, or
// full compensation. --estimate-load weighs the load first instead of being told its mass.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_assist(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "assist",
      "power assistance (Ugurlu 2015): dumbbell lifts; JSON: effort_rms (RMS over joints of "
      "RMS muscle torque / maximum voluntary torque), effort_rms_per_joint, and load_estimate_kg "
      "with --estimate-load");
  auto o = std::make_shared<CommonOptions>();
  o->device = "tti-exo";
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto mode = std::make_shared<std::string>("full");
  auto load_kg = std::make_shared<std::optional<double>>();
  auto estimate = std::make_shared<bool>(false);
  sub->add_option("--mode", *mode, "no-exo | gravity | full")
      ->capture_default_str()
      ->check(CLI::IsMember({"no-exo", "gravity", "full"}));
  add_number(sub, "--load-kg", *load_kg,
             "dumbbell mass [kg], 0 to 10 (Ugurlu Table I; default exercise.assist.load_kg); with "
             "--estimate-load the true mass the person holds, hidden from the controller",
             0.0, 10.0);
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify friction --device "
                  "tti-exo`); without it the calibration (drive gains, friction ramps) runs first");
  sub->add_flag("--estimate-load", *estimate, "weigh the load first and assist with the estimate");
  sub->callback([o, mode, load_kg, estimate] {
    const auto m = experiments::parse_assist_mode(*mode);
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "joint_control", "assist", "wearer"},
                            "assist");
    if (o->calibration.empty()) model::require_features(dev, {"ramp_identification"}, "assist");
    const double load =
        load_kg->has_value() ? **load_kg : dev.params.non_negative("exercise.assist.load_kg");
    experiments::check_assist_load(dev, load);  // before the calibration and any output
    const auto out = open_output(*o);
    const auto calibration = record_stop(out.get(), *o, dev, "assist (calibration)", [&] {
      return experiments::obtain_exo_calibration(dev, o->seed, o->calibration);
    });
    const auto run = record_stop(out.get(), *o, dev, "assist --mode " + *mode, [&] {
      return experiments::run_assist(dev, o->seed, m, load, *estimate, calibration);
    });
    const auto j = experiments::assist_json(run);
    note_result(j);
    if (out) {
      std::vector<experiments::AssistRun> runs;
      for (auto mm : {experiments::AssistMode::kNoExo, experiments::AssistMode::kGravity,
                      experiments::AssistMode::kFull})
        runs.push_back(
            mm == m ? run
                    : experiments::run_assist(dev, o->seed, mm, load, *estimate, calibration));
      core::TrialLog series;
      series.add_column("t", "s");
      for (const auto& r : runs)
        for (const auto& jn : dev.config.joint_names)
          series.add_column(experiments::assist_mode_name(r.mode) + "_effort_" + jn, "1");
      for (size_t k = 0; k < runs[0].t.size(); ++k) {
        const size_t row = series.new_row();
        int c = 0;
        series.set(row, c++, runs[0].t[k]);
        for (const auto& r : runs)
          for (const auto& e : r.effort) series.set(row, c++, k < e.size() ? e[k] : 0.0);
      }
      out->write_series(series, "assist");
      experiments::plot_assist(runs, out->path("ugurlu_fig13_effort.png"), out->dir());
      write_metadata(out.get(), *o, dev, "assist --mode " + *mode, j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Power assistance on " << dev.config.name << ", mode '" << *mode << "', " << load
              << " kg load, seed " << o->seed << "\n";
    if (run.estimated) std::cout << "weighed load estimate: " << run.load_estimate_kg << " kg\n";
    std::cout << "effort (RMS muscle torque / MVT): " << std::setprecision(4) << run.effort_rms
              << "  per joint [shoulder, elbow]: " << run.effort_per_joint[0] << ", "
              << run.effort_per_joint[1] << "\n"
              << "paper (normalized EMG): full vs no exoskeleton -72 to -85 %, full vs gravity "
                 "-17 to -25 %\n";
  });
}

}  // namespace rehab::cli
