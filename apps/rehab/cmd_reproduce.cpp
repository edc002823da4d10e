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
  auto out = std::make_shared<std::string>("out");
  auto seed = std::make_shared<uint64_t>(1);
  auto json = std::make_shared<bool>(false);
  sub->add_option("--out", *out, "output folder")->capture_default_str();
  sub->add_option("--seed", *seed, "random seed")->capture_default_str();
  sub->add_flag("--json", *json, "print the headline figures as one JSON object");
  sub->callback([out, seed, json] {
    const auto summary = experiments::reproduce(*out, *seed);
    if (*json)
      print_json(summary);
    else
      std::cout << "wrote " << *out << "/RESULTS.md and " << *out << "/fig/\n";
  });
}

}  // namespace rehab::cli
