// `rehab clock`: the clock exercise under inverse-dynamics impedance control (Zollo 2011 sec. 6.2,
// Table 1, Fig. 9).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_clock(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "clock",
      "clock exercise: P1 -> P2..P9 -> P1 minimum-jerk moves under inverse-dynamics impedance "
      "control (Zollo 2011 eq. 18-20); reports the mean and max position error per target");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  add_series_format(sub, *o);
  add_robot(sub, *o);
  auto no_comp = std::make_shared<bool>(false);
  auto kp = std::make_shared<std::optional<double>>();
  auto kd = std::make_shared<std::optional<double>>();
  sub->add_flag("--no-friction-comp", *no_comp, "switch friction compensation off");
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify`) whose identified "
                  "friction the compensation uses; without it the power-on friction calibration "
                  "runs first (Zollo sec. 4)");
  add_number(sub, "--kp", *kp,
             "task stiffness K_P [N/m] on every axis, 0 to 10000 (default: controller.kp)", 0.0,
             1e4);
  add_number(sub, "--kd", *kd,
             "task damping K_D [N s/m] on every axis, 0 to 1000 (default: controller.kd)", 0.0,
             1e3);
  sub->callback([o, no_comp, kp, kd] {
    std::vector<model::Override> extra;
    auto probe = load(*o);
    const int m = static_cast<int>(probe.config.task_axes.size());
    if (*kp) extra.push_back({"controller.kp=" + repeat_list(**kp, m), "--kp"});
    if (*kd) extra.push_back({"controller.kd=" + repeat_list(**kd, m), "--kd"});
    if (*no_comp) extra.push_back({"controller.friction_compensation=false", "--no-friction-comp"});
    const auto dev = load(*o, extra);
    model::require_features(dev, {"velocity_estimate", "impedance", "clock"}, "clock");
    // Across the transport the power-on calibration (which runs in process) would calibrate a
    // different robot than the one driven: a record of that robot is needed.
    const bool remote_uncalibrated = !o->robot.empty() && o->calibration.empty();
    if (remote_uncalibrated && !*no_comp)
      throw ConfigError("--robot", "",
                        "friction compensation on a robot across the transport needs its "
                        "calibration record: --calibration FILE (from `rehab identify` on that "
                        "unit) or --calibration latest, or --no-friction-comp");
    if (o->calibration.empty() && !remote_uncalibrated)
      model::require_features(dev, {"zollo_calibration"}, "clock");
    const auto out = open_output(*o);
    // Friction compensation with the identified friction, as the robot does after power-on.
    const auto rec =
        remote_uncalibrated
            ? experiments::CalibrationRecord{}
            : record_stop(out.get(), *o, dev, "clock (calibration)", [&] {
                return experiments::obtain_calibration(dev, o->seed, o->calibration, false);
              });
    const auto friction = remote_uncalibrated ? dev.config.model_friction : rec.friction_model();
    const auto run = experiments::run_clock(dev, o->seed, &friction, o->robot);
    if (!o->robot.empty()) {  // the unit the robot reported when it connected
      std::optional<io::CalibrationUnit> reported;
      if (!run.robot_unit.empty()) reported = io::CalibrationUnit{run.robot_device, run.robot_unit};
      check_calibration_unit(*o, dev.config.name, reported);
    }
    const auto j = experiments::clock_json(run);
    note_result(j, &run.episode.log);  // the episode log is kept as the trial's time series
    if (out) {
      out->write_series(run.episode.log, "clock");
      // After a safety stop the stop's cause is the error; a plot that cannot be drawn is a
      // warning.
      if (const auto w = out->draw_plot(out->path("clock.png"), run.episode.completed, [&] {
            experiments::plot_clock(
                run, dev, out->path("clock.png"), out->dir(),
                std::string("Clock exercise, friction compensation ") + (*no_comp ? "off" : "on"));
          }))
        std::cerr << "rehab: warning: " << *w << std::endl;
      if (o->calibration.empty() && !remote_uncalibrated)
        experiments::write_calibration(rec, out->path("calibration.json"));
      write_metadata(out.get(), *o, dev, "clock", j, run.episode.completed);
      out->commit();
    }
    if (!run.episode.completed)
      throw RunFailure(run.episode.trip.describe(dev.config) + " (clock exercise aborted)");
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Clock exercise on " << dev.config.name << ", friction compensation "
              << (*no_comp ? "off" : "on") << "\n"
              << std::left << std::setw(8) << "target" << std::setw(18) << "mean error [m]"
              << "max error [m]\n";
    for (const auto& s : run.report.segments)
      std::cout << std::setw(8) << s.name << std::setw(18) << std::setprecision(4) << s.mean
                << s.max << "\n";
    std::cout << std::setw(8) << "all" << std::setw(18) << run.report.mean << run.report.max
              << "\n";
  });
}

}  // namespace rehab::cli
