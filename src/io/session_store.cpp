#include "rehab/io/session_store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "rehab/core/error.hpp"

namespace fs = std::filesystem;

namespace rehab::io {
namespace {

// Migration 1: the whole schema of docs/SESSIONS.md. Times are UTC ISO 8601 text, JSON columns
// are checked with json_valid, the seed is decimal text (a 64-bit unsigned seed does not fit
// SQLite's signed INTEGER). Samples are chunks of little-endian float64, row-major.
constexpr const char* kMigration1 = R"sql(
PRAGMA application_id = 1380467010;
CREATE TABLE subjects (
  id INTEGER PRIMARY KEY,
  code TEXT NOT NULL UNIQUE CHECK (length(code) BETWEEN 1 AND 32),
  created_utc TEXT NOT NULL
);
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY,
  subject_id INTEGER NOT NULL REFERENCES subjects(id),
  day_utc TEXT NOT NULL,
  started_utc TEXT NOT NULL,
  UNIQUE (subject_id, day_utc)
);
CREATE TABLE trials (
  id INTEGER PRIMARY KEY,
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  experiment TEXT NOT NULL,
  device TEXT NOT NULL,
  controller TEXT NOT NULL DEFAULT '',
  parameters TEXT NOT NULL CHECK (json_valid(parameters)),
  command_line TEXT NOT NULL DEFAULT '[]' CHECK (json_valid(command_line)),
  seed TEXT NOT NULL,
  software_version TEXT NOT NULL,
  calibration_id INTEGER REFERENCES calibrations(id),
  started_utc TEXT NOT NULL,
  ended_utc TEXT,
  status TEXT NOT NULL DEFAULT 'incomplete'
    CHECK (status IN ('incomplete', 'complete', 'safety-stop')),
  metrics TEXT CHECK (metrics IS NULL OR json_valid(metrics))
);
CREATE INDEX trials_by_session ON trials(session_id);
CREATE TABLE calibrations (
  id INTEGER PRIMARY KEY,
  device TEXT NOT NULL,
  kind TEXT NOT NULL,
  record TEXT NOT NULL CHECK (json_valid(record)),
  created_utc TEXT NOT NULL,
  trial_id INTEGER REFERENCES trials(id) ON DELETE SET NULL
);
CREATE INDEX calibrations_by_device_kind ON calibrations(device, kind, id);
CREATE TABLE safety_events (
  id INTEGER PRIMARY KEY,
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  time_utc TEXT NOT NULL,
  t_s REAL,
  cause TEXT NOT NULL
);
CREATE INDEX safety_events_by_trial ON safety_events(trial_id);
CREATE TABLE sample_columns (
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  col INTEGER NOT NULL,
  name TEXT NOT NULL,
  unit TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (trial_id, col)
);
CREATE TABLE samples (
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  chunk INTEGER NOT NULL,
  n_rows INTEGER NOT NULL CHECK (n_rows > 0),
  data BLOB NOT NULL,
  PRIMARY KEY (trial_id, chunk)
);
)sql";

struct DbClose {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using DbPtr = std::unique_ptr<sqlite3, DbClose>;

[[noreturn]] void sql_fail(sqlite3* db, const std::string& what) {
  throw RunFailure("session database " + std::string(sqlite3_db_filename(db, "main")) + ": " +
                   what + ": " + sqlite3_errmsg(db));
}

/// Runs constant SQL of this file (never text from input).
void exec(sqlite3* db, const std::string& sql) {
  char* msg = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &msg) != SQLITE_OK) {
    const std::string m = msg ? msg : "unknown error";
    sqlite3_free(msg);
    throw RunFailure("session database " + std::string(sqlite3_db_filename(db, "main")) + ": " + m);
  }
}

/// A prepared statement; values are bound, never spliced into the SQL.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) sql_fail(db, "prepare");
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, int64_t v) { return check(sqlite3_bind_int64(s_, i, v)); }
  Stmt& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Stmt& bind(int i, double v) { return check(sqlite3_bind_double(s_, i, v)); }
  Stmt& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Stmt& bind(int i, std::optional<int64_t> v) { return v ? bind(i, *v) : bind_null(i); }
  Stmt& bind(int i, std::optional<double> v) { return v ? bind(i, *v) : bind_null(i); }
  Stmt& bind_null(int i) { return check(sqlite3_bind_null(s_, i)); }
  Stmt& bind_blob(int i, const std::string& bytes) {
    return check(
        sqlite3_bind_blob(s_, i, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT));
  }
  /// True while there is a row.
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sql_fail(db_, "step");
  }
  void run() {
    while (step()) {
    }
  }
  void reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  bool null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
  int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  double real(int c) const { return sqlite3_column_double(s_, c); }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(s_, c)))
             : std::string();
  }
  std::string blob(int c) const {
    const void* p = sqlite3_column_blob(s_, c);
    const int n = sqlite3_column_bytes(s_, c);
    return p ? std::string(static_cast<const char*>(p), static_cast<size_t>(n)) : std::string();
  }
  std::optional<int64_t> opt_i64(int c) const {
    return null(c) ? std::nullopt : std::optional<int64_t>(i64(c));
  }

 private:
  Stmt& check(int rc) {
    if (rc != SQLITE_OK) sql_fail(db_, "bind");
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

/// BEGIN IMMEDIATE ... COMMIT; rolled back if it goes out of scope uncommitted. IMMEDIATE takes
/// the write lock at once, so two processes never both read and then fail to upgrade.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) { exec(db, "BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit() {
    exec(db_, "COMMIT");
    done_ = true;
  }

 private:
  sqlite3* db_;
  bool done_ = false;
};

int user_version(sqlite3* db) {
  Stmt s(db, "PRAGMA user_version");
  return s.step() ? static_cast<int>(s.i64(0)) : 0;
}

std::string dump(const nlohmann::ordered_json& j) {
  // Invalid UTF-8 in a text (a device name from a file) must not make the record fail.
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

nlohmann::ordered_json parse_stored(const std::string& text) {
  auto j = nlohmann::ordered_json::parse(text, nullptr, false);
  return j.is_discarded() ? nlohmann::ordered_json(text) : j;
}

nlohmann::ordered_json seed_json(const std::string& s) {
  if (!s.empty() && s.size() <= 20 && s.find_first_not_of("0123456789") == std::string::npos) {
    errno = 0;
    const unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
    if (errno != ERANGE) return static_cast<uint64_t>(v);
  }
  return s;
}

std::string encode_rows(const double* v, size_t n) {
  std::string out(n * 8, '\0');
  for (size_t i = 0; i < n; ++i) {
    uint64_t b = 0;
    std::memcpy(&b, &v[i], 8);
    for (int k = 0; k < 8; ++k) out[i * 8 + k] = static_cast<char>((b >> (8 * k)) & 0xff);
  }
  return out;
}

void decode_rows(const std::string& bytes, std::vector<double>& out) {
  const size_t n = bytes.size() / 8;
  for (size_t i = 0; i < n; ++i) {
    uint64_t b = 0;
    for (int k = 0; k < 8; ++k)
      b |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[i * 8 + k])) << (8 * k);
    double d;
    std::memcpy(&d, &b, 8);
    out.push_back(d);
  }
}

/// Creates the missing folders of `dir`, each private to the user (0700): the records are
/// pseudonymous, but still about people.
void make_private_dirs(const fs::path& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  make_private_dirs(dir.parent_path());
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST)
    throw ConfigError(
        dir.string(), "",
        "cannot create the folder of the session database: " + plain_errno_reason(errno));
}

// --- CSV ----------------------------------------------------------------------------------------

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos &&
      (s.empty() || (s.front() != ' ' && s.back() != ' ')))
    return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csv_row(const std::vector<std::string>& cells) {
  std::string r;
  for (size_t i = 0; i < cells.size(); ++i) r += (i ? "," : "") + csv_cell(cells[i]);
  return r + "\n";
}

std::string number_text(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "NaN" : (v > 0 ? "Inf" : "-Inf");
  // The shortest %g text that reads back to the same double ("0.01", "2", "1e-07").
  char buf[40];
  for (int p = 15; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string scalar_text(const nlohmann::ordered_json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "";
  if (v.is_number_float()) return number_text(v.get<double>());
  return v.dump();
}

/// Scalar leaves of a metrics object by dotted key; lists of up to 16 scalars as key[i]. Larger
/// or nested lists stay in the metrics_json column only.
void flatten(const nlohmann::ordered_json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
  } else if (j.is_array()) {
    if (j.size() > 16) return;
    for (const auto& e : j)
      if (e.is_structured()) return;
    for (size_t i = 0; i < j.size(); ++i)
      out.emplace_back(prefix + "[" + std::to_string(i) + "]", scalar_text(j[i]));
  } else if (!prefix.empty()) {
    out.emplace_back(prefix, scalar_text(j));
  }
}

/// PRAGMA journal_mode = WAL, retried while another process holds the file: the switch needs
/// an exclusive lock, and SQLite answers SQLITE_BUSY at once instead of calling the busy handler
/// when waiting could deadlock (two processes opening a new file together).
void switch_to_wal(sqlite3* db) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, "PRAGMA journal_mode = WAL", -1, &s, nullptr) != SQLITE_OK)
      sql_fail(db, "prepare");
    const int rc = sqlite3_step(s);
    const bool wal =
        rc == SQLITE_ROW && sqlite3_column_text(s, 0) &&
        std::strcmp(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal") == 0;
    sqlite3_finalize(s);
    if (rc == SQLITE_ROW) {
      if (!wal) throw RunFailure("cannot switch the session database to WAL mode");
      return;
    }
    const bool busy = (rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED;
    if (!busy ||
        std::chrono::steady_clock::now() - t0 > std::chrono::milliseconds(kSessionBusyTimeoutMs))
      sql_fail(db, "journal_mode");
    sqlite3_sleep(5);
  }
}

/// What tells that a file was changed: a writer's commit or checkpoint changes its size or its
/// modification time (nanoseconds), a replaced file its inode.
struct FileIdentity {
  dev_t dev = 0;
  ino_t ino = 0;
  off_t size = 0;
  timespec mtime{};
  bool operator==(const FileIdentity& o) const {
    return dev == o.dev && ino == o.ino && size == o.size && mtime.tv_sec == o.mtime.tv_sec &&
           mtime.tv_nsec == o.mtime.tv_nsec;
  }
};

FileIdentity identity(const struct stat& st) {
  return {st.st_dev, st.st_ino, st.st_size, st.st_mtim};
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

/// A file: URI of `path` (absolute, every byte outside [A-Za-z0-9/._~-] percent-encoded), for
/// the URI parameters SQLite reads only from a URI.
std::string file_uri(const std::string& path, const std::string& query) {
  std::error_code ec;
  const std::string abs = fs::absolute(path, ec).string();
  std::string uri = "file://";
  static const char* hex = "0123456789ABCDEF";
  for (unsigned char c : ec ? path : abs) {
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '/' ||
        c == '.' || c == '_' || c == '~' || c == '-') {
      uri += static_cast<char>(c);
    } else {
      uri += '%';
      uri += hex[c >> 4];
      uri += hex[c & 15];
    }
  }
  return uri + "?" + query;
}

/// rehab's files say so in the header (PRAGMA application_id, set by migration 1): a database
/// of another program that happens to carry user_version 1 is not taken for one.
constexpr int64_t kSessionApplicationId = 1380467010;
/// The tables of migration 1, which every later schema keeps.
const std::vector<std::string>& core_tables() {
  static const std::vector<std::string> t = {"subjects",     "sessions",      "trials",
                                             "calibrations", "safety_events", "sample_columns",
                                             "samples"};
  return t;
}

/// Refuses a file with a schema version that is not rehab's: another application_id, or a
/// table of the schema missing.
void check_ours(const std::string& path, sqlite3* db) {
  Stmt app(db, "PRAGMA application_id");
  const int64_t id = app.step() ? app.i64(0) : 0;
  if (id != kSessionApplicationId)
    throw ConfigError(path, "",
                      "not a rehab session database (it claims a schema version, but its "
                      "application_id is " +
                          std::to_string(id) + ", not rehab's " +
                          std::to_string(kSessionApplicationId) + ")");
  Stmt tables(db, "SELECT name FROM sqlite_schema WHERE type = 'table'");
  std::set<std::string> have;
  while (tables.step()) have.insert(tables.text(0));
  for (const auto& t : core_tables())
    if (!have.count(t))
      throw ConfigError(path, "", "not a rehab session database (it has no table '" + t + "')");
}

/// Refuses a file this build must not touch: a newer schema, another program's tables, or (for
/// the readers) a file without a schema.
void check_version(const std::string& path, SessionStore::Mode mode, int v, bool empty,
                   int latest) {
  if (v > latest)
    throw ConfigError(path, "",
                      "session database schema version " + std::to_string(v) +
                          " is newer than this build of rehab knows (" + std::to_string(latest) +
                          "); use a newer rehab");
  if (v < 0) throw ConfigError(path, "", "not a rehab session database (negative version)");
  if (v == 0 && !empty)
    throw ConfigError(path, "",
                      "not a rehab session database (it holds tables but no schema version)");
  if (v == 0 && mode != SessionStore::Mode::kCreate)
    throw ConfigError(path, "", "not a rehab session database (an empty file)");
  if (v < latest && mode == SessionStore::Mode::kReadOnly)
    throw ConfigError(path, "",
                      "session database schema version " + std::to_string(v) +
                          " is older than this build's (" + std::to_string(latest) +
                          "); a reader does not change the file: any experiment run with this "
                          "--db migrates it");
}

}  // namespace

struct SessionStore::Impl {
  DbPtr db;
  /// An immutable view (Mode::kReadOnly without a -wal): the file as it was when opened.
  bool immutable = false;
  FileIdentity opened;
};

const std::vector<SchemaMigration>& session_migrations() {
  // Migration k takes a file from version k - 1 to k. Append new ones; a released one never
  // changes, or files made by that release would not match.
  static const std::vector<SchemaMigration> m = {{1, kMigration1}};
  return m;
}

std::string to_string(TrialStatus s) {
  switch (s) {
    case TrialStatus::kIncomplete:
      return "incomplete";
    case TrialStatus::kComplete:
      return "complete";
    case TrialStatus::kSafetyStop:
      return "safety-stop";
  }
  return "incomplete";
}

bool valid_subject_code(const std::string& code) {
  if (code.empty() || code.size() > 32) return false;
  for (char c : code)
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '-'))
      return false;
  return true;
}

std::string default_session_db_path() {
  // XDG Base Directory: a relative XDG_DATA_HOME is to be ignored.
  const char* xdg = std::getenv("XDG_DATA_HOME");
  if (xdg && xdg[0] == '/') return std::string(xdg) + "/rehab/sessions.db";
  const char* home = std::getenv("HOME");
  if (home && home[0] == '/') return std::string(home) + "/.local/share/rehab/sessions.db";
  throw ConfigError("--db", "",
                    "no data folder for the session records: neither XDG_DATA_HOME nor HOME is "
                    "an absolute path; give --db PATH or --no-db");
}

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];  // room for any int the format could print
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

std::unique_ptr<SessionStore> SessionStore::open(const std::string& path, Mode mode) {
  return open(path, mode, session_migrations());
}

std::unique_ptr<SessionStore> SessionStore::open(const std::string& path, Mode mode,
                                                 const std::vector<SchemaMigration>& migrations) {
  if (path.empty()) throw ConfigError("--db", "", "empty path of the session database");
  for (size_t k = 0; k < migrations.size(); ++k)
    if (migrations[k].version != static_cast<int>(k) + 1)
      throw std::logic_error("session migrations must be numbered 1, 2, ... in order");
  const int latest = static_cast<int>(migrations.size());

  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode))
      throw ConfigError(path, "", "is a folder, not a session database file");
  } else if (mode != Mode::kCreate) {
    throw ConfigError(path, "",
                      "no session database here (experiments create it; --db names another)");
  } else {
    make_private_dirs(fs::path(path).parent_path());
    // Created private (0600) before SQLite opens it; SQLite would use 0644.
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0 && errno != EEXIST)
      throw ConfigError(path, "",
                        "cannot create the session database: " + plain_errno_reason(errno));
    if (fd >= 0) ::close(fd);
  }
  const bool reader = mode == Mode::kReadOnly;
  if (!reader) {
    // A writer needs the file and its folder (for the -wal and -shm files) writable. Checked
    // here, before the run: SQLite would open a read-only file read-only without a word, and
    // the trial's first INSERT would fail after the run began.
    if (::access(path.c_str(), W_OK) != 0)
      throw ConfigError(path, "",
                        "the session database is read-only (" + plain_errno_reason(errno) +
                            "): give a writable --db, or --no-db to record nothing");
    std::string dir = fs::path(path).parent_path().string();
    if (dir.empty()) dir = ".";
    if (::access(dir.c_str(), W_OK) != 0)
      throw ConfigError(path, "",
                        "the folder of the session database is read-only (" +
                            plain_errno_reason(errno) +
                            "; SQLite writes its -wal and -shm files beside the database): give "
                            "a --db in a writable folder, or --no-db to record nothing");
  }

  // A reader without a -wal beside the file: nothing is uncommitted to the main file, and an
  // immutable view creates nothing (see Mode::kReadOnly). Its identity is taken first, so that
  // a writer who opens the file afterwards shows up in unchanged_since_open().
  const bool immutable = reader && !exists(path + "-wal");
  FileIdentity opened;
  if (immutable) {
    if (::stat(path.c_str(), &st) != 0)
      throw ConfigError(path, "", "cannot open the session database: " + plain_errno_reason(errno));
    opened = identity(st);
  }
  sqlite3* raw = nullptr;
  const int rc =
      immutable ? sqlite3_open_v2(file_uri(path, "immutable=1").c_str(), &raw,
                                  SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr)
                : sqlite3_open_v2(path.c_str(), &raw,
                                  reader ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE, nullptr);
  DbPtr db(raw);
  if (rc != SQLITE_OK)
    throw ConfigError(path, "",
                      std::string("cannot open the session database: ") +
                          (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc)));
  if (!reader && sqlite3_db_readonly(db.get(), "main") == 1)
    throw ConfigError(path, "",
                      "the session database opened read-only: give a writable --db, or --no-db "
                      "to record nothing");
  sqlite3_busy_timeout(db.get(), kSessionBusyTimeoutMs);
  try {
    // What the file is, read in one snapshot before anything is changed: a file that is not
    // SQLite fails here, at the first read of its header, and another program's database is
    // refused before it is switched to WAL. (Two reads outside one transaction could see another
    // process's migration commit between them.)
    int v = 0;
    bool empty = false;
    {
      exec(db.get(), "BEGIN");
      v = user_version(db.get());
      Stmt objects(db.get(), "SELECT count(*) FROM sqlite_schema");
      empty = objects.step() && objects.i64(0) == 0;
      if (v > 0 && v <= latest) check_ours(path, db.get());
      exec(db.get(), "COMMIT");
    }
    check_version(path, mode, v, empty, latest);
    if (!reader) {
      switch_to_wal(db.get());
      // NORMAL in WAL mode: a crash of the process never loses a commit; a power cut may lose
      // the last ones, never the file's integrity.
      exec(db.get(), "PRAGMA synchronous = NORMAL");
    }
    exec(db.get(), "PRAGMA foreign_keys = ON");
    // No temporary files in TMPDIR: the queries are small.
    exec(db.get(), "PRAGMA temp_store = MEMORY");
    if (v < latest && !reader) {
      Transaction tx(db.get());
      // Under the write lock, again: another process may have migrated the file meanwhile.
      v = user_version(db.get());
      Stmt objects(db.get(), "SELECT count(*) FROM sqlite_schema");
      empty = objects.step() && objects.i64(0) == 0;
      check_version(path, mode, v, empty, latest);
      if (v > 0) check_ours(path, db.get());
      for (const auto& m : migrations)
        if (m.version > v) exec(db.get(), m.sql);
      // The number is this build's own constant, not input.
      exec(db.get(), "PRAGMA user_version = " + std::to_string(latest));
      tx.commit();
    }
  } catch (const RunFailure& e) {
    throw ConfigError(path, "", std::string("not a usable session database: ") + e.what());
  }
  std::unique_ptr<SessionStore> s(new SessionStore());
  s->path_ = path;
  s->impl_ = std::make_unique<Impl>();
  s->impl_->db = std::move(db);
  s->impl_->immutable = immutable;
  s->impl_->opened = opened;
  return s;
}

bool SessionStore::unchanged_since_open() const {
  if (!impl_->immutable) return true;
  struct stat st {};
  return !exists(path_ + "-wal") && ::stat(path_.c_str(), &st) == 0 &&
         identity(st) == impl_->opened;
}

SessionStore::~SessionStore() = default;

int SessionStore::schema_version() const {
  return user_version(impl_->db.get());
}

std::string SessionStore::integrity_check() const {
  Stmt s(impl_->db.get(), "PRAGMA integrity_check");
  std::string r;
  while (s.step()) r += (r.empty() ? "" : "\n") + s.text(0);
  return r;
}

int64_t SessionStore::begin_trial(const TrialInfo& t) {
  if (!valid_subject_code(t.subject))
    throw ConfigError("--subject", "",
                      "a subject code is 1-32 characters of A-Z a-z 0-9 _ - (a pseudonym, never "
                      "a name)");
  sqlite3* db = impl_->db.get();
  const std::string now = utc_now();
  Transaction tx(db);
  Stmt(db, "INSERT INTO subjects(code, created_utc) VALUES(?1, ?2) ON CONFLICT(code) DO NOTHING")
      .bind(1, t.subject)
      .bind(2, now)
      .run();
  Stmt sub(db, "SELECT id FROM subjects WHERE code = ?1");
  sub.bind(1, t.subject);
  if (!sub.step()) sql_fail(db, "subject not found after insert");
  const int64_t subject_id = sub.i64(0);
  // One session per subject and UTC day: the trials of one sitting stay together, and parallel
  // runs (rehab sweep) of the same day share it.
  const std::string day = now.substr(0, 10);
  Stmt(db,
       "INSERT INTO sessions(subject_id, day_utc, started_utc) VALUES(?1, ?2, ?3) "
       "ON CONFLICT(subject_id, day_utc) DO NOTHING")
      .bind(1, subject_id)
      .bind(2, day)
      .bind(3, now)
      .run();
  Stmt ses(db, "SELECT id FROM sessions WHERE subject_id = ?1 AND day_utc = ?2");
  ses.bind(1, subject_id).bind(2, day);
  if (!ses.step()) sql_fail(db, "session not found after insert");
  const int64_t session_id = ses.i64(0);
  Stmt(db,
       "INSERT INTO trials(session_id, experiment, device, controller, parameters, command_line, "
       "seed, software_version, calibration_id, started_utc, status) "
       "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, 'incomplete')")
      .bind(1, session_id)
      .bind(2, t.experiment)
      .bind(3, t.device)
      .bind(4, t.controller)
      .bind(5, dump(t.parameters.is_null() ? nlohmann::ordered_json::object() : t.parameters))
      .bind(6, dump(t.command_line.is_null() ? nlohmann::ordered_json::array() : t.command_line))
      .bind(7, std::to_string(t.seed))
      .bind(8, t.software_version)
      .bind(9, t.calibration_id)
      .bind(10, now)
      .run();
  const int64_t id = sqlite3_last_insert_rowid(db);
  tx.commit();
  return id;
}

void SessionStore::finish_trial(int64_t trial_id, const TrialEnd& end) {
  sqlite3* db = impl_->db.get();
  const std::string now = utc_now();
  Transaction tx(db);
  Stmt u(db, "UPDATE trials SET status = ?2, metrics = ?3, ended_utc = ?4 WHERE id = ?1");
  u.bind(1, trial_id).bind(2, to_string(end.status)).bind(4, now);
  if (end.metrics.is_null())
    u.bind_null(3);
  else
    u.bind(3, dump(end.metrics));
  u.run();
  if (sqlite3_changes(db) != 1)
    throw ConfigError("", "trial", "no trial " + std::to_string(trial_id) + " in " + path_);
  Stmt ev(db, "INSERT INTO safety_events(trial_id, time_utc, t_s, cause) VALUES(?1, ?2, NULL, ?3)");
  for (const auto& cause : end.safety_causes) {
    ev.reset();
    ev.bind(1, trial_id).bind(2, now).bind(3, cause).run();
  }
  Stmt cal(db,
           "INSERT INTO calibrations(device, kind, record, created_utc, trial_id) "
           "VALUES(?1, ?2, ?3, ?4, ?5)");
  for (const auto& c : end.calibrations) {
    cal.reset();
    cal.bind(1, c.device).bind(2, c.kind).bind(3, dump(c.record)).bind(4, now).bind(5, trial_id);
    cal.run();
  }
  tx.commit();
}

void SessionStore::delete_trial(int64_t trial_id) {
  sqlite3* db = impl_->db.get();
  Transaction tx(db);
  Stmt ses(db, "SELECT session_id FROM trials WHERE id = ?1");
  ses.bind(1, trial_id);
  const std::optional<int64_t> session = ses.step() ? ses.opt_i64(0) : std::nullopt;
  // Its samples, columns and events go by ON DELETE CASCADE; a calibration keeps its record.
  Stmt(db, "DELETE FROM trials WHERE id = ?1").bind(1, trial_id).run();
  // A session that only held this trial goes too: a refused run leaves no trace.
  if (session)
    Stmt(db,
         "DELETE FROM sessions WHERE id = ?1 AND NOT EXISTS "
         "(SELECT 1 FROM trials WHERE session_id = ?1)")
        .bind(1, *session)
        .run();
  tx.commit();
}

int64_t SessionStore::add_safety_event(int64_t trial_id, const std::string& cause,
                                       std::optional<double> t_s) {
  sqlite3* db = impl_->db.get();
  Transaction tx(db);
  Stmt(db, "INSERT INTO safety_events(trial_id, time_utc, t_s, cause) VALUES(?1, ?2, ?3, ?4)")
      .bind(1, trial_id)
      .bind(2, utc_now())
      .bind(3, t_s)
      .bind(4, cause)
      .run();
  const int64_t id = sqlite3_last_insert_rowid(db);
  tx.commit();
  return id;
}

int64_t SessionStore::add_calibration(const CalibrationToStore& c,
                                      std::optional<int64_t> trial_id) {
  sqlite3* db = impl_->db.get();
  Transaction tx(db);
  Stmt(db,
       "INSERT INTO calibrations(device, kind, record, created_utc, trial_id) "
       "VALUES(?1, ?2, ?3, ?4, ?5)")
      .bind(1, c.device)
      .bind(2, c.kind)
      .bind(3, dump(c.record))
      .bind(4, utc_now())
      .bind(5, trial_id)
      .run();
  const int64_t id = sqlite3_last_insert_rowid(db);
  tx.commit();
  return id;
}

namespace {

/// One chunk in one transaction; the first chunk of a trial also stores its columns.
void append_chunk(sqlite3* db, int64_t trial_id, const std::vector<std::string>& names,
                  const std::vector<std::string>& units, const double* values, size_t rows) {
  Transaction tx(db);
  Stmt cols(db, "SELECT name, unit FROM sample_columns WHERE trial_id = ?1 ORDER BY col");
  cols.bind(1, trial_id);
  std::vector<std::string> stored;
  while (cols.step()) stored.push_back(cols.text(0));
  if (stored.empty()) {
    Stmt ins(db, "INSERT INTO sample_columns(trial_id, col, name, unit) VALUES(?1, ?2, ?3, ?4)");
    for (size_t c = 0; c < names.size(); ++c) {
      ins.reset();
      ins.bind(1, trial_id).bind(2, static_cast<int64_t>(c)).bind(3, names[c]).bind(4, units[c]);
      ins.run();
    }
  } else if (stored != names) {
    throw ConfigError("", "samples",
                      "the columns differ from those stored for trial " + std::to_string(trial_id));
  }
  Stmt next(db, "SELECT COALESCE(MAX(chunk) + 1, 0) FROM samples WHERE trial_id = ?1");
  next.bind(1, trial_id);
  const int64_t chunk = next.step() ? next.i64(0) : 0;
  Stmt(db, "INSERT INTO samples(trial_id, chunk, n_rows, data) VALUES(?1, ?2, ?3, ?4)")
      .bind(1, trial_id)
      .bind(2, chunk)
      .bind(3, static_cast<int64_t>(rows))
      .bind_blob(4, encode_rows(values, rows * names.size()))
      .run();
  tx.commit();
}

}  // namespace

void SessionStore::append_samples(int64_t trial_id, const std::vector<std::string>& columns,
                                  const std::vector<std::vector<double>>& rows) {
  if (columns.empty()) throw ConfigError("", "samples", "no columns");
  for (size_t r = 0; r < rows.size(); ++r)
    if (rows[r].size() != columns.size())
      throw ConfigError("", "samples",
                        "row " + std::to_string(r) + " has " + std::to_string(rows[r].size()) +
                            " values for " + std::to_string(columns.size()) + " columns");
  const std::vector<std::string> units(columns.size());
  std::vector<double> buf;
  for (size_t r0 = 0; r0 < rows.size(); r0 += kSampleChunkRows) {
    const size_t n = std::min(kSampleChunkRows, rows.size() - r0);
    buf.clear();
    for (size_t r = r0; r < r0 + n; ++r) buf.insert(buf.end(), rows[r].begin(), rows[r].end());
    append_chunk(impl_->db.get(), trial_id, columns, units, buf.data(), n);
  }
}

void SessionStore::append_samples(int64_t trial_id, const core::TrialLog& log) {
  const int m = log.cols();
  if (m == 0 || log.rows() == 0) return;
  std::vector<std::string> names(m), units(m);
  for (int c = 0; c < m; ++c) {
    names[c] = log.name(c);
    units[c] = log.unit(c);
  }
  std::vector<double> buf;
  for (size_t r0 = 0; r0 < log.rows(); r0 += kSampleChunkRows) {
    const size_t n = std::min(kSampleChunkRows, log.rows() - r0);
    buf.clear();
    for (size_t r = r0; r < r0 + n; ++r)
      for (int c = 0; c < m; ++c) buf.push_back(log.at(r, c));
    append_chunk(impl_->db.get(), trial_id, names, units, buf.data(), n);
  }
}

namespace {

constexpr const char* kTrialColumns =
    "t.id, t.session_id, sub.code, t.experiment, t.device, t.controller, t.seed, "
    "t.software_version, t.status, t.started_utc, t.ended_utc, t.metrics, t.parameters, "
    "t.command_line, t.calibration_id";
// The trials joined to their session and subject (after SELECT kTrialColumns).
constexpr const char* kTrialJoins =
    " FROM trials t JOIN sessions s ON s.id = t.session_id "
    "JOIN subjects sub ON sub.id = s.subject_id ";
// A session's columns (s.id, sub.code, s.day_utc, s.started_utc) with an empty trial list.
constexpr const char* kSessionSelect =
    "SELECT s.id, sub.code, s.day_utc, s.started_utc FROM sessions s "
    "JOIN subjects sub ON sub.id = s.subject_id ";

nlohmann::ordered_json session_summary(const Stmt& s) {
  nlohmann::ordered_json j;
  j["id"] = s.i64(0);
  j["subject"] = s.text(1);
  j["day_utc"] = s.text(2);
  j["started_utc"] = s.text(3);
  j["trials"] = nlohmann::ordered_json::array();
  return j;
}

nlohmann::ordered_json trial_summary(const Stmt& s) {
  nlohmann::ordered_json j;
  j["id"] = s.i64(0);
  j["session_id"] = s.i64(1);
  j["subject"] = s.text(2);
  j["experiment"] = s.text(3);
  j["device"] = s.text(4);
  j["controller"] = s.text(5);
  j["seed"] = seed_json(s.text(6));
  j["software_version"] = s.text(7);
  j["status"] = s.text(8);
  j["started_utc"] = s.text(9);
  j["ended_utc"] = s.null(10) ? nlohmann::ordered_json() : nlohmann::ordered_json(s.text(10));
  j["metrics"] = s.null(11) ? nlohmann::ordered_json() : parse_stored(s.text(11));
  return j;
}

}  // namespace

nlohmann::ordered_json SessionStore::list_json() const {
  sqlite3* db = impl_->db.get();
  nlohmann::ordered_json sessions = nlohmann::ordered_json::array();
  Stmt s(db, (std::string(kSessionSelect) + "ORDER BY s.id").c_str());
  const std::string tsql = std::string("SELECT ") + kTrialColumns + kTrialJoins +
                           "WHERE t.session_id = ?1 ORDER BY t.id";
  Stmt t(db, tsql.c_str());
  while (s.step()) {
    auto js = session_summary(s);
    t.reset();
    t.bind(1, s.i64(0));
    while (t.step()) js["trials"].push_back(trial_summary(t));
    sessions.push_back(std::move(js));
  }
  return {{"sessions", sessions}};
}

nlohmann::ordered_json SessionStore::trial_json(int64_t trial_id) const {
  sqlite3* db = impl_->db.get();
  const std::string sql = std::string("SELECT ") + kTrialColumns + kTrialJoins + "WHERE t.id = ?1";
  Stmt s(db, sql.c_str());
  s.bind(1, trial_id);
  if (!s.step()) throw ConfigError(path_, "", "no trial with id " + std::to_string(trial_id));
  auto j = trial_summary(s);
  j["parameters"] = parse_stored(s.text(12));
  j["command_line"] = parse_stored(s.text(13));
  j["calibration_id"] = s.null(14) ? nlohmann::ordered_json() : nlohmann::ordered_json(s.i64(14));
  auto events = nlohmann::ordered_json::array();
  Stmt e(db, "SELECT id, time_utc, t_s, cause FROM safety_events WHERE trial_id = ?1 ORDER BY id");
  e.bind(1, trial_id);
  while (e.step())
    events.push_back(
        {{"id", e.i64(0)},
         {"time_utc", e.text(1)},
         {"t_s", e.null(2) ? nlohmann::ordered_json() : nlohmann::ordered_json(e.real(2))},
         {"cause", e.text(3)}});
  j["safety_events"] = events;
  auto cals = nlohmann::ordered_json::array();
  Stmt c(db, "SELECT id, kind FROM calibrations WHERE trial_id = ?1 ORDER BY id");
  c.bind(1, trial_id);
  while (c.step()) cals.push_back({{"id", c.i64(0)}, {"kind", c.text(1)}});
  j["calibrations_stored"] = cals;
  auto columns = nlohmann::ordered_json::array();
  Stmt sc(db, "SELECT name, unit FROM sample_columns WHERE trial_id = ?1 ORDER BY col");
  sc.bind(1, trial_id);
  while (sc.step()) columns.push_back({{"name", sc.text(0)}, {"unit", sc.text(1)}});
  Stmt sn(db, "SELECT count(*), COALESCE(SUM(n_rows), 0) FROM samples WHERE trial_id = ?1");
  sn.bind(1, trial_id);
  sn.step();
  j["samples"] = {{"columns", columns}, {"chunks", sn.i64(0)}, {"rows", sn.i64(1)}};
  return j;
}

nlohmann::ordered_json SessionStore::session_json(int64_t session_id) const {
  sqlite3* db = impl_->db.get();
  Stmt s(db, (std::string(kSessionSelect) + "WHERE s.id = ?1").c_str());
  s.bind(1, session_id);
  if (!s.step()) throw ConfigError(path_, "", "no session with id " + std::to_string(session_id));
  auto j = session_summary(s);
  Stmt t(db, "SELECT id FROM trials WHERE session_id = ?1 ORDER BY id");
  t.bind(1, session_id);
  std::vector<int64_t> ids;
  while (t.step()) ids.push_back(t.i64(0));
  for (int64_t id : ids) j["trials"].push_back(trial_json(id));
  return j;
}

std::optional<StoredCalibration> SessionStore::latest_calibration(
    const std::string& device, const std::vector<std::string>& kinds) const {
  Stmt s(impl_->db.get(),
         "SELECT id, device, kind, created_utc, trial_id, record FROM calibrations "
         "WHERE device = ?1 AND kind = ?2 ORDER BY id DESC LIMIT 1");
  std::optional<StoredCalibration> best;
  // One bound query per kind: a list is never spliced into the SQL.
  for (const auto& kind : kinds) {
    s.reset();
    s.bind(1, device).bind(2, kind);
    if (s.step() && (!best || s.i64(0) > best->id))
      best = StoredCalibration{s.i64(0), s.text(1), s.text(2), s.text(3), s.opt_i64(4), s.text(5)};
  }
  return best;
}

std::vector<StoredCalibration> SessionStore::calibrations() const {
  Stmt s(impl_->db.get(),
         "SELECT id, device, kind, created_utc, trial_id, record FROM calibrations ORDER BY id");
  std::vector<StoredCalibration> out;
  while (s.step())
    out.push_back({s.i64(0), s.text(1), s.text(2), s.text(3), s.opt_i64(4), s.text(5)});
  return out;
}

SampleTable SessionStore::samples(int64_t trial_id) const {
  sqlite3* db = impl_->db.get();
  SampleTable t;
  Stmt c(db, "SELECT name, unit FROM sample_columns WHERE trial_id = ?1 ORDER BY col");
  c.bind(1, trial_id);
  while (c.step()) {
    t.names.push_back(c.text(0));
    t.units.push_back(c.text(1));
  }
  Stmt s(db, "SELECT chunk, n_rows, data FROM samples WHERE trial_id = ?1 ORDER BY chunk");
  s.bind(1, trial_id);
  while (s.step()) {
    const std::string bytes = s.blob(2);
    if (t.names.empty() || bytes.size() != static_cast<size_t>(s.i64(1)) * t.names.size() * 8)
      throw RunFailure("session database " + path_ + ": chunk " + std::to_string(s.i64(0)) +
                       " of trial " + std::to_string(trial_id) + " does not match its columns");
    decode_rows(bytes, t.values);
    ++t.chunks;
  }
  return t;
}

std::vector<std::pair<std::string, std::string>> SessionStore::export_tables() const {
  try {
    return read_tables();
  } catch (const RunFailure& e) {
    // A file that opened but cannot be read is damaged: a problem of the input, not of the run.
    throw ConfigError(path_, "", e.what());
  }
}

std::vector<std::pair<std::string, std::string>> SessionStore::read_tables() const {
  sqlite3* db = impl_->db.get();
  std::vector<std::pair<std::string, std::string>> files;

  {
    std::string csv = csv_row({"id", "subject", "day_utc", "started_utc", "trials"});
    Stmt s(db,
           "SELECT s.id, sub.code, s.day_utc, s.started_utc, "
           "(SELECT count(*) FROM trials t WHERE t.session_id = s.id) FROM sessions s "
           "JOIN subjects sub ON sub.id = s.subject_id ORDER BY s.id");
    while (s.step())
      csv += csv_row(
          {std::to_string(s.i64(0)), s.text(1), s.text(2), s.text(3), std::to_string(s.i64(4))});
    files.emplace_back("sessions.csv", csv);
  }

  std::vector<int64_t> with_samples;
  {
    struct Row {
      std::vector<std::string> fixed;
      std::vector<std::pair<std::string, std::string>> metrics;
      std::string metrics_json, parameters_json;
    };
    std::vector<Row> rows;
    std::vector<std::string> metric_keys;
    std::set<std::string> seen;
    const std::string sql = std::string("SELECT ") + kTrialColumns +
                            ", (julianday(t.ended_utc) - julianday(t.started_utc)) * 86400.0, "
                            "(SELECT count(*) FROM samples x WHERE x.trial_id = t.id) "
                            "FROM trials t JOIN sessions s ON s.id = t.session_id "
                            "JOIN subjects sub ON sub.id = s.subject_id ORDER BY t.id";
    Stmt s(db, sql.c_str());
    while (s.step()) {
      Row r;
      r.fixed = {std::to_string(s.i64(0)),
                 std::to_string(s.i64(1)),
                 s.text(2),
                 s.text(3),
                 s.text(4),
                 s.text(5),
                 s.text(6),
                 s.text(7),
                 s.text(8),
                 s.text(9),
                 s.text(10),
                 s.null(15) ? "" : number_text(s.real(15)),
                 s.null(14) ? "" : std::to_string(s.i64(14))};
      r.metrics_json = s.text(11);
      r.parameters_json = s.text(12);
      if (!s.null(11)) flatten(parse_stored(s.text(11)), "", r.metrics);
      for (const auto& kv : r.metrics)
        if (seen.insert(kv.first).second) metric_keys.push_back(kv.first);
      if (s.i64(16) > 0) with_samples.push_back(s.i64(0));
      rows.push_back(std::move(r));
    }
    std::vector<std::string> header = {
        "id",         "session_id",   "subject",          "experiment", "device",
        "controller", "seed",         "software_version", "status",     "started_utc",
        "ended_utc",  "duration [s]", "calibration_id"};
    for (const auto& k : metric_keys) header.push_back("metrics." + k);
    header.push_back("metrics_json");
    header.push_back("parameters_json");
    std::string csv = csv_row(header);
    for (const auto& r : rows) {
      std::vector<std::string> cells = r.fixed;
      std::map<std::string, std::string> m(r.metrics.begin(), r.metrics.end());
      for (const auto& k : metric_keys) {
        const auto it = m.find(k);
        cells.push_back(it == m.end() ? "" : it->second);
      }
      cells.push_back(r.metrics_json);
      cells.push_back(r.parameters_json);
      csv += csv_row(cells);
    }
    files.emplace_back("trials.csv", csv);
  }

  {
    std::string csv = csv_row({"id", "trial_id", "time_utc", "t [s]", "cause"});
    Stmt s(db, "SELECT id, trial_id, time_utc, t_s, cause FROM safety_events ORDER BY id");
    while (s.step())
      csv += csv_row({std::to_string(s.i64(0)), std::to_string(s.i64(1)), s.text(2),
                      s.null(3) ? "" : number_text(s.real(3)), s.text(4)});
    files.emplace_back("safety_events.csv", csv);
  }

  {
    std::string csv = csv_row({"id", "device", "kind", "created_utc", "trial_id", "record_json"});
    for (const auto& c : calibrations())
      csv += csv_row({std::to_string(c.id), c.device, c.kind, c.created_utc,
                      c.trial_id ? std::to_string(*c.trial_id) : "", c.record});
    files.emplace_back("calibrations.csv", csv);
  }

  for (int64_t id : with_samples) {
    const SampleTable t = samples(id);
    std::vector<std::string> header;
    for (size_t c = 0; c < t.names.size(); ++c)
      header.push_back(t.units[c].empty() ? t.names[c] : t.names[c] + " [" + t.units[c] + "]");
    std::string csv = csv_row(header);
    const size_t m = t.names.size();
    for (size_t r = 0; r < t.rows(); ++r) {
      for (size_t c = 0; c < m; ++c) {
        if (c) csv += ',';
        csv += number_text(t.values[r * m + c]);
      }
      csv += '\n';
    }
    files.emplace_back("samples/trial_" + std::to_string(id) + ".csv", csv);
  }
  return files;
}

std::vector<std::string> SessionStore::export_csv(const std::string& dir) const {
  // Everything is read and formatted first: a failing query writes nothing.
  return write_export(export_tables(), dir);
}

std::vector<std::string> SessionStore::write_export(
    const std::vector<std::pair<std::string, std::string>>& files, const std::string& dir) {
  bool with_samples = false;
  for (const auto& f : files) with_samples = with_samples || f.first.rfind("samples/", 0) == 0;

  // Write every file under a temporary name, then rename them all: an error before the renames
  // leaves no new file at all, and no file is ever seen half-written.
  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root / (with_samples ? "samples" : ""), ec);
  if (ec || !fs::is_directory(root))
    throw ConfigError(dir, "", "cannot create the export folder: " + ec.message());
  std::vector<std::pair<std::string, std::string>> staged;  // temporary, final
  auto cleanup = [&] {
    for (const auto& s : staged) ::unlink(s.first.c_str());
  };
  for (const auto& [name, content] : files) {
    const std::string final_path = (root / name).string();
    std::string tmp = (root / name).parent_path().string() + "/.rehab-export-XXXXXX";
    const int fd = ::mkstemp(tmp.data());
    if (fd < 0) {
      const int e = errno;
      cleanup();
      throw ConfigError(dir, "", "cannot write the export: " + plain_errno_reason(e));
    }
    staged.emplace_back(tmp, final_path);
    size_t done = 0;
    while (done < content.size()) {
      const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int e = errno;
        ::close(fd);
        cleanup();
        throw RunFailure("cannot write " + final_path + ": " + plain_errno_reason(e));
      }
      done += static_cast<size_t>(n);
    }
    ::fchmod(fd, 0644);
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
      const int e = errno;
      cleanup();
      throw RunFailure("cannot write " + final_path + ": " + plain_errno_reason(e));
    }
  }
  std::vector<std::string> written;
  for (const auto& [tmp, final_path] : staged) {
    if (::rename(tmp.c_str(), final_path.c_str()) != 0) {
      const int e = errno;
      cleanup();
      throw RunFailure("cannot rename into " + final_path + ": " + plain_errno_reason(e));
    }
    written.push_back(fs::relative(final_path, root).string());
  }
  return written;
}

}  // namespace rehab::io
