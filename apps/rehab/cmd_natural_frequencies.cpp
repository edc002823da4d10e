// `rehab natural-frequencies`: the Rehab-Exos joints' natural frequencies on a chirp test rig
// (Table V, Fig. 6) and the torque sensor's stiffness from its spoke geometry (eq. 1-2).
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/rehab_exos/natural_frequencies.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {

void register_natural_frequencies(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "natural-frequencies",
      "Natural frequencies of the elastic joints J1, J2, J4 (Rehab-Exos Table V, Fig. 6): at the "
      "reference pose (the arm forward, the elbow bent), each joint's motor is driven by a 4-90 Hz "
      "torque chirp, "
      "the other joints braked, and the peak of the measured |tau_s / tau_m| is read; printed "
      "beside Table V and the two-mass closed form sqrt(k_t / I_i). Also the torque sensor's "
      "axial stiffness from its spoke geometry (eq. 1-2, Table I) beside the paper's 30 kN m/rad "
      "and the series stiffness the plant uses (docs/REHAB_EXOS.md)");
  auto o = std::make_shared<CommonOptions>();
  o->device = "rehab-exos";
  add_common(sub, *o);
  sub->callback([o] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    const auto r = experiments::run_natural_frequencies(dev, o->seed);
    const auto j = experiments::natural_frequencies_json(r);
    note_result(j);
    if (out) {
      experiments::plot_natural_frequencies(r, out->path("natural_frequencies.png"), out->dir());
      write_metadata(out.get(), *o, dev, "natural-frequencies", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << std::fixed << std::setprecision(2) << "joint  measured [Hz]  Table V [Hz]  "
              << "closed form [Hz]  link inertia [kg m^2] (Table V)\n";
    for (const auto& f : r.joints)
      std::cout << std::setw(5) << f.name << std::setw(15) << f.hz << std::setw(14) << f.paper_hz
                << std::setw(18) << f.closed_form_hz << std::setw(14) << std::setprecision(4)
                << f.link_inertia_kgm2 << " (" << f.paper_link_inertia_kgm2 << ")\n"
                << std::setprecision(2);
    std::cout << std::setprecision(0)
              << "torque sensor stiffness from eq. (1)-(2): " << r.sensor.from_geometry_nm_per_rad
              << " N m/rad (paper: " << r.sensor.paper_nm_per_rad
              << "); the plant's series stiffness k_t " << r.sensor.series_nm_per_rad
              << " N m/rad (sec. II-B: sensor and Harmonic Drive in series; implied drive "
              << r.sensor.implied_harmonic_drive_nm_per_rad << " N m/rad)\n";
  });
}

}  // namespace rehab::cli
