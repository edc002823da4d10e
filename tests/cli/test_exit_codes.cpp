// Issue 34: one exit code per kind of problem (README, "Exit codes"). A port in use is the input
// given (--port), found before anything runs: exit 2 for `rehab serve` (TCP) and `rehab
// sim-server` (UDP) alike; sim-server's was 1. The port is one this test holds: bound to port 0
// and read back, so no fixed port can collide with another process.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "rehab/io/process.hpp"

namespace {

/// A socket of `type` bound (and, for TCP, listening) on 127.0.0.1 at a free port, closed at
/// the end of the test.
struct HeldPort {
  int fd = -1;
  int port = 0;
  explicit HeldPort(int type) {
    fd = ::socket(AF_INET, type | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        (type == SOCK_STREAM && ::listen(fd, 4) != 0) ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
      return;
    port = ntohs(a.sin_port);
  }
  ~HeldPort() {
    if (fd >= 0) ::close(fd);
  }
  HeldPort(const HeldPort&) = delete;
  HeldPort& operator=(const HeldPort&) = delete;
};

rehab::io::ProcessResult run(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {REHAB_CLI_PATH};
  argv.insert(argv.end(), args.begin(), args.end());
  rehab::io::ProcessOptions opt;
  opt.timeout_s = 60.0;  // a hang (a server that serves instead of failing) is caught
  return rehab::io::run_process(argv, opt);
}

TEST(ExitCodes, PortInUseIsTwoForServeAndSimServer) {
  const HeldPort tcp(SOCK_STREAM), udp(SOCK_DGRAM);
  ASSERT_GT(tcp.port, 0);
  ASSERT_GT(udp.port, 0);
  const std::string t = std::to_string(tcp.port), u = std::to_string(udp.port);
  for (const auto& [args, needles] :
       std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>>{
           {{"serve", "--port", t, "--no-db"}, {"--port", "127.0.0.1:" + t, "in use"}},
           {{"sim-server", "--port", u}, {"--port", "127.0.0.1:" + u}}}) {
    const auto r = run(args);
    ASSERT_TRUE(r.started) << r.error;
    EXPECT_FALSE(r.timed_out) << args[0];
    EXPECT_EQ(r.exit_code, 2) << args[0] << "\n" << r.err;
    for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << n << "\n" << r.err;
    EXPECT_EQ(r.out, "") << args[0];
  }
}

}  // namespace
