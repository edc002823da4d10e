// The one place where rehab starts a child process (gnuplot for plots, `rehab` itself for
// `rehab sweep` and the tests). A process is started from an argument vector with posix_spawn:
// no shell ever sees a path, a key or any other text that came from input.
#pragma once

#include <string>
#include <vector>

namespace rehab::io {

struct ProcessOptions {
  std::string stdin_data;  ///< written to the child's standard input, then closed
  double timeout_s = 0.0;  ///< > 0: the child is killed (SIGKILL) after this long
  bool capture_stdout = true;
  bool capture_stderr = true;
  std::string working_dir;  ///< empty: the parent's
};

struct ProcessResult {
  bool started = false;  ///< false: the program could not be started (see `error`)
  int exit_code = -1;    ///< the child's exit status; -1 if it was killed by a signal
  int signal = 0;        ///< the signal that ended it, if any
  bool timed_out = false;
  double wall_s = 0.0;
  std::string out, err;  ///< captured standard output and error
  std::string error;     ///< why it could not be started
};

/// Runs `argv[0]` (searched on PATH when it has no '/') with the arguments `argv[1..]` and waits
/// for it. Never throws for a failure of the child; `started` and `exit_code` tell.
ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& options = {});

/// Full path of an executable found on PATH, or empty.
std::string find_on_path(const std::string& program);

}  // namespace rehab::io
