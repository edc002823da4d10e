// Issue 34, item 5: `--out` stays all or nothing when the run is interrupted. `rehab clock --out X`
// runs as a child process (fork/exec of an argument vector, never a shell); once its staging
// folder exists it gets SIGTERM or SIGINT and must exit 143 or 130 leaving nothing: no staging
// folder, no partial file, not even the parent folder it created, nothing in TMPDIR.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kCli = REHAB_CLI_PATH;
constexpr double kStartTimeoutS = 60.0;  ///< generous: catches a child that never stages
constexpr double kExitTimeoutS = 30.0;   ///< generous: catches a child that ignores the signal

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Starts `rehab args...` in `work` with TMPDIR = `tmp`, stdout to /dev/null and stderr into
/// `err_file`; SIGINT and SIGTERM at their default action and unblocked, whatever this process
/// inherited (a background job ignores SIGINT).
pid_t start_cli(const std::vector<std::string>& args, const fs::path& work, const fs::path& tmp,
                const fs::path& err_file) {
  std::vector<std::string> argv = {kCli};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "TMPDIR=", 7) != 0) env.push_back(*e);
  env.push_back("TMPDIR=" + tmp.string());
  std::vector<char*> cenv;
  for (auto& e : env) cenv.push_back(e.data());
  cenv.push_back(nullptr);
  const std::string err_path = err_file.string(), work_path = work.string();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  // Child: async-signal-safe calls only.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  ::sigaction(SIGINT, &dfl, nullptr);
  ::sigaction(SIGTERM, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  const int null = ::open("/dev/null", O_WRONLY);
  const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (null < 0 || err < 0 || ::dup2(null, 1) < 0 || ::dup2(err, 2) < 0 ||
      ::chdir(work_path.c_str()) != 0)
    ::_exit(126);
  ::execve(cargv[0], cargv.data(), cenv.data());
  ::_exit(127);
}

/// Waits for the child; its exit code, or -1 (killed by a signal), -2 (timed out, killed).
int wait_for(pid_t pid, double timeout_s, int* signal_out) {
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  for (;;) {
    if (::waitpid(pid, &status, WNOHANG) == pid) break;
    if (since(t0) > timeout_s) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  *signal_out = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// A staging folder (`.NAME.rehab-...`) under `dir`, or empty.
std::string staging_under(const fs::path& dir) {
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.rfind(".out.rehab-", 0) == 0) return n;
  }
  return "";
}

std::string listing(const fs::path& dir) {
  std::string r;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    r += "  " + it->path().lexically_relative(dir).string() + "\n";
  return r.empty() ? "  (nothing)\n" : r;
}

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// A fresh case folder under /tmp: `work` (the run's working folder) and `tmp` (its TMPDIR).
struct CaseDirs {
  fs::path base, work, tmp;
};
CaseDirs make_case_dirs(const std::string& prefix) {
  std::string base_name = "/tmp/" + prefix + "-XXXXXX";
  if (!::mkdtemp(base_name.data())) return {};
  const fs::path base(base_name);
  fs::create_directories(base / "work");
  fs::create_directories(base / "tmp");
  return {base, base / "work", base / "tmp"};
}

/// A clock of 18 x 2 min simulated (about a minute of wall time or more), so the run is still
/// going when the test signals or kills it; writes into `out`.
pid_t start_long_clock(const CaseDirs& d, const fs::path& out) {
  return start_cli({"clock", "--no-db", "--set", "exercise.clock.move_time_s=60", "--set",
                    "exercise.clock.hold_time_s=60", "--out", out.string()},
                   d.work, d.tmp, d.base / "stderr.txt");
}

}  // namespace

TEST(OutSignals, SigtermAndSigintDuringARunRemoveTheStagingFolderAndExit143Or130) {
  for (const auto& [sig, code] : {std::pair{SIGTERM, 143}, std::pair{SIGINT, 130}}) {
    const CaseDirs d = make_case_dirs("rehab-out-signal");
    ASSERT_FALSE(d.base.empty());
    const fs::path &base = d.base, &work = d.work, &tmp = d.tmp;
    // `sub` is created by the run and must go too.
    const pid_t pid = start_long_clock(d, work / "sub" / "out");
    ASSERT_GT(pid, 0);
    const auto t0 = std::chrono::steady_clock::now();
    std::string staging;
    int status = 0;
    bool exited = false;
    while (staging.empty() && since(t0) < kStartTimeoutS) {
      staging = staging_under(work / "sub");
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_FALSE(exited) << "the run ended before it was signalled; stderr: "
                         << read_text(base / "stderr.txt");
    if (staging.empty()) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      FAIL() << "no staging folder within " << kStartTimeoutS << " s:\n" << listing(work);
    }
    // Let it write into the staging folder a moment (the calibration runs first): the signal
    // comes in the middle of the run, not at its first step.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_EQ(::kill(pid, sig), 0);
    int by_signal = 0;
    const int rc = wait_for(pid, kExitTimeoutS, &by_signal);
    const std::string err = read_text(base / "stderr.txt");
    EXPECT_EQ(rc, code) << "signal " << sig << " (killed by signal " << by_signal
                        << "); stderr: " << err;
    EXPECT_EQ(by_signal, 0);
    EXPECT_EQ(listing(work), "  (nothing)\n")
        << "left after signal " << sig << " (staging was " << staging << ")";
    EXPECT_EQ(listing(tmp), "  (nothing)\n") << "left in TMPDIR after signal " << sig;
    fs::remove_all(base);
  }
}

// A SIGKILLed run cannot clean up: its staging folder stays until the next run into the same
// parent folder sees that its owner is dead and removes it (and only it).
TEST(OutSignals, TheNextRunRemovesASigkilledRunsStagingFolder) {
  const CaseDirs d = make_case_dirs("rehab-out-sigkill");
  ASSERT_FALSE(d.base.empty());
  const fs::path &base = d.base, &work = d.work, &tmp = d.tmp;
  const pid_t pid = start_long_clock(d, work / "out");
  ASSERT_GT(pid, 0);
  const auto t0 = std::chrono::steady_clock::now();
  std::string staging;
  while (staging.empty() && since(t0) < kStartTimeoutS) {
    staging = staging_under(work);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(pid, SIGKILL);
  int by_signal = 0;
  wait_for(pid, kExitTimeoutS, &by_signal);
  ASSERT_FALSE(staging.empty()) << "no staging folder within " << kStartTimeoutS << " s";
  EXPECT_EQ(by_signal, SIGKILL);
  ASSERT_TRUE(fs::is_directory(work / staging)) << "a SIGKILLed run removed its folder?";
  // A folder of the same pattern whose owner is this (live) test process is kept.
  std::ifstream stat("/proc/self/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  std::istringstream rest(text.substr(text.rfind(')') + 1));
  std::string start;
  for (int field = 3; field <= 22 && rest >> start; ++field) {
  }
  const std::string boot = staging.substr(std::strlen(".out.rehab-"), 8);
  const std::string live =
      ".out.rehab-" + boot + "-" + std::to_string(::getpid()) + "-" + start + "-L1ve00";
  fs::create_directories(work / live);

  const pid_t next = start_cli({"ellipses", "--no-db", "--out", (work / "next").string()}, work,
                               tmp, base / "stderr2.txt");
  const int rc = wait_for(next, kExitTimeoutS, &by_signal);
  EXPECT_EQ(rc, 0) << read_text(base / "stderr2.txt");
  EXPECT_FALSE(fs::exists(work / staging)) << "the dead run's staging folder is still there";
  EXPECT_TRUE(fs::is_directory(work / live)) << "a live owner's staging folder was removed";
  EXPECT_TRUE(fs::is_regular_file(work / "next" / "metadata.json"));
  fs::remove_all(base);
}
