// The `rehab` command line as a function: main.cpp calls it with the process's streams, and the
// Python module (python/src/module.cpp) with string streams, so both run the very same command
// code and print the same JSON. One call at a time per process: the commands print to std::cout
// and std::cerr, which run() points at `out` and `err` for the call, and a call records at most
// one session trial.
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace rehab::cli {

/// Runs `rehab ARGV[1..]`; returns the exit code (0 success, 2 bad usage or configuration, 1
/// run-time failure). Standard output and errors of the command go to `out` and `err`.
int run(int argc, char** argv, std::ostream& out, std::ostream& err);
/// The same with the arguments after the program's name (`{"clock", "--json"}`).
int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
/// The long options (`--seed`, ...) a subcommand takes ("identify friction" for a nested one);
/// empty if there is no such subcommand.
std::vector<std::string> subcommand_options(const std::string& command);

}  // namespace rehab::cli
