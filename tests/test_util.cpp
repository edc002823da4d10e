#include "test_util.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "rehab/io/process.hpp"

namespace rehab::test {
namespace {

/// Every experiment the CLI runs records a trial in the user's session database by default
/// (docs/SESSIONS.md). The tests' children must not write into the real one: before main, a
/// private folder of this test process becomes XDG_DATA_HOME, which every child inherits, and
/// is removed at exit.
struct PrivateDataHome {
  std::string dir;
  pid_t owner = ::getpid();  ///< a forked child that exits must not remove the parent's folder
  PrivateDataHome() {
    const char* t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/rehab-test-data-XXXXXX";
    if (::mkdtemp(tmpl.data())) {
      dir = tmpl;
      ::setenv("XDG_DATA_HOME", dir.c_str(), 1);
    } else {
      ::setenv("REHAB_NO_DB", "1", 1);  // no private folder: record nothing rather than write home
    }
  }
  ~PrivateDataHome() {
    std::error_code ec;
    if (!dir.empty() && ::getpid() == owner) std::filesystem::remove_all(dir, ec);
  }
};
const PrivateDataHome private_data_home;

}  // namespace

int run_cli(const std::string& args, std::string* out, std::string* err) {
  // Split on white space into an argument vector: no shell sees the arguments.
  std::vector<std::string> argv = {REHAB_CLI_PATH};
  std::istringstream in(args);
  std::string a;
  while (in >> a) argv.push_back(a);
  return run_cli(argv, out, err);
}

nlohmann::json cli_json(const std::string& args) {
  std::string out, err;
  const int rc = run_cli(args + " --json", &out, &err);
  EXPECT_EQ(rc, 0) << args << "\n" << err;
  return rc == 0 ? nlohmann::json::parse(out) : nlohmann::json::object();
}

int run_cli(const std::vector<std::string>& argv, std::string* out, std::string* err) {
  std::vector<std::string> full = argv;
  if (full.empty() || full[0] != REHAB_CLI_PATH) full.insert(full.begin(), REHAB_CLI_PATH);
  io::ProcessOptions opt;
  opt.timeout_s = 600.0;  // catches a hang; never a speed assertion
  const auto r = io::run_process(full, opt);
  if (out) *out = r.out;
  if (err) *err = r.err + r.error;
  return r.started && !r.timed_out && r.signal == 0 ? r.exit_code : -1;
}

}  // namespace rehab::test
