// `rehab faults`: the fault-injection campaign on a simulated device (experiments/faults.hpp,
// docs/SAFETY.md): each fault, whether the safety supervisor caught it, how soon, and what the
// person felt afterwards.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/faults.hpp"

namespace rehab::cli {

void register_faults(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "faults",
      "fault-injection campaign: with a person holding the handle and the robot holding a "
      "posture, inject each fault (encoder freeze and jump, NaN reading, sensor bias step and "
      "saturation, controller NaN and runaway, deadline overrun, UDP blackout, command spike, a "
      "push beyond the force limit, leaving the workspace) and report detection, reaction time "
      "[ms], the actuators' force on the hand [N] and the speed after detection, and whether "
      "it was safe (docs/SAFETY.md)");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  auto only = std::make_shared<std::vector<std::string>>();
  sub->add_option("--case", *only, "run only these cases (repeatable); default: all");
  sub->callback([o, only] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    const auto c = experiments::run_fault_campaign(dev, o->seed, *only);
    const auto j = experiments::fault_campaign_json(c);
    note_result(j);
    if (out) {
      write_metadata(out.get(), *o, dev, "faults", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Fault campaign on " << c.device << " (control period " << c.control_period_s * 1e3
              << " ms, force limit " << c.force_limit_n << " N)\n"
              << std::left << std::setw(24) << "fault" << std::setw(10) << "detected"
              << std::setw(14) << "reaction [ms]" << std::setw(12) << "limit [ms]" << std::setw(18)
              << "force after [N]" << std::setw(14) << "speed after"
              << "safe\n";
    for (const auto& f : c.cases)
      std::cout << std::setw(24) << f.fault << std::setw(10)
                << (f.detected ? "yes" : (f.detectable ? "NO" : "n/a")) << std::setw(14)
                << std::setprecision(3) << (f.detected ? f.reaction_ms : 0.0) << std::setw(12)
                << f.reaction_limit_ms << std::setw(18) << f.max_force_after_n << std::setw(14)
                << f.max_speed_after << (f.safe ? "yes" : "NO") << "\n";
    for (const auto& n : c.not_applicable) std::cout << std::setw(24) << n << "not applicable\n";
    std::cout << "all safe: " << (c.all_safe ? "yes" : "NO") << "\n";
  });
}

}  // namespace rehab::cli
