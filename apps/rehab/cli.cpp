// rehab::cli::run (cli.hpp): the command line of every subcommand, behind main.cpp and the
// Python module. Exit codes: 0 success, 2 bad usage or configuration, 1 run-time failure
// (including a safety stop that aborted an experiment, and a failed write to standard output).
// Errors go to stderr; with --json, stdout holds exactly one JSON object on success and nothing
// on failure.
#include "cli.hpp"

#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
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
