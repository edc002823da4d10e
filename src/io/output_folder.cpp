#include "rehab/io/output_folder.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "rehab/core/error.hpp"
#include "rehab/core/trial_log.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/process.hpp"

namespace fs = std::filesystem;

namespace rehab::io {
namespace {

std::string reason(const std::error_code& ec) {
  return plain_errno_reason(ec.value());
}

/// Removes the old content that `--overwrite` replaced in `target`, now held at `old`.
void remove_replaced(const std::string& target, const std::string& old) {
  std::error_code ec;
  fs::remove_all(old, ec);
  if (ec)
    throw RunFailure("the results are in " + target +
                     ", but the old content it replaced could not be removed from " + old + ": " +
                     reason(ec));
}

std::string errno_reason(int err) {
  return plain_errno_reason(err);
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// --- who owns a staging folder -------------------------------------------------------------------
// A staging folder's name carries its owner: the first 8 hex digits of the boot id, the process id
// and the process's start time (clock ticks since boot, /proc/PID/stat field 22). Pid and start
// time together name one process of one boot (a reused pid starts at another time); the boot id
// tells a folder of an earlier boot, whose owner is gone whatever its numbers.

constexpr const char* kStagingTag = ".rehab-";
constexpr const char* kStoppingSuffix = "-stopping";  ///< a staging folder being removed at exit
constexpr size_t kMaxStemBytes = 120;                 ///< of the target's name in the staging name

std::string boot_id8() {
  std::ifstream f("/proc/sys/kernel/random/boot_id");
  std::string id, hex;
  if (!(f >> id)) return "";
  for (char ch : id)
    if (std::isxdigit(static_cast<unsigned char>(ch)))
      hex += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return hex.size() >= 8 ? hex.substr(0, 8) : "";
}

struct ProcState {
  enum Kind { kGone, kRunning, kUnknown } kind = kUnknown;
  char state = '?';
  unsigned long long start = 0;
};

ProcState proc_state(long pid) {
  ProcState p;
  const std::string path = "/proc/" + std::to_string(pid) + "/stat";
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ESRCH) p.kind = ProcState::kGone;
    return p;
  }
  char buf[1024];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) {
    if (n < 0 && errno == ESRCH) p.kind = ProcState::kGone;  // it exited while we read
    return p;
  }
  const std::string text(buf, static_cast<size_t>(n));
  // "pid (comm) S ppid ...": comm may hold spaces and parentheses, so fields count from the last
  // ')'.
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return p;
  std::istringstream rest(text.substr(close + 1));
  std::string field;
  std::vector<std::string> fields;
  while (rest >> field) fields.push_back(field);
  // fields[0] is field 3 (state); field 22 (starttime) is fields[19].
  if (fields.size() < 20 || fields[0].size() != 1) return p;
  char* end = nullptr;
  const unsigned long long start = std::strtoull(fields[19].c_str(), &end, 10);
  if (end == fields[19].c_str() || *end != '\0') return p;
  p.kind = ProcState::kRunning;
  p.state = fields[0][0];
  p.start = start;
  return p;
}

/// This process's identity for the staging folder's name, or empty if /proc cannot tell it.
const std::string& own_owner_tag() {
  static const std::string tag = [] {
    const std::string boot = boot_id8();
    const ProcState self = proc_state(static_cast<long>(::getpid()));
    if (boot.empty() || self.kind != ProcState::kRunning) return std::string();
    return boot + "-" + std::to_string(::getpid()) + "-" + std::to_string(self.start);
  }();
  return tag;
}

bool all_digits(const std::string& s) {
  return !s.empty() && s.size() <= 20 &&
         std::all_of(s.begin(), s.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

/// The target's name as it appears in its staging folder's name: at most kMaxStemBytes bytes,
/// never cut inside a UTF-8 sequence (the file name would stay valid whatever the cut).
std::string staging_stem(const std::string& name) {
  if (name.size() <= kMaxStemBytes) return name;
  size_t n = kMaxStemBytes;
  while (n > 0 && (static_cast<unsigned char>(name[n]) & 0xC0) == 0x80) --n;
  return name.substr(0, n);
}

// --- the staging folders of this process, for the exit on a signal ------------------------------

struct StagingEntry {
  const OutputFolder* owner;
  std::string staging;
  std::vector<std::string> parents;
};

struct Registry {
  std::mutex m;  ///< held by open()'s mkdtemp, commit(), the destructor and, to the end, the exit
  std::vector<StagingEntry> entries;
};

/// Never destroyed: the signal watcher may use it while static destructors run.
Registry& registry() {
  static Registry* r = new Registry();
  return *r;
}

void unregister_locked(const OutputFolder* owner) {
  auto& e = registry().entries;
  e.erase(std::remove_if(e.begin(), e.end(),
                         [owner](const StagingEntry& s) { return s.owner == owner; }),
          e.end());
}

/// Removes a staging folder at exit while the run may still write into it: renamed first, so the
/// run's next file under the old name fails instead of landing in a folder being removed; a few
/// rounds catch a subfolder the run created again meanwhile.
void remove_while_running(const std::string& staging) {
  const std::string doomed = staging + kStoppingSuffix;
  std::error_code ec;
  fs::rename(staging, doomed, ec);
  for (int round = 0; round < 200; ++round) {
    fs::remove_all(doomed, ec);
    fs::remove_all(staging, ec);
    if (!fs::exists(fs::symlink_status(doomed, ec)) && !fs::exists(fs::symlink_status(staging, ec)))
      return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

/// Removes the staging folders in `parent` whose owner is dead (best effort: one that cannot be
/// removed, e.g. another user's, stays).
void remove_stale_staging(const fs::path& parent) {
  std::error_code ec;
  for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!is_stale_staging_name(name)) continue;
    std::error_code e2;
    if (!fs::is_directory(it->symlink_status(e2))) continue;  // never follow a link out of here
    fs::remove_all(it->path(), e2);
  }
}

/// A name for messages: control characters shown as escapes, long names shortened.
std::string shown(const std::string& s) {
  std::string r;
  for (unsigned char ch : s.size() <= 200 ? s : s.substr(0, 200)) {
    if (ch == '\n')
      r += "\\n";
    else if (ch == '\t')
      r += "\\t";
    else if (ch == '\r')
      r += "\\r";
    else if (ch < 0x20 || ch == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", ch);
      r += b;
    } else
      r += static_cast<char>(ch);
  }
  return s.size() <= 200 ? r : r + "...";
}

/// Whether `dir` is the working folder or holds it (replacing it would pull the floor away).
bool holds_working_folder(const fs::path& dir) {
  std::error_code ec;
  const fs::path cwd = fs::canonical(fs::current_path(ec), ec);
  if (ec) return false;
  const fs::path d = fs::canonical(dir, ec);
  if (ec) return false;
  auto [a, b] = std::mismatch(d.begin(), d.end(), cwd.begin(), cwd.end());
  return a == d.end();
}

/// --overwrite: refuses a folder whose old content could not be removed after the swap (a
/// subfolder without write permission), so the swap is not made for a result that would leave
/// the old content beside it.
void check_replaceable(const fs::path& dir, const std::string& option,
                       const std::string& shown_target) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    std::error_code e2;
    if (!fs::is_directory(it->symlink_status(e2))) continue;
    if (::access(it->path().c_str(), W_OK | X_OK) != 0)
      throw ConfigError(option, "",
                        "cannot replace '" + shown_target + "': its folder '" +
                            it->path().string() +
                            "' is not writable, so its old content could not be removed");
  }
  if (ec) throw ConfigError(option, "", "cannot replace '" + shown_target + "': " + reason(ec));
}

}  // namespace

SeriesFormat parse_series_format(const std::string& text, const std::string& option) {
  if (text == "csv") return SeriesFormat::kCsv;
  if (text == "mat") return SeriesFormat::kMat;
  throw ConfigError(option, "",
                    "'" + (text.size() <= 40 ? text : text.substr(0, 40) + "...") +
                        "' is not a time-series format; expected csv or mat (MATLAB)");
}

std::string OutputFolder::write_series(const core::TrialLog& log, const std::string& stem) const {
  if (format_ == SeriesFormat::kMat) {
    const std::string p = path(stem + ".mat");
    write_mat(log, p);
    return p;
  }
  const std::string p = path(stem + ".csv");
  write_csv(log, p);
  return p;
}

bool is_plot_scratch(const std::string& f) {
  return ends_with(f, ".gp") || ends_with(f, ".dat") || ends_with(f, ".gp.log");
}

bool is_stale_staging_name(const std::string& name) {
  // .STEM.rehab-BOOT8-PID-START-XXXXXX[-stopping]
  if (name.size() < 2 || name[0] != '.') return false;
  const size_t tag = name.rfind(kStagingTag);
  if (tag == std::string::npos || tag < 2) return false;
  std::string rest = name.substr(tag + std::strlen(kStagingTag));
  if (ends_with(rest, kStoppingSuffix)) rest.resize(rest.size() - std::strlen(kStoppingSuffix));
  std::vector<std::string> parts;
  std::istringstream s(rest);
  for (std::string p; std::getline(s, p, '-');) parts.push_back(p);
  if (parts.size() != 4 || parts[0].size() != 8 || parts[3].size() != 6) return false;
  if (!std::all_of(parts[0].begin(), parts[0].end(),
                   [](char ch) { return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'); }))
    return false;
  if (!all_digits(parts[1]) || !all_digits(parts[2])) return false;
  if (!std::all_of(parts[3].begin(), parts[3].end(),
                   [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) != 0; }))
    return false;
  const std::string& own = own_owner_tag();
  if (own.empty()) return false;                  // no /proc: nobody's liveness can be told
  if (parts[0] != own.substr(0, 8)) return true;  // made during an earlier boot
  const long pid = std::strtol(parts[1].c_str(), nullptr, 10);
  if (pid <= 0) return false;
  if (pid == static_cast<long>(::getpid())) return false;
  const ProcState p = proc_state(pid);
  if (p.kind == ProcState::kGone) return true;
  if (p.kind != ProcState::kRunning) return false;
  if (p.state == 'Z' || p.state == 'X') return true;  // dead, not yet reaped
  return std::to_string(p.start) != parts[2];         // the pid now names another process
}

std::unique_ptr<OutputFolder> OutputFolder::open(const std::string& target, bool keep,
                                                 const std::string& option, bool overwrite) {
  if (target.empty()) throw ConfigError(option, "", "the folder name is empty");
  if (target.size() > 4000) throw ConfigError(option, "", "the path is too long");
  for (unsigned char ch : target)
    if (ch < 0x20 || ch == 0x7f)
      throw ConfigError(option, "",
                        "'" + shown(target) +
                            "' holds a control character (a newline, tab or the like); give a "
                            "folder name without one");
  std::unique_ptr<OutputFolder> out(new OutputFolder());
  out->option_ = option;
  out->keep_plot_data_ = keep;
  out->overwrite_ = overwrite;
  std::error_code ec;
  fs::path t = fs::absolute(target, ec).lexically_normal();
  if (ec) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
  if (!t.has_filename()) t = t.parent_path();  // "dir/" -> "dir"
  if (t.relative_path().empty())
    throw ConfigError(option, "",
                      "'" + target + "' is the file-system root; give a folder under it");
  // A symbolic link: to an existing folder it stands for that folder (which is then the target,
  // staged beside it); a dangling one is refused (the run could not end by moving its folder
  // there).
  const auto link = fs::symlink_status(t, ec);
  if (ec && ec.value() != ENOENT) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
  if (fs::is_symlink(link)) {
    std::error_code e2;
    const auto pointed = fs::status(t, e2);
    if (!fs::exists(pointed)) {
      const bool loop = e2.value() == ELOOP;
      std::error_code e3;
      const fs::path to = fs::read_symlink(t, e3);
      throw ConfigError(option, "",
                        "'" + target + "' is a symbolic link to '" + shown(to.string()) + "', " +
                            (loop ? "a loop of links" : "which does not exist") +
                            "; give a folder or remove the link");
    }
    if (fs::is_directory(pointed)) {
      t = fs::canonical(t, e2);
      if (e2) throw ConfigError(option, "", "'" + target + "': " + reason(e2));
    }
  }
  out->target_ = t.string();
  const auto st = fs::status(t, ec);
  if (ec && ec.value() != ENOENT) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
  if (fs::exists(st)) {
    if (!fs::is_directory(st))
      throw ConfigError(option, "", "'" + target + "' exists and is not a folder");
    if (::access(t.c_str(), W_OK | X_OK) != 0)
      throw ConfigError(option, "", "'" + target + "' is not writable: " + errno_reason(errno));
    if (holds_working_folder(t))
      throw ConfigError(option, "",
                        "'" + target +
                            "' is the working folder or holds it; the results replace the "
                            "folder whole, so give a folder beside or below it");
    struct stat self {
    }, up{};
    if (::stat(t.c_str(), &self) == 0 && ::stat(t.parent_path().c_str(), &up) == 0 &&
        self.st_dev != up.st_dev)
      throw ConfigError(option, "",
                        "'" + target +
                            "' is a mount point: the results are staged beside it and moved in "
                            "with one rename, which cannot cross file systems; give a folder "
                            "inside it");
    // A few of its entries name it in the message (sorted, so the message does not depend on the
    // order the file system lists them in).
    std::vector<std::string> held;
    bool more = false;
    for (auto it = fs::directory_iterator(t, ec); !ec && it != fs::directory_iterator();
         it.increment(ec)) {
      if (held.size() == 64) {
        more = true;
        break;
      }
      held.push_back(it->path().filename().string());
    }
    if (ec) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
    if (!held.empty()) {
      if (!overwrite) {
        std::sort(held.begin(), held.end());
        std::string list;
        for (size_t k = 0; k < held.size() && k < 3; ++k)
          list += (k ? "', '" : "") + shown(held[k]);
        throw ConfigError(option, "",
                          "'" + target + "' is not empty (it holds '" + list + "'" +
                              (more || held.size() > 3 ? " and more" : "") +
                              "); give a new or empty folder, or --overwrite to replace it "
                              "whole");
      }
      check_replaceable(t, option, target);
    }
  }
  if (find_on_path("gnuplot").empty())
    throw ConfigError(option, "",
                      "the plots under --out need gnuplot, which is not on PATH (Debian package "
                      "gnuplot-nox)");
  // Parent folders: create the missing ones now, remember them to remove them on failure.
  fs::path parent = t.parent_path();
  if (parent.empty()) parent = ".";
  std::vector<fs::path> missing;
  for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    if (ec && ec.value() != ENOENT) break;
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  {
    // Parents, staging folder and its registration under the registry's lock: a stop signal
    // either comes before any of them or finds them all registered.
    auto& reg = registry();
    const std::lock_guard<std::mutex> lock(reg.m);
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
      if (!fs::create_directory(*it, ec) && ec) {
        for (const auto& made : out->created_parents_) fs::remove(made, ec);
        throw ConfigError(option, "", "cannot create '" + it->string() + "': " + reason(ec));
      }
      out->created_parents_.insert(out->created_parents_.begin(), it->string());
    }
    if (!fs::is_directory(parent, ec)) {
      for (const auto& made : out->created_parents_) fs::remove(made, ec);
      throw ConfigError(option, "", "'" + parent.string() + "' is not a folder");
    }
    // Without /proc the owner cannot be told: a tag that is not a boot id, so no run removes it.
    const std::string owner = own_owner_tag().empty() ? "noowner-0-0" : own_owner_tag();
    std::string buf =
        (parent / ("." + staging_stem(t.filename().string()) + kStagingTag + owner + "-XXXXXX"))
            .string();
    if (!::mkdtemp(buf.data())) {
      const int err = errno;
      for (const auto& made : out->created_parents_) fs::remove(made, ec);
      throw ConfigError(option, "",
                        "cannot write in '" + parent.string() + "': " + errno_reason(err));
    }
    out->staging_ = buf;
    reg.entries.push_back({out.get(), out->staging_, out->created_parents_});
  }
  // mkdtemp makes the folder private (0700); results get the usual permissions.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(out->staging_.c_str(), 0777 & ~mask);
  remove_stale_staging(parent);
  return out;
}

OutputFolder::~OutputFolder() {
  auto& reg = registry();
  const std::lock_guard<std::mutex> lock(reg.m);
  unregister_locked(this);
  if (committed_) return;
  std::error_code ec;
  if (!staging_.empty()) fs::remove_all(staging_, ec);
  for (const auto& p : created_parents_) fs::remove(p, ec);  // only if empty
}

std::string OutputFolder::path(const std::string& file) const {
  return (fs::path(staging_) / file).string();
}

std::string OutputFolder::subfolder(const std::string& name) const {
  const fs::path p = fs::path(staging_) / name;
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw RunFailure("cannot create " + p.string() + ": " + reason(ec));
  return p.string();
}

std::optional<std::string> OutputFolder::draw_plot(const std::string& file, bool required,
                                                   const std::function<void()>& draw) const {
  if (required) {
    draw();
    return std::nullopt;
  }
  // What the folder holds before, so that whatever the failed plot left (a half-drawn image, its
  // data table) can go: it is not a result.
  const auto files_now = [this] {
    std::vector<std::string> names;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(staging_, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      names.push_back(it->path().string());
    std::sort(names.begin(), names.end());
    return names;
  };
  const auto before = files_now();
  try {
    draw();
    return std::nullopt;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    std::error_code ec;
    for (const auto& f : files_now())
      if (!std::binary_search(before.begin(), before.end(), f)) fs::remove_all(f, ec);
    fs::remove(file, ec);
    return fs::path(file).filename().string() + " not drawn: " + e.what();
  }
}

void OutputFolder::commit() {
  std::error_code ec;
  if (!keep_plot_data_)
    for (auto it = fs::recursive_directory_iterator(staging_, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (!it->is_directory(ec) && is_plot_scratch(it->path().filename().string()))
        fs::remove(it->path(), ec);
  if (ec) throw RunFailure("cannot list " + staging_ + ": " + reason(ec));

  // Folders left empty (scratch only) are not results.
  for (bool removed = true; removed;) {
    removed = false;
    for (auto it = fs::recursive_directory_iterator(staging_, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_directory(ec) && fs::is_empty(it->path(), ec)) {
        fs::remove(it->path(), ec);
        removed = true;
        break;
      }
  }
  ec.clear();

  // The move itself under the registry's lock: a stop signal waits for it, so the target is
  // either the old one or the new one when the process ends.
  auto& reg = registry();
  const std::lock_guard<std::mutex> lock(reg.m);
  const auto st = fs::symlink_status(target_, ec);
  const bool absent = !fs::exists(st);
  if (absent || (fs::is_directory(st) && fs::is_empty(target_, ec))) {
    // rename(2) onto an empty folder replaces it and fails if it has been filled meanwhile.
    if (::rename(staging_.c_str(), target_.c_str()) != 0) {
      const int err = errno;
      if (err == ENOTEMPTY || err == EEXIST)
        throw ConfigError(option_, "",
                          "'" + target_ + "' was filled during the run; nothing was moved");
      throw RunFailure("cannot move the results to " + target_ + ": " + errno_reason(err));
    }
    committed_ = true;
    unregister_locked(this);
    return;
  }
  if (!fs::is_directory(st))
    throw ConfigError(option_, "",
                      "'" + target_ + "' became " + (fs::is_symlink(st) ? "a link" : "a file") +
                          " during the run; nothing was moved");
  if (!overwrite_)
    throw ConfigError(option_, "",
                      "'" + target_ +
                          "' was filled during the run; nothing was moved (--overwrite replaces "
                          "it whole)");
  // --overwrite: one atomic exchange, so the target is at every instant the old folder or the new
  // one; the old content then sits under the staging name, registered, and is removed.
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) == 0) {
    committed_ = true;
    remove_replaced(target_, staging_);
    unregister_locked(this);
    return;
  }
  const int err = errno;
  if (err != EINVAL && err != ENOSYS && err != EOPNOTSUPP)
    throw RunFailure("cannot replace " + target_ + ": " + errno_reason(err));
  // A file system without the exchange: the old folder is moved aside under a name that no later
  // run removes (so a crash between the two renames loses nothing), then the new one moved in.
  const fs::path t(target_);
  std::string aside =
      (t.parent_path() / ("." + staging_stem(t.filename().string()) + kStagingTag + "old-XXXXXX"))
          .string();
  if (!::mkdtemp(aside.data()))
    throw RunFailure("cannot replace " + target_ + ": " + errno_reason(errno));
  if (::rename(target_.c_str(), aside.c_str()) != 0) {
    const int e = errno;
    fs::remove(aside, ec);
    throw RunFailure("cannot replace " + target_ + ": " + errno_reason(e));
  }
  if (::rename(staging_.c_str(), target_.c_str()) != 0) {
    const int e = errno;
    ::rename(aside.c_str(), target_.c_str());  // the old folder back in place
    throw RunFailure("cannot move the results to " + target_ + ": " + errno_reason(e));
  }
  committed_ = true;
  unregister_locked(this);
  remove_replaced(target_, aside);
}

void remove_staging_folders_for_exit() {
  auto& reg = registry();
  reg.m.lock();  // never released: the process ends right after, with nothing opened or moved
  for (const auto& e : reg.entries) {
    remove_while_running(e.staging);
    std::error_code ec;
    for (const auto& p : e.parents) fs::remove(p, ec);  // only if empty
  }
}

}  // namespace rehab::io
