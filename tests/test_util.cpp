#include "test_util.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace rehab::test {

int run_cli(const std::string& args, std::string* out, std::string* err) {
  static int counter = 0;
  const std::string err_file =
      "/tmp/rehab_test_stderr_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::string cmd = std::string(REHAB_CLI_PATH) + " " + args + " 2>" + err_file;
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string o;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) o.append(buf, n);
  const int status = ::pclose(p);
  std::ifstream f(err_file);
  std::stringstream ss;
  ss << f.rdbuf();
  std::remove(err_file.c_str());
  if (out) *out = o;
  if (err) *err = ss.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace rehab::test
