// Session records through the CLI (docs/SESSIONS.md): every experiment records its trial,
// `rehab sessions list|show|export`, --db/--no-db/--subject, `--calibration latest`, the error
// exits, and a SIGKILL in the middle of a `rehab clock` trial.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "../test_util.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/process.hpp"
#include "rehab/io/session_store.hpp"

extern char** environ;

namespace fs = std::filesystem;
using nlohmann::json;
using rehab::test::run_cli;

namespace {

// A fresh folder for one test ("rehab-sessions-cli-XXXXXX" under the temp dir), removed at its end.
struct TempDir : rehab::test::TempDir {
  TempDir() : rehab::test::TempDir("rehab-sessions-cli-") {}
};

/// Runs the CLI and parses its stdout as JSON; a test failure (and null) if the exit code is not
/// `want`.
json cli(const std::vector<std::string>& args, int want = 0, std::string* err_out = nullptr) {
  std::string out, err;
  const int rc = run_cli(args, &out, &err);
  std::string line;
  for (const auto& a : args) line += " " + a;
  EXPECT_EQ(rc, want) << line << "\n" << err;
  if (err_out) *err_out = err;
  if (rc != 0 || out.empty()) return json();
  return json::parse(out, nullptr, false);
}

/// Runs the CLI under `env_args` (e.g. "XDG_DATA_HOME=/x", "-u", "XDG_DATA_HOME") via env(1),
/// an argument vector, no shell.
int run_with_env(const std::vector<std::string>& env_args, const std::vector<std::string>& args,
                 std::string* err = nullptr) {
  std::vector<std::string> argv = {"/usr/bin/env"};
  argv.insert(argv.end(), env_args.begin(), env_args.end());
  argv.push_back(REHAB_CLI_PATH);
  argv.insert(argv.end(), args.begin(), args.end());
  rehab::io::ProcessOptions opt;
  opt.timeout_s = 600.0;
  const auto r = rehab::io::run_process(argv, opt);
  if (err) *err = r.err;
  return r.started && !r.timed_out && r.signal == 0 ? r.exit_code : -1;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The first column of the first row of `sql` on a plain connection (a second reader beside the
/// CLI's writer; WAL lets both run).
std::string query(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  std::string r;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 10000);
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0))
      r = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    sqlite3_finalize(s);
  }
  sqlite3_close(db);
  return r;
}

/// The names in `dir`: a reader must add none (no -wal, no -shm).
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.insert(e.path().filename().string());
  return n;
}

/// Runs the CLI as a user to whom file modes apply: this user, or, under root (which ignores
/// them), the user nobody through setpriv(1). False when neither is possible.
bool run_as_user(const std::vector<std::string>& args, int* rc, std::string* out,
                 std::string* err) {
  std::vector<std::string> argv;
  if (::geteuid() == 0) {
    if (!fs::exists("/usr/bin/setpriv")) return false;
    argv = {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--"};
  }
  argv.push_back(REHAB_CLI_PATH);
  argv.insert(argv.end(), args.begin(), args.end());
  rehab::io::ProcessOptions opt;
  opt.timeout_s = 120.0;
  const auto r = rehab::io::run_process(argv, opt);
  *rc = r.started && !r.timed_out && r.signal == 0 ? r.exit_code : -1;
  *out = r.out;
  *err = r.err + r.error;
  return true;
}

}  // namespace

// Issue 34: `sessions list/show/export` opened the file read-write, left -wal and -shm files
// beside it, and failed on a read-only file in a read-only folder.
TEST(SessionsCli, ReadersCreateNothingAndReadAReadOnlyFileInAReadOnlyFolder) {
  TempDir d, e;
  const std::string db = d.file("s.db");
  cli({"ellipses", "--db", db, "--json"});
  cli({"ellipses", "--db", db, "--seed", "2", "--json"});
  ASSERT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  ASSERT_EQ(list["sessions"][0]["trials"].size(), 2u) << list.dump();
  const std::string id = list["sessions"][0]["trials"][1]["id"].dump();
  const json show = cli({"sessions", "show", id, "--db", db, "--json"});
  EXPECT_EQ(show["seed"], 2);
  cli({"sessions", "show", "--session", "1", "--db", db, "--json"});
  cli({"sessions", "export", "--db", db, "--out", e.file("all"), "--json"});
  EXPECT_EQ(names_in(d.path), std::set<std::string>{"s.db"});

  // The file and its folder read-only (r--r--r--, r-xr-xr-x) for the user who reads them.
  fs::permissions(db, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  fs::permissions(d.path, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                              fs::perms::group_exec | fs::perms::others_read |
                              fs::perms::others_exec);
  fs::permissions(e.path, fs::perms::all);  // the export's folder: writable for that user
  int rc = 0;
  std::string out, err;
  if (!run_as_user({"sessions", "list", "--db", db, "--json"}, &rc, &out, &err)) {
    fs::permissions(d.path, fs::perms::owner_all);
    GTEST_SKIP() << "root without setpriv: no user to whom file modes apply";
  }
  EXPECT_EQ(rc, 0) << err;
  EXPECT_EQ(json::parse(out, nullptr, false), list);
  ASSERT_TRUE(run_as_user({"sessions", "show", id, "--db", db, "--json"}, &rc, &out, &err));
  EXPECT_EQ(rc, 0) << err;
  EXPECT_EQ(json::parse(out, nullptr, false), show);
  ASSERT_TRUE(run_as_user({"sessions", "export", "--db", db, "--csv", e.file("trials.csv")}, &rc,
                          &out, &err));
  EXPECT_EQ(rc, 0) << err;
  EXPECT_EQ(read_text(e.file("trials.csv")), read_text(e.file("all/trials.csv")));
  // A writer is refused on that file (exit 2, before the run), and nothing appears beside it.
  ASSERT_TRUE(run_as_user({"ellipses", "--db", db, "--json"}, &rc, &out, &err));
  EXPECT_EQ(rc, 2) << err;
  EXPECT_NE(err.find("read-only"), std::string::npos) << err;
  EXPECT_EQ(out, "");
  EXPECT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
  fs::permissions(d.path, fs::perms::owner_all);
}

// Issue 34: a read-only database file was exit 1 (its first INSERT failed after the run began),
// a read-only folder exit 2. Both are the --db given, refused before the run: exit 2.
TEST(SessionsCli, WriterRefusesAReadOnlyFileOrFolderWithExitTwo) {
  TempDir d;
  const fs::path file_ro = d.path / "file_ro", dir_ro = d.path / "dir_ro";
  fs::create_directories(file_ro);
  fs::create_directories(dir_ro);
  const std::string a = (file_ro / "s.db").string(), b = (dir_ro / "s.db").string();
  cli({"ellipses", "--db", a, "--json"});
  cli({"ellipses", "--db", b, "--json"});
  fs::permissions(d.path, fs::perms::owner_all | fs::perms::group_exec | fs::perms::others_exec);
  // a: a read-only file in a writable folder; b: a writable file in a read-only folder.
  fs::permissions(file_ro, fs::perms::all);
  fs::permissions(a, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  fs::permissions(b, fs::perms::all);
  fs::permissions(dir_ro, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                              fs::perms::group_exec | fs::perms::others_read |
                              fs::perms::others_exec);
  for (const auto& [db, needle] : {std::pair<std::string, std::string>{a, "is read-only"},
                                   std::pair<std::string, std::string>{b, "folder"}}) {
    int rc = 0;
    std::string out, err;
    if (!run_as_user({"ellipses", "--db", db, "--json"}, &rc, &out, &err)) {
      fs::permissions(dir_ro, fs::perms::owner_all);
      GTEST_SKIP() << "root without setpriv: no user to whom file modes apply";
    }
    EXPECT_EQ(rc, 2) << db << "\n" << err;
    EXPECT_NE(err.find(db), std::string::npos) << err;
    EXPECT_NE(err.find(needle), std::string::npos) << err;
    EXPECT_EQ(out, "");
    EXPECT_EQ(names_in(fs::path(db).parent_path()), std::set<std::string>{"s.db"}) << db;
    // ... and the reader reads them both.
    ASSERT_TRUE(run_as_user({"sessions", "list", "--db", db, "--json"}, &rc, &out, &err));
    EXPECT_EQ(rc, 0) << db << "\n" << err;
  }
  fs::permissions(dir_ro, fs::perms::owner_all);
}

// A reader beside a running writer reads through the writer's -wal: the newest commit shows.
TEST(SessionsCli, ReaderSeesTheCommitsOfAnOpenWriter) {
  TempDir d;
  const std::string db = d.file("s.db");
  cli({"ellipses", "--db", db, "--json"});
  {
    auto w = rehab::io::SessionStore::open(db);
    rehab::io::TrialInfo t;
    t.experiment = "clock";
    t.device = "cbm-motus";
    t.software_version = "test";
    w->begin_trial(t);
    ASSERT_TRUE(fs::exists(db + "-wal"));
    const json list = cli({"sessions", "list", "--db", db, "--json"});
    ASSERT_EQ(list["sessions"][0]["trials"].size(), 2u) << list.dump();
    EXPECT_EQ(list["sessions"][0]["trials"][1]["status"], "incomplete");
  }
  EXPECT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
}

TEST(SessionsCli, ExperimentRecordsItsTrial) {
  TempDir d;
  const std::string db = d.file("s.db");
  const json result = cli({"ellipses", "--db", db, "--json"});
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  ASSERT_EQ(list["sessions"].size(), 1u) << list.dump(2);
  const auto& s = list["sessions"][0];
  EXPECT_EQ(s["subject"], "sim");
  EXPECT_TRUE(s["id"].is_number_integer());
  EXPECT_TRUE(s["started_utc"].is_string());
  ASSERT_EQ(s["trials"].size(), 1u);
  const auto& t = s["trials"][0];
  EXPECT_EQ(t["experiment"], "ellipses");
  EXPECT_EQ(t["device"], "cbm-motus");
  EXPECT_EQ(t["seed"], 1);
  EXPECT_EQ(t["status"], "complete");
  EXPECT_EQ(t["metrics"], result);

  const json show = cli({"sessions", "show", t["id"].dump(), "--db", db, "--json"});
  EXPECT_TRUE(show["parameters"].is_object() && !show["parameters"].empty());
  EXPECT_EQ(show["software_version"], rehab::io::version());
  EXPECT_EQ(show["started_utc"].get<std::string>().back(), 'Z');
  EXPECT_EQ(show["ended_utc"].get<std::string>().back(), 'Z');
  EXPECT_EQ(show["command_line"][1], "ellipses");
  EXPECT_TRUE(show["safety_events"].empty());
  const json ses = cli({"sessions", "show", "--session", s["id"].dump(), "--db", db, "--json"});
  EXPECT_EQ(ses["trials"][0]["id"], t["id"]);

  std::string out;
  ASSERT_EQ(run_cli({"sessions", "list", "--db", db}, &out), 0);
  EXPECT_NE(out.find("ellipses"), std::string::npos) << out;
  EXPECT_NE(out.find("(UTC)"), std::string::npos) << out;
  EXPECT_NE(out.find("duration [s]"), std::string::npos) << out;
  ASSERT_EQ(run_cli({"sessions", "show", t["id"].dump(), "--db", db}, &out), 0);
  EXPECT_NE(out.find("parameters"), std::string::npos) << out;
  EXPECT_NE(out.find("software version"), std::string::npos) << out;
}

TEST(SessionsCli, ClockKeepsItsEpisodeLogAndExports) {
  TempDir d;
  const std::string db = d.file("s.db");
  cli({"clock", "--db", db, "--subject", "P01", "--seed", "3", "--json"});
  const json t = cli({"sessions", "show", "1", "--db", db, "--json"});
  EXPECT_EQ(t["subject"], "P01");
  EXPECT_EQ(t["seed"], 3);
  EXPECT_FALSE(t["controller"].get<std::string>().empty());
  EXPECT_GT(t["samples"]["rows"].get<int>(), 1000);
  ASSERT_FALSE(t["samples"]["columns"].empty());
  EXPECT_EQ(t["samples"]["columns"][0], (json{{"name", "t"}, {"unit", "s"}}));

  const fs::path out = d.path / "export";
  const json files = cli({"sessions", "export", "--db", db, "--out", out.string(), "--json"});
  EXPECT_EQ(files["files"].size(), 5u) << files.dump();
  for (const char* f : {"sessions.csv", "trials.csv", "safety_events.csv", "calibrations.csv",
                        "samples/trial_1.csv"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  EXPECT_EQ(read_text(out / "samples/trial_1.csv").rfind("t [s],", 0), 0u);
  const std::string trials = read_text(out / "trials.csv");
  EXPECT_NE(trials.find("P01"), std::string::npos);
  EXPECT_NE(trials.find("duration [s]"), std::string::npos);

  const std::string csv = d.file("trials_only.csv");
  cli({"sessions", "export", "--db", db, "--csv", csv, "--json"});
  EXPECT_EQ(read_text(csv), trials);
}

TEST(SessionsCli, SafetyStopIsRecorded) {
  TempDir d;
  const std::string db = d.file("s.db");
  std::string out, err;
  ASSERT_EQ(run_cli({"clock", "--set", "safety.max_force_n=0.5", "--db", db, "--json"}, &out, &err),
            1);
  EXPECT_EQ(out, "");
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  ASSERT_EQ(list["sessions"][0]["trials"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["trials"][0]["status"], "safety-stop");
  const json t = cli({"sessions", "show", "1", "--db", db, "--json"});
  ASSERT_EQ(t["safety_events"].size(), 1u);
  const std::string cause = t["safety_events"][0]["cause"];
  EXPECT_FALSE(cause.empty());
  EXPECT_NE(err.find(cause), std::string::npos) << err << "\nvs " << cause;
  EXPECT_TRUE(t["ended_utc"].is_string());
}

TEST(SessionsCli, RefusedRunLeavesNoTrial) {
  TempDir d;
  const std::string db = d.file("s.db");
  cli({"clock", "--db", db, "--calibration", d.file("missing.json")}, 2);
  EXPECT_TRUE(cli({"sessions", "list", "--db", db, "--json"})["sessions"].empty());
}

TEST(SessionsCli, DefaultFileSubjectAndNoDb) {
  TempDir d;
  std::string err;
  const std::string xdg = "XDG_DATA_HOME=" + d.file("xdg");
  EXPECT_EQ(run_with_env({xdg}, {"ellipses", "--no-db", "--json"}), 0);
  EXPECT_FALSE(fs::exists(d.file("xdg"))) << "--no-db created the data folder";
  EXPECT_EQ(run_with_env({xdg}, {"devices", "--json"}), 0);
  EXPECT_EQ(run_with_env({xdg}, {"params", "--json"}), 0);
  EXPECT_FALSE(fs::exists(d.file("xdg"))) << "a command that is no experiment recorded";
  EXPECT_EQ(run_with_env({xdg}, {"ellipses", "--subject", "S_2", "--json"}), 0);
  const std::string deflt = d.file("xdg/rehab/sessions.db");
  ASSERT_TRUE(fs::is_regular_file(deflt));
  std::string out;
  rehab::io::ProcessOptions opt;
  const auto r = rehab::io::run_process(
      {"/usr/bin/env", xdg, REHAB_CLI_PATH, "sessions", "list", "--json"}, opt);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["sessions"][0]["subject"], "S_2");

  // Without XDG_DATA_HOME: $HOME/.local/share/rehab/sessions.db.
  EXPECT_EQ(run_with_env({"-u", "XDG_DATA_HOME", "HOME=" + d.file("home")}, {"ellipses", "--json"}),
            0);
  EXPECT_TRUE(fs::is_regular_file(d.file("home/.local/share/rehab/sessions.db")));

  for (const std::string& bad :
       std::vector<std::string>{"Jane Doe", "", std::string(33, 'a'), "p\xc3\xa4"}) {
    EXPECT_EQ(run_cli({"ellipses", "--db", d.file("x.db"), "--subject", bad}, nullptr, &err), 2)
        << bad;
    EXPECT_NE(err.find("--subject"), std::string::npos) << err;
  }
  EXPECT_EQ(run_cli({"ellipses", "--db", d.file("x.db"), "--no-db"}, nullptr, &err), 2);
  EXPECT_FALSE(fs::exists(d.file("x.db")));
}

TEST(SessionsCli, SweepRunsRecordThemselves) {
  TempDir d;
  const std::string db = d.file("s.db");
  cli({"sweep", "--seeds", "3", "--jobs", "2", "--json", "--", "ellipses", "--db", db});
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  ASSERT_EQ(list["sessions"].size(), 1u);
  std::set<uint64_t> seeds;
  for (const auto& t : list["sessions"][0]["trials"]) {
    EXPECT_EQ(t["status"], "complete");
    seeds.insert(t["seed"].get<uint64_t>());
  }
  EXPECT_EQ(seeds, (std::set<uint64_t>{1, 2, 3}));
}

TEST(SessionsCli, CalibrationLatest) {
  TempDir d;
  const std::string db = d.file("s.db");
  std::string err;
  cli({"clock", "--db", db, "--calibration", "latest"}, 2, &err);
  EXPECT_NE(err.find("latest"), std::string::npos) << err;
  EXPECT_NE(err.find("rehab identify friction"), std::string::npos) << err;

  const std::string out = d.file("cal");
  cli({"identify", "friction", "--db", db, "--out", out, "--json"});
  const json stored = cli({"clock", "--db", db, "--calibration", "latest", "--json"});
  const json from_file =
      cli({"clock", "--no-db", "--calibration", out + "/calibration.json", "--json"});
  EXPECT_FALSE(stored.is_null());
  EXPECT_EQ(stored, from_file) << "latest must be the record identify wrote";
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  ASSERT_EQ(list["sessions"][0]["trials"].size(), 2u);
  const json t = cli(
      {"sessions", "show", list["sessions"][0]["trials"][1]["id"].dump(), "--db", db, "--json"});
  EXPECT_EQ(t["calibration_id"], 1);
  const json first = cli({"sessions", "show", "1", "--db", db, "--json"});
  ASSERT_EQ(first["calibrations_stored"].size(), 1u);
  EXPECT_EQ(first["calibrations_stored"][0]["kind"], "friction");
  EXPECT_NE(read_text(d.path / "cal/calibration.json").find("\"device\""), std::string::npos);

  // The constrained task needs the force-current relation: a friction record does not do.
  cli({"constrained", "--db", db, "--calibration", "latest"}, 2, &err);
  EXPECT_NE(err.find("force-current"), std::string::npos) << err;
}

TEST(SessionsCli, ErrorsExitTwo) {
  TempDir d;
  std::string err;
  cli({"sessions", "list", "--db", d.file("none/x.db")}, 2, &err);
  EXPECT_NE(err.find("no session database"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(d.file("none")));
  {
    std::ofstream junk(d.file("junk.db"));
    for (int i = 0; i < 300; ++i) junk << "not a database ";
  }
  cli({"sessions", "list", "--db", d.file("junk.db")}, 2, &err);
  EXPECT_NE(err.find("junk.db"), std::string::npos) << err;

  const std::string db = d.file("s.db");
  rehab::io::SessionStore::open(db);
  std::string out;
  EXPECT_EQ(run_cli({"sessions", "list", "--db", db}, &out), 0);
  EXPECT_NE(out.find("no sessions"), std::string::npos);
  cli({"sessions", "show", "999", "--db", db}, 2, &err);
  EXPECT_NE(err.find("no trial with id 999"), std::string::npos) << err;
  cli({"sessions", "show", "abc", "--db", db}, 2);
  cli({"sessions", "show", "--session", "5", "--db", db}, 2);
  cli({"sessions", "export", "--db", db}, 2);
  cli({"sessions", "export", "--db", db, "--out", d.file("a"), "--csv", d.file("b")}, 2);

  query(db, "PRAGMA user_version = 99");
  cli({"sessions", "list", "--db", db}, 2, &err);
  EXPECT_NE(err.find("newer"), std::string::npos) << err;
  cli({"ellipses", "--db", db}, 2, &err);
  EXPECT_NE(err.find("newer"), std::string::npos) << err;
}

// Done-when of issue 12: SIGKILL during a trial. One `rehab clock` trial completes; a second is
// killed while it runs. On reopen PRAGMA integrity_check is ok, the first trial is intact and the
// killed one says "incomplete". No timing is asserted: the kill waits for the trial's row.
TEST(SessionsCli, SigkillDuringClockTrial) {
  TempDir d;
  const std::string db = d.file("crash.db");
  const json first = cli({"clock", "--db", db, "--json"});
  ASSERT_FALSE(first.is_null());

  bool killed = false;
  for (int attempt = 0; attempt < 3 && !killed; ++attempt) {
    std::vector<std::string> args = {REHAB_CLI_PATH, "clock", "--db", db};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    const int rc = ::posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ASSERT_EQ(rc, 0);
    const auto t0 = std::chrono::steady_clock::now();
    int status = 0;
    bool exited = false;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(300)) {
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;  // finished before we saw it run: try again
        break;
      }
      if (query(db, "SELECT count(*) FROM trials WHERE status = 'incomplete'") == "1") {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
        exited = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!exited) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
    }
  }
  ASSERT_TRUE(killed) << "never caught the clock trial running";

  {
    auto s = rehab::io::SessionStore::open(db, rehab::io::SessionStore::Mode::kExisting);
    EXPECT_EQ(s->integrity_check(), "ok");
  }
  const json list = cli({"sessions", "list", "--db", db, "--json"});
  const auto& trials = list["sessions"][0]["trials"];
  ASSERT_GE(trials.size(), 2u);
  EXPECT_EQ(trials[0]["status"], "complete");
  EXPECT_EQ(trials[0]["metrics"], first);
  for (size_t i = 0; i + 1 < trials.size(); ++i) EXPECT_EQ(trials[i]["status"], "complete");
  EXPECT_EQ(trials.back()["status"], "incomplete");
  EXPECT_TRUE(trials.back()["ended_utc"].is_null());
  // The first trial's time series survived whole.
  const json t = cli({"sessions", "show", "1", "--db", db, "--json"});
  EXPECT_GT(t["samples"]["rows"].get<int>(), 1000);
  // And the file takes the next trial.
  cli({"ellipses", "--db", db});
}
