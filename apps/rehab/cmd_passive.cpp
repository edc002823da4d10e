// `rehab passive`: patient-passive rehabilitation on the TTI-Exo (Ugurlu 2015 sec. IV-B2,
// Fig. 8, Fig. 12): both joints follow a 5 deg, 0.3 Hz sine with a relaxed wearer, under 'pid'
// (high-gain PID only) or 'proposed' (the same PID + friction and dynamics compensation + DOB
// feedback). The friction the controller uses is identified first by the ramp (sec. III-D).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_passive(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "passive",
      "patient-passive task (Ugurlu 2015): sine 5 deg at 0.3 Hz on both joints; JSON: "
      "max_error_deg and peak_to_peak_error_deg per joint [shoulder, elbow] after 2 s");
  auto o = std::make_shared<CommonOptions>();
  o->device = "tti-exo";
  add_common(sub, *o);
  add_series_format(sub, *o);
  auto ctl = std::make_shared<std::string>("proposed");
  sub->add_option("--controller", *ctl, "pid | proposed")
      ->capture_default_str()
      ->check(CLI::IsMember({"pid", "proposed"}));
  sub->add_option(
      "--calibration", o->calibration,
      "calibration record (calibration.json from `rehab identify friction --device "
      "tti-exo`) whose drive gains and identified friction the controller uses; without it "
      "the calibration (known-mass drive gains, then the ramps of Ugurlu sec. III-D) runs first");
  sub->callback([o, ctl] {
    if (*ctl != "pid" && *ctl != "proposed")
      throw ConfigError("", "--controller", "expected pid or proposed, got '" + *ctl + "'");
    const auto dev = load(*o);
    model::require_features(dev, {"velocity_estimate", "joint_control", "passive", "wearer"},
                            "passive");
    if (o->calibration.empty()) model::require_features(dev, {"ramp_identification"}, "passive");
    const auto out = open_output(*o);
    const auto calibration = record_stop(out.get(), *o, dev, "passive (calibration)", [&] {
      return experiments::obtain_exo_calibration(dev, o->seed, o->calibration);
    });
    const auto run = record_stop(out.get(), *o, dev, "passive --controller " + *ctl, [&] {
      return experiments::run_passive(dev, o->seed, *ctl == "proposed", calibration);
    });
    const auto j = experiments::passive_json(run);
    note_result(j);
    if (out) {
      const auto other = experiments::run_passive(dev, o->seed, *ctl != "proposed", calibration);
      const auto& pid = *ctl == "pid" ? run : other;
      const auto& prop = *ctl == "pid" ? other : run;
      core::TrialLog series;
      series.add_column("t", "s");
      for (const auto& jn : dev.config.joint_names) series.add_column("pid_error_" + jn, "deg");
      for (const auto& jn : dev.config.joint_names)
        series.add_column("proposed_error_" + jn, "deg");
      for (size_t k = 0; k < pid.t.size() && k < prop.t.size(); ++k) {
        const size_t row = series.new_row();
        int c = 0;
        series.set(row, c++, pid.t[k]);
        for (const auto& e : pid.error_deg) series.set(row, c++, e[k]);
        for (const auto& e : prop.error_deg) series.set(row, c++, e[k]);
      }
      out->write_series(series, "passive");
      experiments::plot_passive(pid, prop, dev, out->path("ugurlu_fig12_passive_error.png"),
                                out->dir());
      write_metadata(out.get(), *o, dev, "passive --controller " + *ctl, j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Patient-passive task on " << dev.config.name << ", controller '" << *ctl
              << "', seed " << o->seed << " (scored from " << run.eval_from_s << " s)\n"
              << std::left << std::setw(10) << "joint" << std::setw(18) << "max error [deg]"
              << std::setw(22) << "peak-to-peak [deg]"
              << "paper\n";
    for (int k = 0; k < dev.config.dofs; ++k)
      std::cout << std::setw(10) << dev.config.joint_names[k] << std::setw(18)
                << std::setprecision(4) << run.max_error_deg[k] << std::setw(22)
                << run.peak_to_peak_error_deg[k]
                << (*ctl == "proposed" ? "max <= 0.25 deg; p2p 0.23 +- 0.01 (PID 0.80 +- 0.08)"
                                       : "p2p 0.80 +- 0.08 deg")
                << "\n";
  });
}

}  // namespace rehab::cli
