// rehab: command-line tool for physical human-robot interaction in upper-limb rehabilitation
// robotics. The subcommands and their exit codes are in cli.cpp (rehab::cli::run), which the
// Python module drives too. Only this program takes SIGINT/SIGTERM to remove a run's staging
// folder (cli.hpp); the Python module leaves the interpreter's handlers alone.
#include <iostream>

#include "cli.hpp"

int main(int argc, char** argv) {
  rehab::cli::install_stop_signal_cleanup();
  return rehab::cli::run(argc, argv, std::cout, std::cerr);
}
