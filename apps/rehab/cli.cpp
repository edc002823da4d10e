// rehab::cli::run (cli.hpp): the command line of every subcommand, behind main.cpp and the
// Python module. Exit codes: 0 success, 2 bad usage or configuration, 1 run-time failure
// (including a safety stop that aborted an experiment, and a failed write to standard output);
// from main() also 130 / 143 on SIGINT / SIGTERM, after removing the run's staging folder.
// Errors go to stderr; with --json, stdout holds exactly one JSON object on success and nothing
// on failure.
#include "cli.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/output_folder.hpp"
#include "rehab/model/mujoco_util.hpp"

namespace rehab::cli {
namespace {

void build_app(CLI::App& app) {
  app.set_version_flag("--version", io::version());
  app.require_subcommand(1);
  register_devices(app);
  register_params(app);
  register_check(app);
  register_ellipses(app);
  register_clock(app);
  register_passive(app);
  register_active(app);
  register_assist(app);
  register_reproduce(app);
  register_identify(app);
  register_backdrive(app);
  register_constrained(app);
  register_apparent_mass(app);
  register_bounce(app);
  register_stability_map(app);
  register_natural_frequencies(app);
  register_wall(app);
  register_transparency(app);
  register_sine_test(app);
  register_sweep(app);
  register_sessions(app);
  register_rt_loop(app);
  register_sim_server(app);
  register_faults(app);
  register_bench(app);
  register_serve(app);
  refuse_empty_values(app);
}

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

int run_app(int argc, char** argv) {
  CLI::App app{"rehab: simulated and real upper-limb rehabilitation robots (pHRI)"};
  build_app(app);
  if (argc > 1 && argv[1][0] != '-') {
    const auto names = subcommand_names(app);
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
  // CLI11 reads `--out=` as `--out` with the next argument as its value (`--out= --no-db` wrote
  // into a folder named --no-db): an empty value, refused as refuse_empty_values refuses `''`.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") break;
    if (a.size() > 3 && a.rfind("--", 0) == 0 && a.find('=') == a.size() - 1) {
      std::cerr << "rehab: " << a.substr(0, std::min<size_t>(a.size() - 1, 60))
                << ": an empty value is not taken as absent: give a value or leave the option out"
                << std::endl;
      return 2;
    }
  }
  model::install_mujoco_handlers();
  set_command_line(argc, argv);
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
  } catch (const CheckFailed&) {
    return 2;
  } catch (const ValidatedOnly&) {
    return 0;  // before open_output began a trial: nothing to end
  } catch (const ConfigError& e) {
    // A stored record (--calibration latest) is read from a private copy: name what it is.
    const std::string source = calibration_source(e.file());
    std::cerr << "rehab: configuration error: "
              << (source == e.file() ? std::string(e.what())
                                     : ConfigError(source, e.key(), e.reason()).what())
              << std::endl;
    end_trial(2, [] { end_trial_refused(); });
    return 2;
  } catch (const RunFailure& e) {
    std::cerr << "rehab: " << e.what() << std::endl;
    const std::string cause = e.what();
    end_trial(1, [&cause] { end_trial_safety_stop(cause); });
    return 1;
  } catch (const std::bad_alloc&) {
    // The trial stays "incomplete": it neither completed nor was stopped by the supervisor.
    std::cerr << "rehab: out of memory" << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "rehab: error: " << e.what() << std::endl;
    return 1;
  }
  return end_trial(0, [] { end_trial_complete(); });
}

/// Points std::cout and std::cerr at other streams for its lifetime (the commands print there).
class StreamRedirect {
 public:
  StreamRedirect(std::ostream& out, std::ostream& err)
      : out_(std::cout.rdbuf(out.rdbuf())), err_(std::cerr.rdbuf(err.rdbuf())) {}
  ~StreamRedirect() {
    std::cout.rdbuf(out_);
    std::cerr.rdbuf(err_);
  }
  StreamRedirect(const StreamRedirect&) = delete;
  StreamRedirect& operator=(const StreamRedirect&) = delete;

 private:
  std::streambuf* out_;
  std::streambuf* err_;
};

}  // namespace

int run(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const StreamRedirect redirect(out, err);
  std::cout.clear();
  reset_trial_record();
  const int rc = run_app(argc, argv);
  std::cout.flush();
  if (!std::cout && rc == 0) {
    std::cerr << "rehab: cannot write to standard output" << std::endl;
    return 1;
  }
  return rc;
}

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::vector<std::string> storage;
  storage.reserve(args.size() + 1);
  storage.push_back("rehab");
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  return run(static_cast<int>(storage.size()), argv.data(), out, err);
}

namespace {

int g_stop_pipe[2] = {-1, -1};

// Async-signal-safe: write(2) only, errno kept for the interrupted code.
extern "C" void rehab_cli_on_stop_signal(int sig) {
  const int saved = errno;
  const unsigned char b = static_cast<unsigned char>(sig);
  [[maybe_unused]] const ssize_t n = ::write(g_stop_pipe[1], &b, 1);
  errno = saved;
}

void watch_stop_signals() {
  unsigned char sig = 0;
  for (;;) {
    const ssize_t n = ::read(g_stop_pipe[0], &sig, 1);
    if (n == 1) break;
    if (n < 0 && errno == EINTR) continue;
    return;  // the pipe is gone: nothing to watch
  }
  io::remove_staging_folders_for_exit();
  ::_exit(128 + sig);  // 130 for SIGINT, 143 for SIGTERM, the shells' convention
}

}  // namespace

void install_stop_signal_cleanup() {
  if (g_stop_pipe[0] >= 0) return;
  if (::pipe2(g_stop_pipe, O_CLOEXEC) != 0) return;  // no cleanup then, the default action stays
  // The watcher blocks both signals, so they are handled on the other threads (or, when `serve`
  // blocks them everywhere, stay pending for its sigwait).
  sigset_t stop, old;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, &old);
  std::thread(watch_stop_signals).detach();
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  struct sigaction sa {};
  sa.sa_handler = rehab_cli_on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // the run's system calls go on until the watcher ends the process
  for (const int sig : {SIGINT, SIGTERM}) {
    struct sigaction previous {};
    // A signal the parent set to be ignored (nohup, a background job's SIGINT) stays ignored.
    if (::sigaction(sig, nullptr, &previous) == 0 && previous.sa_handler == SIG_IGN) continue;
    ::sigaction(sig, &sa, nullptr);
  }
}

std::vector<std::string> subcommand_options(const std::string& command) {
  CLI::App app;
  build_app(app);
  const CLI::App* sub = &app;
  std::string rest = command;
  while (!rest.empty()) {
    const auto space = rest.find(' ');
    const std::string name = rest.substr(0, space);
    rest = space == std::string::npos ? "" : rest.substr(space + 1);
    const auto found =
        sub->get_subcommands([&name](const CLI::App* a) { return a->get_name() == name; });
    if (found.empty()) return {};
    sub = found.front();
  }
  std::vector<std::string> names;
  for (const auto* opt : sub->get_options())
    for (const auto& l : opt->get_lnames()) names.push_back("--" + l);
  return names;
}

}  // namespace rehab::cli
