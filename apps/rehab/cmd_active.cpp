// `rehab active`: patient-active rehabilitation on the TTI-Exo (Ugurlu 2015 sec. IV-B1, eq. 13-14,
// Fig. 7, Fig. 11): a virtual spring-damper per joint ('stiff' or 'soft') resists the wearer's
// metronome-paced up-down motion; the DOB estimates the wearer's joint torque without sensors.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_active(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "active",
      "patient-active task (Ugurlu 2015): virtual spring-damper, DOB estimate of the wearer's "
      "torque; JSON: torque_estimate_error_pct = 100 RMS(est - true)/RMS(true), "
      "human_torque_rms_nm, human_torque_p2p_nm (DOB estimate) per joint [shoulder, elbow]");
  auto o = std::make_shared<CommonOptions>();
  o->device = "tti-exo";
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto spring = std::make_shared<std::string>("stiff");
  sub->add_option("--spring", *spring, "stiff | soft")
      ->capture_default_str()
      ->check(CLI::IsMember({"stiff", "soft"}));
  sub->add_option("--calibration", o->calibration,
                  "calibration record (calibration.json from `rehab identify friction --device "
                  "tti-exo`); without it the calibration (drive gains, friction ramps) runs first");
  sub->callback([o, spring] {
    if (*spring != "stiff" && *spring != "soft")
      throw ConfigError("", "--spring", "expected stiff or soft, got '" + *spring + "'");
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "joint_control", "active", "wearer"},
                            "active");
    if (o->calibration.empty()) model::require_features(dev, {"ramp_identification"}, "active");
    const auto out = open_output(*o);
    const auto calibration = record_stop(out.get(), *o, dev, "active (calibration)", [&] {
      return experiments::obtain_exo_calibration(dev, o->seed, o->calibration);
    });
    const bool stiff = *spring == "stiff";
    const auto run = record_stop(out.get(), *o, dev, "active --spring " + *spring, [&] {
      return experiments::run_active(dev, o->seed, stiff, calibration);
    });
    const auto j = experiments::active_json(run);
    note_result(j);
    if (out) {
      const auto other = experiments::run_active(dev, o->seed, !stiff, calibration);
      core::TrialLog series;
      series.add_column("t", "s");
      for (const auto& jn : dev.config.joint_names) {
        series.add_column("dob_" + jn, "N m");
        series.add_column("true_" + jn, "N m");
      }
      for (size_t k = 0; k < run.t.size(); ++k) {
        const size_t row = series.new_row();
        int c = 0;
        series.set(row, c++, run.t[k]);
        for (size_t q = 0; q < run.est.size(); ++q) {
          series.set(row, c++, run.est[q][k]);
          series.set(row, c++, run.truth[q][k]);
        }
      }
      out->write_series(series, "active");
      experiments::plot_active(stiff ? run : other, stiff ? other : run, dev,
                               out->path("ugurlu_fig11_human_torque.png"), out->dir());
      experiments::plot_active_effort(stiff ? run : other, stiff ? other : run, dev,
                                      out->path("ugurlu_fig10_muscle_activity.png"), out->dir());
      write_metadata(out.get(), *o, dev, "active --spring " + *spring, j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Patient-active task on " << dev.config.name << ", '" << *spring
              << "' spring, seed " << o->seed << "\n"
              << std::left << std::setw(10) << "joint" << std::setw(20) << "estimate error [%]"
              << std::setw(20) << "torque RMS [N m]" << std::setw(20) << "torque p2p [N m]"
              << "true RMS / p2p [N m]\n";
    for (int k = 0; k < dev.config.dofs; ++k)
      std::cout << std::setw(10) << dev.config.joint_names[k] << std::setw(20)
                << std::setprecision(3) << run.error_pct[k] << std::setw(20) << run.rms_est[k]
                << std::setw(20) << run.p2p_est[k] << run.rms_true[k] << " / " << run.p2p_true[k]
                << "\n";
    std::cout
        << "paper (participant #3, elbow): error <= 5 %; soft vs stiff: p2p -44 %, RMS -35 %\n";
  });
}

}  // namespace rehab::cli
