// `rehab ellipses`: inertia and acceleration ellipses at the clock points (Zollo 2011 sec. 3).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_ellipses(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "ellipses",
      "inertia ellipse Lambda = (J B^-1 J^T)^-1 and acceleration ellipse E_v = N J^T Lambda at "
      "the nine clock points P1..P9 (nominal design model; N = 1/peak joint effort)");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  sub->callback([o] {
    const auto dev = load(*o);
    model::require_features(dev, {"clock"}, "ellipses");
    const auto out = open_output(*o);
    const auto pts = experiments::ellipses_at_clock_points(dev);
    const auto j = experiments::ellipses_json(pts);
    note_result(j);
    if (out) {
      experiments::plot_ellipses(pts, out->path("ellipses.png"), out->dir());
      write_metadata(out.get(), *o, dev, "ellipses", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "Ellipses of " << dev.config.name << " (Zollo 2011 sec. 3)\n"
              << std::left << std::setw(5) << "pt" << std::setw(9) << "x [m]" << std::setw(9)
              << "y [m]" << std::setw(15) << "|Lambda| [kg]" << std::setw(12) << "k(Lambda)"
              << std::setw(14) << "|E_v| [s^2]" << std::setw(10) << "k(E_v)" << std::setw(16)
              << "a_max [m/s^2]"
              << "a_iso [m/s^2]\n";
    for (const auto& p : pts)
      std::cout << std::setw(5) << p.name << std::setw(9) << std::setprecision(3) << p.x[0]
                << std::setw(9) << p.x[1] << std::setw(15) << std::setprecision(5)
                << p.e.inertia_norm << std::setw(12) << p.e.inertia_condition << std::setw(14)
                << p.e.accel_norm << std::setw(10) << p.e.accel_condition << std::setw(16)
                << p.e.max_accel << p.e.isotropic_accel << "\n";
    if (dev.config.name == "cbm-motus")
      std::cout << "paper (CBM-Motus): |Lambda| = 2.026 kg, k = 1 at every point; |E_v| = 0.41 s^2 "
                   "and a_max = 3.5 m/s^2 with tau_bound = 5 (see docs/RESULTS.md)\n";
  });
}

}  // namespace rehab::cli
