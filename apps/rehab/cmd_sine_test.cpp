// `rehab sine-test`: the dynamics compensation's effect on transparency (Rehab-Exos sec. V-A1,
// Fig. 10): joint sines with alpha and with alpha = 0.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/rehab_exos/transparency.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_sine_test(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "sine-test",
      "Dynamics compensation (Rehab-Exos sec. V-A1, eq. 18, Fig. 10): a person strapped to the "
      "arm moves J1, J2 and J4 in 0.2 rad sines at 0.5 Hz under JTFC1 at zero desired torque, "
      "with alpha (default controller.jtfc.alpha) and with alpha = 0. JSON: mean_torque_nm and "
      "mean_torque_alpha0_nm per joint [N m], their ratio");
  auto o = std::make_shared<CommonOptions>();
  o->device = "rehab-exos";
  add_common(sub, *o);
  auto alpha = std::make_shared<std::optional<double>>();
  add_number(sub, "--alpha", *alpha, "the compensation's alpha, 0 to 1", 0.0, 1.0);
  add_crosstalk_calibration(sub, *o);
  sub->callback([o, alpha] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    const double a = alpha->value_or(dev.params.number("controller.jtfc.alpha"));
    const auto cal = crosstalk_calibration(*o, dev, out.get());
    const auto r = experiments::run_sine_test(dev, o->seed, a, cal);
    const auto j = experiments::sine_test_json(r);
    note_result(j);
    if (out) {
      experiments::plot_sine_test(r, out->path("sine_test.png"), out->dir());
      write_metadata(out.get(), *o, dev, "sine-test", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << std::fixed << std::setprecision(3)
              << "mean |tau_h| [N m]   J1     J2     J3     J4\n"
              << "alpha " << a << "     ";
    for (double v : r.mean_torque_nm) std::cout << std::setw(7) << v;
    std::cout << "\nalpha 0         ";
    for (double v : r.mean_torque_alpha0_nm) std::cout << std::setw(7) << v;
    std::cout << "\n";
  });
}

}  // namespace rehab::cli
