#include "test_util.hpp"

#include <sstream>

#include "rehab/io/process.hpp"

namespace rehab::test {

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
