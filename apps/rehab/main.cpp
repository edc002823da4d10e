// rehab: command-line tool for physical human-robot interaction in upper-limb rehabilitation
// robotics. The subcommands and their exit codes are in cli.cpp (rehab::cli::run), which the
// Python module drives too.
#include <iostream>

#include "cli.hpp"

int main(int argc, char** argv) {
  return rehab::cli::run(argc, argv, std::cout, std::cerr);
}
