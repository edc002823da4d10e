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
/// For the `rehab` program's main() only, before run(): on SIGINT or SIGTERM the run's staging
/// folder (io::OutputFolder) is removed and the process exits with 130 or 143. The handler only
/// writes the signal's number to a pipe (async-signal-safe); a thread of its own, which blocks
/// both signals, reads it, removes the folders and calls _exit. Never called by the Python module:
/// the interpreter keeps its own handlers. A command that takes the signals itself (`serve`
/// blocks them for its sigwait, `sim-server` installs its own handler) is not disturbed.
void install_stop_signal_cleanup();
/// The long options (`--seed`, ...) a subcommand takes ("identify friction" for a nested one);
/// empty if there is no such subcommand.
std::vector<std::string> subcommand_options(const std::string& command);

}  // namespace rehab::cli
