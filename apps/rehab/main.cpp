// rehab: command-line tool for physical human-robot interaction in upper-limb rehabilitation
// robotics. Exit codes: 0 success, 2 bad usage or configuration, 1 run-time failure (including a
// safety stop that aborted an experiment). Errors go to stderr.
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"

int main(int argc, char** argv) {
  CLI::App app{"rehab: simulated and real upper-limb rehabilitation robots (pHRI)"};
  app.set_version_flag("--version", rehab::io::version());
  app.require_subcommand(1);
  rehab::cli::register_devices(app);
  rehab::cli::register_params(app);
  rehab::cli::register_ellipses(app);
  rehab::cli::register_clock(app);
  rehab::cli::register_passive(app);
  rehab::cli::register_active(app);
  rehab::cli::register_assist(app);
  rehab::cli::register_reproduce(app);
  rehab::cli::register_identify(app);
  rehab::cli::register_backdrive(app);
  rehab::cli::register_constrained(app);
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
  } catch (const rehab::ConfigError& e) {
    std::cerr << "rehab: configuration error: " << e.what() << std::endl;
    return 2;
  } catch (const rehab::RunFailure& e) {
    std::cerr << "rehab: " << e.what() << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "rehab: error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
