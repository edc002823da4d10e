// `rehab reproduce`: every implemented experiment of the reference papers, RESULTS.md + plots.
#include <iostream>

#include "common.hpp"
#include "rehab/experiments/reproduce.hpp"

namespace rehab::cli {

void register_reproduce(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "reproduce",
      "run every implemented experiment of the reference papers on the simulated devices and "
      "write OUT/RESULTS.md (paper beside ours) with the plots in OUT/fig/");
  auto o = std::make_shared<CommonOptions>();
  o->out = "out";
  sub->add_option("--out", o->out, "output folder (all or nothing: a failed run leaves no files)")
      ->capture_default_str();
  add_seed(sub, o->seed);
  sub->add_flag("--keep-plot-data", o->keep_plot_data,
                "keep gnuplot's scripts and data (.gp, .dat) under OUT/work");
  sub->add_flag("--json", o->json, "print the headline figures as one JSON object");
  sub->callback([o] {
    const auto out = open_output(*o);
    const auto summary = experiments::reproduce(out->dir(), o->seed, o->out);
    out->commit();
    if (o->json)
      print_json(summary);
    else
      std::cout << "wrote " << o->out << "/RESULTS.md and " << o->out << "/fig/\n";
  });
}

}  // namespace rehab::cli
