#include "rehab/io/process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>

extern char** environ;

namespace rehab::io {
namespace {

struct Pipe {
  int fd[2] = {-1, -1};
  bool open() { return ::pipe2(fd, O_CLOEXEC) == 0; }
  void close_end(int i) {
    if (fd[i] >= 0) ::close(fd[i]);
    fd[i] = -1;
  }
  ~Pipe() {
    close_end(0);
    close_end(1);
  }
};

}  // namespace

std::string find_on_path(const std::string& program) {
  if (program.find('/') != std::string::npos)
    return ::access(program.c_str(), X_OK) == 0 ? program : "";
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= p.size()) {
    size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    std::string dir = p.substr(start, end - start);
    if (dir.empty()) dir = ".";
    const std::string full = dir + "/" + program;
    struct stat st {};
    if (::stat(full.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(full.c_str(), X_OK) == 0)
      return full;
    start = end + 1;
  }
  return "";
}

ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& opt) {
  ProcessResult r;
  if (argv.empty()) {
    r.error = "empty argument vector";
    return r;
  }
  const std::string exe = find_on_path(argv[0]);
  if (exe.empty()) {
    r.error = "'" + argv[0] + "' not found" +
              (argv[0].find('/') == std::string::npos ? " on PATH" : " or not executable");
    return r;
  }
  Pipe in, out, err;
  if (!in.open() || !out.open() || !err.open()) {
    r.error = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, in.fd[0], 0);
  if (opt.capture_stdout) posix_spawn_file_actions_adddup2(&fa, out.fd[1], 1);
  if (opt.capture_stderr) posix_spawn_file_actions_adddup2(&fa, err.fd[1], 2);
  if (!opt.working_dir.empty()) posix_spawn_file_actions_addchdir_np(&fa, opt.working_dir.c_str());
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, exe.c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    r.error = "cannot start '" + exe + "': " + std::strerror(rc);
    return r;
  }
  r.started = true;
  in.close_end(0);
  out.close_end(1);
  err.close_end(1);
  size_t written = 0;
  if (opt.stdin_data.empty())
    in.close_end(1);
  else
    ::fcntl(in.fd[1], F_SETFL, O_NONBLOCK);
  // A child that fills a pipe while we wait would deadlock: read both streams as they come.
  bool killed = false;
  while (out.fd[0] >= 0 || err.fd[0] >= 0 || in.fd[1] >= 0) {
    pollfd fds[3];
    int nf = 0;
    int idx_out = -1, idx_err = -1, idx_in = -1;
    if (out.fd[0] >= 0) fds[idx_out = nf++] = {out.fd[0], POLLIN, 0};
    if (err.fd[0] >= 0) fds[idx_err = nf++] = {err.fd[0], POLLIN, 0};
    if (in.fd[1] >= 0) fds[idx_in = nf++] = {in.fd[1], POLLOUT, 0};
    int wait_ms = -1;
    if (opt.timeout_s > 0.0) {
      const double left =
          opt.timeout_s -
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (left <= 0.0) {
        ::kill(pid, SIGKILL);
        killed = true;
        break;
      }
      wait_ms = static_cast<int>(left * 1000.0) + 1;
    }
    const int n = ::poll(fds, static_cast<nfds_t>(nf), wait_ms);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    char buf[8192];
    auto drain = [&](int idx, Pipe& p, std::string& sink) {
      if (idx < 0 || !(fds[idx].revents & (POLLIN | POLLHUP | POLLERR))) return;
      const ssize_t k = ::read(p.fd[0], buf, sizeof(buf));
      if (k > 0)
        sink.append(buf, static_cast<size_t>(k));
      else if (k == 0 || errno != EINTR)
        p.close_end(0);
    };
    drain(idx_out, out, r.out);
    drain(idx_err, err, r.err);
    if (idx_in >= 0 && (fds[idx_in].revents & (POLLOUT | POLLERR | POLLHUP))) {
      const ssize_t k =
          ::write(in.fd[1], opt.stdin_data.data() + written, opt.stdin_data.size() - written);
      if (k > 0) written += static_cast<size_t>(k);
      if (k < 0 && errno != EAGAIN && errno != EINTR) in.close_end(1);
      if (written >= opt.stdin_data.size()) in.close_end(1);
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.timed_out = killed;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

}  // namespace rehab::io
