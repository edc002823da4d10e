// `rehab reproduce`: every implemented experiment of the reference papers, RESULTS.md + plots.
#include <cstdlib>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/experiments/reproduce.hpp"
#include "rehab/io/sweep.hpp"

namespace rehab::cli {

void register_reproduce(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "reproduce",
      "run every implemented experiment of the reference papers on the simulated devices and "
      "write OUT/RESULTS.md (paper beside ours) with the plots in OUT/fig/");
  auto o = std::make_shared<CommonOptions>();
  o->out = "out";
  add_out(sub, *o,
          "output folder (all or nothing: a failed run leaves no files); an existing folder must "
          "be empty unless --overwrite");
  add_seed(sub, o->seed);
  sub->add_flag("--keep-plot-data", o->keep_plot_data,
                "keep gnuplot's scripts and data (.gp, .dat) under OUT/work");
  sub->add_flag("--json", o->json, "print the headline figures as one JSON object");
  auto robust = std::make_shared<experiments::RobustnessOptions>();
  const unsigned cores = std::thread::hardware_concurrency();
  robust->jobs = cores > 0 ? static_cast<int>(cores) : 1;
  sub->add_option_function<std::string>(
         "--units",
         [robust](const std::string& s) {
           robust->units = parse_whole("--units", s, 0, io::kMaxSweepSeeds);
         },
         "drawn units (seeds SEED .. SEED+N-1) of the robustness table, each headline run as "
         "`rehab sweep` runs it; 0 leaves the table out")
      ->type_name("N")
      ->default_str(std::to_string(robust->units));
  sub->add_option_function<std::string>(
         "--jobs",
         [robust](const std::string& s) {
           robust->jobs = static_cast<int>(parse_whole("--jobs", s, 1, io::kMaxSweepJobs));
         },
         "child processes at a time (default: the cores): first the paper sections, then the "
         "robustness runs; 1 runs the sections in this process, one after another. The output "
         "is the same bytes whatever --jobs")
      ->type_name("N");
  auto scale = std::make_shared<experiments::ReproduceScale>();
  sub->add_option_function<std::string>(
         "--transparency-people",
         [scale](const std::string& s) {
           scale->exos_people = static_cast<int>(parse_whole("--transparency-people", s, 1, 50));
         },
         "simulated people of the Rehab-Exos transparency tables (the paper's 10; fewer for a "
         "quick look; the t-tests need 2)")
      ->type_name("N")
      ->default_str(std::to_string(scale->exos_people));
  sub->add_option_function<std::string>(
         "--transparency-circles",
         [scale](const std::string& s) {
           scale->exos_circles = static_cast<int>(parse_whole("--transparency-circles", s, 1, 50));
         },
         "circles per person there (the paper's 10)")
      ->type_name("N")
      ->default_str(std::to_string(scale->exos_circles));
  // Internal: what a parallel run starts for each paper section (its folder is merged into the
  // parent's, in RESULTS.md order). Hidden from --help: one section alone is not a result.
  auto section = std::make_shared<std::string>();
  sub->add_option("--section", *section,
                  "run one paper section into --out with its fragment (internal)")
      ->check(CLI::IsMember(experiments::section_names()))
      ->group("");
  sub->callback([o, robust, scale, section] {
    ::setenv("REHAB_NO_DB", "1", 1);  // its child runs test the software: no session records
    const auto out = open_output(*o);
    if (!section->empty()) {
      experiments::reproduce_section(*section, out->dir(), o->seed, *scale);
      out->commit();
      return;
    }
    experiments::RobustnessOptions r = *robust;
    experiments::SectionOptions sections{r.jobs, "", o->keep_plot_data};
    if (r.units > 0 || sections.jobs > 1) r.exe = sections.exe = core::rehab_executable();
    const auto summary = experiments::reproduce(out->dir(), o->seed, o->out, r, *scale, sections);
    out->commit();
    if (o->json)
      print_json(summary);
    else
      std::cout << "wrote " << o->out << "/RESULTS.md and " << o->out << "/fig/\n";
  });
}

}  // namespace rehab::cli
