// The session store (rehab/io/session_store.hpp): schema and migrations, the trial lifecycle,
// chunked time series, calibrations, CSV export, and a SIGKILL while samples are appended.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/session_store.hpp"

namespace fs = std::filesystem;
using rehab::ConfigError;
using rehab::io::SessionStore;
using rehab::io::TrialStatus;

namespace {

// A fresh folder for one test ("rehab-session-test-XXXXXX" under the temp dir), removed at its end.
struct TempDir : rehab::test::TempDir {
  TempDir() : rehab::test::TempDir("rehab-session-test-") {}
};

rehab::io::TrialInfo info(const std::string& experiment, const std::string& subject = "sim") {
  rehab::io::TrialInfo t;
  t.subject = subject;
  t.experiment = experiment;
  t.device = "cbm-motus";
  t.controller = "inverse-dynamics impedance";
  t.parameters = {{"controller", {{"kp", {100.0, 100.0}}}}};
  t.command_line = {"rehab", experiment};
  t.seed = 18446744073709551615ull;  // the largest seed: kept exactly (stored as text)
  t.software_version = "test";
  return t;
}

/// Runs one SQL statement of the test on a plain connection; returns the first column of the
/// first row as text.
std::string query(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr),
            SQLITE_OK);
  // A writer in another process may hold the lock for a moment (the crash test polls while its
  // child appends): wait for it as any reader would, rather than fail on SQLITE_BUSY.
  sqlite3_busy_timeout(db, 10000);
  sqlite3_stmt* s = nullptr;
  std::string r;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK) {
    if (sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0))
      r = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  } else {
    ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db);
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return r;
}

void expect_config_error(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no ConfigError (expected one mentioning '" << needle << "')";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(SessionStore, CreatesVersionedSchemaInWalMode) {
  TempDir d;
  const std::string f = d.file("sub/dir/sessions.db");
  {
    auto s = SessionStore::open(f);
    EXPECT_EQ(s->schema_version(), rehab::io::kSessionSchemaVersion);
    EXPECT_EQ(s->integrity_check(), "ok");
  }
  EXPECT_EQ(query(f, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(query(f, "PRAGMA user_version"), std::to_string(rehab::io::kSessionSchemaVersion));
  for (const char* table :
       {"subjects", "sessions", "trials", "calibrations", "safety_events", "samples"})
    EXPECT_EQ(
        query(f, std::string("SELECT count(*) FROM sqlite_schema WHERE name = '") + table + "'"),
        "1")
        << table;
  // Private to the user: the file and the folders it created.
  struct stat st {};
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat(d.file("sub").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
}

TEST(SessionStore, TrialLifecycleAndSessions) {
  TempDir d;
  auto s = SessionStore::open(d.file("s.db"));
  const int64_t a = s->begin_trial(info("clock"));
  auto list = s->list_json();
  ASSERT_EQ(list["sessions"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["subject"], "sim");
  ASSERT_EQ(list["sessions"][0]["trials"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["trials"][0]["status"], "incomplete");
  EXPECT_TRUE(list["sessions"][0]["trials"][0]["ended_utc"].is_null());

  rehab::io::TrialEnd end;
  end.metrics = {{"mean_m", 0.0012}, {"segments", {{{"name", "P2"}, {"max", 0.002}}}}};
  s->finish_trial(a, end);
  const int64_t b = s->begin_trial(info("backdrive"));
  rehab::io::TrialEnd stop;
  stop.status = TrialStatus::kSafetyStop;
  stop.safety_causes = {"force limit, x = 3.2 N"};
  s->finish_trial(b, stop);
  const int64_t c = s->begin_trial(info("clock", "P-07"));

  list = s->list_json();
  ASSERT_EQ(list["sessions"].size(), 2u) << "one session per subject and UTC day";
  const auto& trials = list["sessions"][0]["trials"];
  ASSERT_EQ(trials.size(), 2u);
  EXPECT_EQ(trials[0]["id"], a);
  EXPECT_EQ(trials[0]["status"], "complete");
  EXPECT_EQ(trials[0]["metrics"], end.metrics);
  EXPECT_EQ(trials[0]["seed"].get<uint64_t>(), 18446744073709551615ull);
  EXPECT_EQ(trials[1]["status"], "safety-stop");
  EXPECT_EQ(list["sessions"][1]["subject"], "P-07");
  EXPECT_EQ(list["sessions"][1]["trials"][0]["id"], c);

  const auto t = s->trial_json(b);
  EXPECT_EQ(t["experiment"], "backdrive");
  EXPECT_EQ(t["software_version"], "test");
  EXPECT_EQ(t["parameters"]["controller"]["kp"][0], 100.0);
  EXPECT_EQ(t["command_line"][1], "backdrive");
  ASSERT_EQ(t["safety_events"].size(), 1u);
  EXPECT_EQ(t["safety_events"][0]["cause"], "force limit, x = 3.2 N");
  EXPECT_TRUE(t["ended_utc"].is_string());
  EXPECT_GE(t["ended_utc"].get<std::string>(), t["started_utc"].get<std::string>());
  EXPECT_EQ(s->session_json(list["sessions"][0]["id"].get<int64_t>())["trials"].size(), 2u);

  expect_config_error([&] { s->trial_json(999); }, "no trial with id 999");
  expect_config_error([&] { s->session_json(999); }, "no session with id 999");
  expect_config_error([&] { s->begin_trial(info("clock", "Jane Doe")); }, "--subject");

  // A refused run leaves nothing, not even its session.
  const int64_t r = s->begin_trial(info("clock", "refused"));
  s->delete_trial(r);
  EXPECT_EQ(s->list_json()["sessions"].size(), 2u);
}

TEST(SessionStore, SubjectCodes) {
  EXPECT_TRUE(rehab::io::valid_subject_code("sim"));
  EXPECT_TRUE(rehab::io::valid_subject_code("P_01-b"));
  EXPECT_TRUE(rehab::io::valid_subject_code(std::string(32, 'a')));
  EXPECT_FALSE(rehab::io::valid_subject_code(""));
  EXPECT_FALSE(rehab::io::valid_subject_code(std::string(33, 'a')));
  EXPECT_FALSE(rehab::io::valid_subject_code("Jane Doe"));
  EXPECT_FALSE(rehab::io::valid_subject_code("a'; DROP TABLE trials; --"));
  EXPECT_FALSE(rehab::io::valid_subject_code("J\xc3\xb6rg"));
}

TEST(SessionStore, SamplesInChunks) {
  TempDir d;
  auto s = SessionStore::open(d.file("s.db"));
  const int64_t id = s->begin_trial(info("clock"));
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < 4500; ++i) rows.push_back({i * 0.01, std::sin(i * 0.1), -1e300 * i});
  s->append_samples(id, {"t", "x", "big"}, rows);
  auto t = s->samples(id);
  EXPECT_EQ(t.chunks, 3u);  // 2000 + 2000 + 500
  ASSERT_EQ(t.rows(), 4500u);
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t c = 0; c < 3; ++c) ASSERT_EQ(t.values[r * 3 + c], rows[r][c]) << r << "," << c;
  EXPECT_EQ(query(d.file("s.db"), "SELECT group_concat(n_rows) FROM samples"), "2000,2000,500");

  // More rows append chunks; other columns or a short row are refused.
  s->append_samples(id, {"t", "x", "big"}, {{45.0, 0.5, 0.0}});
  EXPECT_EQ(s->samples(id).rows(), 4501u);
  expect_config_error([&] { s->append_samples(id, {"t", "y", "big"}, {{1, 2, 3}}); }, "columns");
  expect_config_error([&] { s->append_samples(id, {"t", "x", "big"}, {{1, 2}}); }, "row 0");

  // A TrialLog keeps its units.
  rehab::core::TrialLog log;
  const int ct = log.add_column("t", "s");
  const int cx = log.add_column("x", "m");
  for (int i = 0; i < 10; ++i) {
    const size_t r = log.new_row();
    log.set(r, ct, i * 0.01);
    log.set(r, cx, i * 1e-3);
  }
  const int64_t id2 = s->begin_trial(info("clock"));
  s->append_samples(id2, log);
  t = s->samples(id2);
  EXPECT_EQ(t.units, (std::vector<std::string>{"s", "m"}));
  EXPECT_EQ(t.rows(), 10u);
  EXPECT_EQ(s->trial_json(id2)["samples"]["rows"], 10);
}

TEST(SessionStore, LatestCalibration) {
  TempDir d;
  auto s = SessionStore::open(d.file("s.db"));
  const int64_t t = s->begin_trial(info("identify friction"));
  rehab::io::TrialEnd end;
  end.calibrations = {{"cbm-motus", "friction", {{"n", 1}}}};
  s->finish_trial(t, end);
  s->add_calibration({"cbm-motus", "force-current", {{"n", 2}}});
  s->add_calibration({"cbm-motus", "friction", {{"n", 3}}});
  s->add_calibration({"tti-exo", "exo-friction", {{"n", 4}}});

  auto c = s->latest_calibration("cbm-motus", {"friction"});
  ASSERT_TRUE(c);
  EXPECT_EQ(nlohmann::json::parse(c->record)["n"], 3);
  c = s->latest_calibration("cbm-motus", {"force-current"});
  ASSERT_TRUE(c);
  EXPECT_EQ(nlohmann::json::parse(c->record)["n"], 2);
  c = s->latest_calibration("cbm-motus", {"force-current", "friction"});
  ASSERT_TRUE(c);
  EXPECT_EQ(c->kind, "friction");
  EXPECT_FALSE(s->latest_calibration("youbot-planar", {"friction"}));
  EXPECT_FALSE(s->latest_calibration("tti-exo", {"friction"}));
  const auto all = s->calibrations();
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all[0].trial_id, t);
  EXPECT_FALSE(all[1].trial_id);
}

TEST(SessionStore, MigratesOlderFilesAndRefusesNewerOnes) {
  TempDir d;
  // An empty file (version 0) is migrated to the current version.
  const std::string empty = d.file("empty.db");
  { std::ofstream(empty).flush(); }
  EXPECT_EQ(SessionStore::open(empty)->schema_version(), rehab::io::kSessionSchemaVersion);

  // A version-1 file with a trial, opened by a build that knows a migration 2: upgraded in
  // place, its rows kept.
  const std::string f = d.file("v1.db");
  int64_t id = 0;
  {
    auto s = SessionStore::open(f);
    ASSERT_EQ(s->schema_version(), 1);
    id = s->begin_trial(info("clock"));
    rehab::io::TrialEnd end;
    end.metrics = {{"mean_m", 0.5}};
    s->finish_trial(id, end);
  }
  // Reopening a version-1 file with this build's migrations accepts it unchanged.
  EXPECT_EQ(SessionStore::open(f)->trial_json(id)["metrics"]["mean_m"], 0.5);
  auto migrations = rehab::io::session_migrations();
  migrations.push_back({2, "ALTER TABLE trials ADD COLUMN operator_note TEXT NOT NULL DEFAULT ''"});
  {
    auto s = SessionStore::open(f, SessionStore::Mode::kExisting, migrations);
    EXPECT_EQ(s->schema_version(), 2);
    EXPECT_EQ(s->trial_json(id)["status"], "complete");
    EXPECT_EQ(s->integrity_check(), "ok");
  }
  EXPECT_EQ(query(f, "SELECT operator_note FROM trials WHERE id = 1"), "");
  // This build knows version 1 only: the version-2 file is refused, not misread.
  expect_config_error([&] { SessionStore::open(f); }, "newer than this build");
  query(f, "PRAGMA user_version = 99");
  expect_config_error([&] { SessionStore::open(f, SessionStore::Mode::kExisting); },
                      "schema version 99");
}

TEST(SessionStore, RefusesWhatIsNotASessionDatabase) {
  TempDir d;
  expect_config_error(
      [&] { SessionStore::open(d.file("missing.db"), SessionStore::Mode::kExisting); },
      "no session database");
  EXPECT_FALSE(fs::exists(d.file("missing.db")));
  expect_config_error([&] { SessionStore::open(d.path.string()); }, "folder");
  const std::string junk = d.file("junk.db");
  {
    std::ofstream o(junk);
    for (int i = 0; i < 512; ++i) o << "this is not an SQLite file ";
  }
  expect_config_error([&] { SessionStore::open(junk); }, "not a usable session database");
  const std::string other = d.file("other.db");
  query(other, "CREATE TABLE t(x)");
  expect_config_error([&] { SessionStore::open(other); }, "no schema version");
}

/// The names in `dir` (a reader must add none: no -wal, no -shm).
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.insert(e.path().filename().string());
  return n;
}

// Issue 34: a database of another program that sets user_version 1 was taken for a rehab file:
// `clock --db` then failed at its first INSERT (exit 1), `sessions list` at its first SELECT
// (exit 2). It is refused when opened, by every mode alike.
TEST(SessionStore, RefusesAForeignFileThatClaimsTheSchema) {
  TempDir d;
  const std::string f = d.file("foreign.db");
  query(f, "CREATE TABLE trials(x)");
  query(f, "PRAGMA user_version = 1");
  for (const auto mode :
       {SessionStore::Mode::kCreate, SessionStore::Mode::kExisting, SessionStore::Mode::kReadOnly})
    expect_config_error([&] { SessionStore::open(f, mode); }, "application_id is 0");
  EXPECT_EQ(names_in(d.path), std::set<std::string>{"foreign.db"});
  // rehab's application_id without rehab's tables is not enough either.
  query(f, "PRAGMA application_id = 1380467010");
  expect_config_error([&] { SessionStore::open(f); }, "no table 'subjects'");
  expect_config_error([&] { SessionStore::open(f, SessionStore::Mode::kReadOnly); },
                      "no table 'subjects'");
  // A file of this build passes the same check.
  const std::string ours = d.file("ours.db");
  SessionStore::open(ours);
  EXPECT_EQ(query(ours, "PRAGMA application_id"), "1380467010");
  EXPECT_EQ(SessionStore::open(ours, SessionStore::Mode::kReadOnly)->schema_version(), 1);
}

// Issue 34: the readers opened the file read-write and left -wal and -shm files beside it.
TEST(SessionStore, ReadOnlyViewCreatesNothingAndSeesAWritersCommits) {
  TempDir d;
  const std::string f = d.file("s.db");
  int64_t first = 0;
  {
    auto w = SessionStore::open(f);
    first = w->begin_trial(info("clock"));
  }
  ASSERT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
  {
    // No writer: an immutable view, nothing created, the trial read from the main file.
    auto r = SessionStore::open(f, SessionStore::Mode::kReadOnly);
    EXPECT_EQ(r->trial_json(first)["experiment"], "clock");
    EXPECT_TRUE(r->unchanged_since_open());
    EXPECT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
    expect_config_error([&] { r->trial_json(first + 1); }, "no trial");
    // A writer opens the file and commits: the view knows it may be stale.
    auto w = SessionStore::open(f);
    w->begin_trial(info("backdrive"));
    EXPECT_FALSE(r->unchanged_since_open());
    // With the writer open (its -wal beside the file) a view reads through its -wal and -shm
    // and sees the newest commit, which is not in the main file yet.
    auto live = SessionStore::open(f, SessionStore::Mode::kReadOnly);
    EXPECT_TRUE(live->unchanged_since_open());
    EXPECT_EQ(live->list_json()["sessions"][0]["trials"].size(), 2u);
    EXPECT_THROW(live->begin_trial(info("clock")), rehab::RunFailure);  // read only
  }
  // The writer closed last: its checkpoint removed the -wal and -shm.
  EXPECT_EQ(names_in(d.path), std::set<std::string>{"s.db"});
  expect_config_error([&] { SessionStore::open(d.file("none.db"), SessionStore::Mode::kReadOnly); },
                      "no session database");
  EXPECT_FALSE(fs::exists(d.file("none.db")));
}

// read_only() reads again when a writer changed the file under an immutable view.
TEST(SessionStore, ReadOnlyReadsAgainWhenAWriterChangedTheFile) {
  TempDir d;
  const std::string f = d.file("s.db");
  SessionStore::open(f)->begin_trial(info("clock"));
  int views = 0;
  const auto trials = SessionStore::read_only(f, [&](const SessionStore& s) {
    const size_t n = s.list_json()["sessions"][0]["trials"].size();
    if (++views == 1) SessionStore::open(f)->begin_trial(info("backdrive"));  // meanwhile
    return n;
  });
  EXPECT_EQ(views, 2);
  EXPECT_EQ(trials, 2u);
  // Nothing changes: one view.
  views = 0;
  SessionStore::read_only(f, [&](const SessionStore&) { return ++views; });
  EXPECT_EQ(views, 1);
  // A damaged read is a ConfigError naming the file.
  expect_config_error(
      [&] {
        SessionStore::read_only(f, [](const SessionStore&) -> int {
          throw rehab::RunFailure("session database: step: database disk image is malformed");
        });
      },
      f);
}

TEST(SessionStore, ExportCsv) {
  TempDir d;
  auto s = SessionStore::open(d.file("s.db"));
  const int64_t a = s->begin_trial(info("clock"));
  s->append_samples(a, {"t", "x"}, {{0.0, 1.0}, {0.01, 1.5}});
  rehab::io::TrialEnd end;
  end.metrics = {{"mean_m", 0.25}, {"per_joint", {1.0, 2.0}}, {"long", std::vector<int>(40, 1)}};
  s->finish_trial(a, end);
  const int64_t b = s->begin_trial(info("backdrive"));
  rehab::io::TrialEnd stop;
  stop.status = TrialStatus::kSafetyStop;
  stop.safety_causes = {"limit \"x\", 3 N"};
  s->finish_trial(b, stop);
  s->add_calibration({"cbm-motus", "friction", {{"n", 1}}});

  const auto out = d.path / "export";
  const auto files = s->export_csv(out.string());
  EXPECT_EQ(files.size(), 5u);
  auto read = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string trials = read(out / "trials.csv");
  const std::string header = trials.substr(0, trials.find('\n'));
  for (const char* col : {"id", "experiment", "status", "duration [s]", "metrics.mean_m",
                          "metrics.per_joint[1]", "metrics_json", "parameters_json"})
    EXPECT_NE(header.find(col), std::string::npos) << col << " in " << header;
  EXPECT_EQ(header.find("metrics.long"), std::string::npos) << "long lists stay in metrics_json";
  EXPECT_NE(trials.find(",0.25,"), std::string::npos);
  EXPECT_NE(read(out / "safety_events.csv").find("\"limit \"\"x\"\", 3 N\""), std::string::npos);
  EXPECT_NE(read(out / "calibrations.csv").find("friction"), std::string::npos);
  EXPECT_EQ(read(out / "sessions.csv").substr(0, 3), "id,");
  EXPECT_EQ(read(out / ("samples/trial_" + std::to_string(a) + ".csv")), "t,x\n0,1\n0.01,1.5\n");
  for (const auto& e : fs::recursive_directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".rehab-export"), std::string::npos) << e.path();
}

// Parallel runs (rehab sweep) open a file that does not exist yet at the same moment: exactly one
// creates the schema, none is refused, every trial lands.
TEST(SessionStore, ConcurrentFirstOpensAllSucceed) {
  for (int round = 0; round < 5; ++round) {
    TempDir d;
    const std::string f = d.file("fresh.db");
    std::vector<pid_t> kids;
    for (int k = 0; k < 4; ++k) {
      const pid_t pid = ::fork();
      ASSERT_GE(pid, 0);
      if (pid == 0) {
        try {
          auto s = SessionStore::open(f);
          s->finish_trial(s->begin_trial(info("clock")), {});
          ::_exit(0);
        } catch (const std::exception& e) {
          const std::string m = std::string(e.what()) + "\n";
          if (::write(2, m.data(), m.size()) < 0) ::_exit(4);
          ::_exit(3);
        }
      }
      kids.push_back(pid);
    }
    for (pid_t pid : kids) {
      int status = 0;
      ::waitpid(pid, &status, 0);
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "round " << round;
    }
    auto s = SessionStore::open(f, SessionStore::Mode::kExisting);
    EXPECT_EQ(s->list_json()["sessions"][0]["trials"].size(), 4u);
  }
}

// Done-when of issue 12: a SIGKILL while a trial appends samples. The child appends chunks
// forever; once some are committed it is killed. On reopen the file is intact, the earlier trial
// and every committed chunk read back whole, and the killed trial says "incomplete".
TEST(SessionStore, SigkillWhileAppendingSamples) {
  TempDir d;
  const std::string f = d.file("crash.db");
  int64_t done_id = 0;
  const nlohmann::ordered_json metrics = {{"mean_m", 0.00123}, {"max_m", 0.004}};
  {
    auto s = SessionStore::open(f);
    done_id = s->begin_trial(info("clock"));
    s->append_samples(done_id, {"t", "x"}, {{0.0, 1.0}, {0.01, 2.0}});
    rehab::io::TrialEnd end;
    end.metrics = metrics;
    s->finish_trial(done_id, end);
  }  // closed before fork: an SQLite connection must not cross a fork

  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      auto s = SessionStore::open(f);
      const int64_t id = s->begin_trial(info("clock"));
      std::vector<std::vector<double>> rows(rehab::io::kSampleChunkRows,
                                            std::vector<double>(8, 0.0));
      for (uint64_t k = 0;; ++k) {
        for (size_t r = 0; r < rows.size(); ++r) rows[r][0] = static_cast<double>(k * 2000 + r);
        s->append_samples(id, {"t", "a", "b", "c", "d", "e", "f", "g"}, rows);
      }
    } catch (...) {
      ::_exit(3);
    }
  }
  // Wait (generously) until the child has committed a few chunks, then kill it mid-append.
  bool started = false;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) FAIL() << "the appending child exited early";
    if (fs::exists(f) && std::atoi(query(f, "SELECT count(*) FROM samples WHERE trial_id > " +
                                                std::to_string(done_id))
                                       .c_str()) >= 5) {
      started = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(started) << "the child committed no chunks in 120 s";
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

  auto s = SessionStore::open(f, SessionStore::Mode::kExisting);
  EXPECT_EQ(s->integrity_check(), "ok");
  const auto list = s->list_json();
  ASSERT_EQ(list["sessions"].size(), 1u);
  const auto& trials = list["sessions"][0]["trials"];
  ASSERT_EQ(trials.size(), 2u);
  EXPECT_EQ(trials[0]["status"], "complete");
  EXPECT_EQ(trials[0]["metrics"], metrics);
  EXPECT_EQ(s->samples(done_id).rows(), 2u);
  EXPECT_EQ(trials[1]["status"], "incomplete");
  EXPECT_TRUE(trials[1]["ended_utc"].is_null());
  // Every committed chunk is whole; the values run on without a gap.
  const auto killed = s->samples(trials[1]["id"].get<int64_t>());
  ASSERT_GE(killed.chunks, 5u);
  EXPECT_EQ(killed.rows(), killed.chunks * rehab::io::kSampleChunkRows);
  for (size_t r = 0; r < killed.rows(); ++r)
    ASSERT_EQ(killed.values[r * 8], static_cast<double>(r)) << "row " << r;
  // The file takes new trials after the crash.
  const int64_t next = s->begin_trial(info("clock"));
  s->finish_trial(next, {});
  EXPECT_EQ(s->trial_json(next)["status"], "complete");
}
