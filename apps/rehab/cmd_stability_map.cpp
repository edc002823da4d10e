// `rehab stability-map`: the admittance gains' stability map of Fortineau 2020 Fig. 4a, at
// nominal and at high co-contraction of the simulated person.
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/fortineau/stability_map.hpp"
#include "rehab/io/output.hpp"

namespace rehab::cli {
namespace {
constexpr uint64_t kMaxPersons = 50;  ///< 50 x 126 cells x 2 runs of 5 s: a few minutes
}  // namespace

void register_stability_map(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "stability-map",
      "Stability map of the admittance gains (Fortineau 2020 sec. IV-B, Fig. 4a): for each (Kp, "
      "Ki) of a 9 x 7 grid (Kp 0.001-0.02 (m/s)/N, Ki 0.02-0.3 (m/s)/(N s)) the simulated person "
      "moves the handle in rhythm at nominal and at high co-contraction; the device's "
      "perturbation (exercise.bounce.perturbation.*: 4 N for 45 ms by default) at 3 s excites "
      "the loop; the response's least damped mode (the handle's slow one, the F/T force's fast "
      "one) sorts the cell into unstable, critical, badly-damped and well-damped "
      "(docs/BALL_BOUNCING.md)");
  auto o = std::make_shared<CommonOptions>();
  o->device = "youbot-planar";
  add_common(sub, *o);
  auto persons = std::make_shared<int>(1);
  sub->add_option_function<std::string>(
         "--persons",
         [persons](const std::string& s) {
           *persons = static_cast<int>(parse_whole("--persons", s, 1, kMaxPersons));
         },
         "persons per cell, seeds S .. S+N-1 (S from --seed), 1 to " + std::to_string(kMaxPersons) +
             " (default 1); each cell shows its worst person, as gains must suit every "
             "participant, and the JSON counts the persons in each category")
      ->type_name("N");
  sub->callback([o, persons] {
    const auto dev = load(*o);
    const auto out = open_output(*o);
    const auto m = experiments::run_stability_map(dev, o->seed, {}, {}, *persons);
    const auto j = experiments::stability_map_json(m);
    note_result(j);
    if (out) {
      experiments::plot_stability_map(m, out->path("stability_map.png"), out->dir());
      write_metadata(out.get(), *o, dev, "stability-map", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    auto letter = [](const std::string& c) {
      return c == "unstable" ? "i" : c == "critical" ? "ii" : c == "badly-damped" ? "iii" : "iv";
    };
    for (const auto* cond : {&m.nominal, &m.co_contracted}) {
      std::cout << (cond == &m.nominal ? "nominal co-contraction" : "high co-contraction")
                << " (i unstable, ii critical, iii badly damped, iv well damped)\n"
                << std::setw(10) << "Ki \\ Kp";
      for (double kp : m.kp_values) std::cout << std::setw(8) << kp;
      std::cout << "\n";
      for (size_t b = 0; b < m.ki_values.size(); ++b) {
        std::cout << std::setw(10) << m.ki_values[b];
        for (size_t a = 0; a < m.kp_values.size(); ++a)
          std::cout << std::setw(8) << letter((*cond)[a * m.ki_values.size() + b].category);
        std::cout << "\n";
      }
    }
    if (m.persons > 1)
      std::cout << "each cell: the worst of " << m.persons << " persons (seeds " << o->seed
                << " to " << o->seed + static_cast<uint64_t>(m.persons) - 1 << ")\n";
    std::cout << "default Kp " << m.default_kp << ", Ki " << m.default_ki << ": "
              << m.default_nominal << " (nominal), " << m.default_co_contracted
              << " (co-contracted)\n";
  });
}

}  // namespace rehab::cli
