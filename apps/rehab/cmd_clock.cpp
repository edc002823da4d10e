// `rehab clock`: the clock exercise under inverse-dynamics impedance control (Zollo 2011 sec. 6.2,
// Table 1, Fig. 9).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/calibration.hpp"
#include "rehab/experiments/planar.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_clock(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "clock",
      "clock exercise: P1 -> P2..P9 -> P1 minimum-jerk moves under inverse-dynamics impedance "
      "control (Zollo 2011 eq. 18-20); reports the mean and max position error per target");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  auto no_comp = std::make_shared<bool>(false);
  auto kp = std::make_shared<double>(-1.0);
  auto kd = std::make_shared<double>(-1.0);
  sub->add_flag("--no-friction-comp", *no_comp, "switch friction compensation off");
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify`) whose identified "
                  "friction the compensation uses; without it the power-on friction calibration "
                  "runs first (Zollo sec. 4)");
  sub->add_option("--kp", *kp, "task stiffness K_P [N/m] on every axis (default: device file)");
  sub->add_option("--kd", *kd, "task damping K_D [N s/m] on every axis (default: device file)");
  sub->callback([o, no_comp, kp, kd] {
    std::vector<std::string> extra;
    auto probe = load(*o);
    const int m = static_cast<int>(probe.config.task_axes.size());
    if (*kp >= 0) extra.push_back("controller.kp=" + repeat_list(*kp, m));
    if (*kd >= 0) extra.push_back("controller.kd=" + repeat_list(*kd, m));
    if (*no_comp) extra.push_back("controller.friction_compensation=false");
    const auto dev = load(*o, extra);
    // Friction compensation with the identified friction, as the robot does after power-on.
    const auto rec = experiments::obtain_calibration(dev, o->seed, o->calibration, false);
    const auto friction = rec.friction_model();
    const auto run = experiments::run_clock(dev, o->seed, &friction);
    const auto j = experiments::clock_json(run);
    if (!o->out.empty()) {
      io::ensure_dir(o->out);
      io::write_csv(run.episode.log, o->out + "/clock.csv");
      experiments::plot_clock(
          run, dev, o->out + "/clock.png", o->out,
          std::string("Clock exercise, friction compensation ") + (*no_comp ? "off" : "on"));
      if (o->calibration.empty()) experiments::write_calibration(rec, o->out + "/calibration.json");
      write_metadata(*o, dev, "clock", j);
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
