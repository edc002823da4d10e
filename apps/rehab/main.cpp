// rehab: command-line tool for physical human-robot interaction in upper-limb rehabilitation
// robotics. Exit codes: 0 success, 2 bad usage or configuration, 1 run-time failure (including a
// safety stop that aborted an experiment, and a failed write to standard output). Errors go to
// stderr; with --json, stdout holds exactly one JSON object on success and nothing on failure.
#include <cstring>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
#include "rehab/model/mujoco_util.hpp"

namespace {

/// Ends the session record's trial (if any) with `end`; a failure to write it is reported and
/// turns exit code 0 into 1 (the run's own error, if any, stays the exit code).
template <typename End>
int end_trial(int rc, End&& end) {
  try {
    end();
  } catch (const std::exception& e) {
    std::cerr << "rehab: " << e.what() << std::endl;
    return rc == 0 ? 1 : rc;
  }
  return rc;
}

int run(int argc, char** argv) {
  CLI::App app{"rehab: simulated and real upper-limb rehabilitation robots (pHRI)"};
  app.set_version_flag("--version", rehab::io::version());
  app.require_subcommand(1);
  rehab::cli::register_devices(app);
  rehab::cli::register_params(app);
  rehab::cli::register_check(app);
  rehab::cli::register_ellipses(app);
  rehab::cli::register_clock(app);
  rehab::cli::register_passive(app);
  rehab::cli::register_active(app);
  rehab::cli::register_assist(app);
  rehab::cli::register_reproduce(app);
  rehab::cli::register_identify(app);
  rehab::cli::register_backdrive(app);
  rehab::cli::register_constrained(app);
  rehab::cli::register_apparent_mass(app);
  rehab::cli::register_bounce(app);
  rehab::cli::register_stability_map(app);
  rehab::cli::register_natural_frequencies(app);
  rehab::cli::register_wall(app);
  rehab::cli::register_transparency(app);
  rehab::cli::register_sine_test(app);
  rehab::cli::register_sweep(app);
  rehab::cli::register_sessions(app);
  rehab::cli::register_rt_loop(app);
  rehab::cli::register_sim_server(app);
  rehab::cli::register_faults(app);
  rehab::cli::register_bench(app);
  rehab::cli::register_serve(app);
  if (argc > 1 && argv[1][0] != '-') {
    const auto names = rehab::cli::subcommand_names(app);
    bool known = false;
    std::string list;
    for (const auto& n : names) {
      known = known || n == argv[1];
      list += (list.empty() ? "" : ", ") + n;
    }
    if (!known) {
      std::string name = argv[1];
      if (name.size() > 60) name = name.substr(0, 40) + "...";
      std::cerr << "rehab: unknown subcommand '" << name << "'; the subcommands are: " << list
                << " (rehab --help)" << std::endl;
      return 2;
    }
  }
  rehab::model::install_mujoco_handlers();
  rehab::cli::set_command_line(argc, argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const rehab::cli::CheckFailed&) {
    return 2;
  } catch (const rehab::ConfigError& e) {
    std::cerr << "rehab: configuration error: " << e.what() << std::endl;
    end_trial(2, [] { rehab::cli::end_trial_refused(); });
    return 2;
  } catch (const rehab::RunFailure& e) {
    std::cerr << "rehab: " << e.what() << std::endl;
    const std::string cause = e.what();
    end_trial(1, [&cause] { rehab::cli::end_trial_safety_stop(cause); });
    return 1;
  } catch (const std::bad_alloc&) {
    // The trial stays "incomplete": it neither completed nor was stopped by the supervisor.
    std::cerr << "rehab: out of memory" << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "rehab: error: " << e.what() << std::endl;
    return 1;
  }
  return end_trial(0, [] { rehab::cli::end_trial_complete(); });
}

}  // namespace

int main(int argc, char** argv) {
  const int rc = run(argc, argv);
  std::cout.flush();
  if (!std::cout && rc == 0) {
    std::cerr << "rehab: cannot write to standard output" << std::endl;
    return 1;
  }
  return rc;
}
