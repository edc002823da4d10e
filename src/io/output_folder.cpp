#include "rehab/io/output_folder.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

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

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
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

std::unique_ptr<OutputFolder> OutputFolder::open(const std::string& target, bool keep,
                                                 const std::string& option) {
  if (target.empty()) throw ConfigError(option, "", "the folder name is empty");
  if (target.size() > 4000) throw ConfigError(option, "", "the path is too long");
  std::unique_ptr<OutputFolder> out(new OutputFolder());
  out->option_ = option;
  out->keep_plot_data_ = keep;
  std::error_code ec;
  fs::path t = fs::absolute(target, ec).lexically_normal();
  if (ec) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
  if (!t.has_filename()) t = t.parent_path();  // "dir/" -> "dir"
  out->target_ = t.string();
  const auto st = fs::status(t, ec);
  if (ec && ec.value() != ENOENT) throw ConfigError(option, "", "'" + target + "': " + reason(ec));
  if (fs::exists(st)) {
    if (!fs::is_directory(st))
      throw ConfigError(option, "", "'" + target + "' exists and is not a folder");
    if (::access(t.c_str(), W_OK | X_OK) != 0)
      throw ConfigError(option, "",
                        "'" + target + "' is not writable: " +
                            reason(std::error_code(errno, std::generic_category())));
  }
  // Parent folders: create the missing ones now, remember them to remove them on failure.
  fs::path parent = t.parent_path();
  if (parent.empty()) parent = ".";
  std::vector<fs::path> missing;
  for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    if (ec && ec.value() != ENOENT) break;
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (!fs::create_directory(*it, ec) && ec) {
      for (const auto& made : out->created_parents_) fs::remove(made, ec);
      throw ConfigError(option, "", "cannot create '" + it->string() + "': " + reason(ec));
    }
    out->created_parents_.insert(out->created_parents_.begin(), it->string());
  }
  if (!fs::is_directory(parent, ec))
    throw ConfigError(option, "", "'" + parent.string() + "' is not a folder");
  const std::string pattern = (parent / ("." + t.filename().string() + ".rehab-XXXXXX")).string();
  std::string buf = pattern;
  if (!::mkdtemp(buf.data())) {
    const int err = errno;
    for (const auto& made : out->created_parents_) fs::remove(made, ec);
    throw ConfigError(option, "",
                      "cannot write in '" + parent.string() +
                          "': " + reason(std::error_code(err, std::generic_category())));
  }
  out->staging_ = buf;
  // mkdtemp makes the folder private (0700); results get the usual permissions.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(buf.c_str(), 0777 & ~mask);
  if (find_on_path("gnuplot").empty())
    throw ConfigError(option, "",
                      "the plots under --out need gnuplot, which is not on PATH (Debian package "
                      "gnuplot-nox)");
  return out;
}

OutputFolder::~OutputFolder() {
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

void OutputFolder::commit() {
  std::error_code ec;
  // Files to move, relative to the staging folder; scratch files dropped.
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(staging_, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_directory(ec)) continue;
    const fs::path rel = fs::relative(it->path(), staging_, ec);
    if (!keep_plot_data_ && is_plot_scratch(rel.filename().string())) continue;
    files.push_back(rel);
  }
  if (ec) throw RunFailure("cannot list " + staging_ + ": " + reason(ec));
  if (!keep_plot_data_)
    for (auto it = fs::recursive_directory_iterator(staging_, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (!it->is_directory(ec) && is_plot_scratch(it->path().filename().string()))
        fs::remove(it->path(), ec);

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
  if (!fs::exists(target_, ec)) {
    fs::rename(staging_, target_, ec);
    if (ec) throw RunFailure("cannot move the results to " + target_ + ": " + reason(ec));
    committed_ = true;
    return;
  }
  // Check every destination before moving any file, so a conflict leaves the target untouched.
  for (const auto& rel : files) {
    fs::path dest = fs::path(target_);
    for (auto part = rel.begin(); part != rel.end(); ++part) {
      dest /= *part;
      const bool last = std::next(part) == rel.end();
      const auto st = fs::symlink_status(dest, ec);
      if (!fs::exists(st)) break;
      if (last ? fs::is_directory(st) : !fs::is_directory(st))
        throw ConfigError(option_, "",
                          "cannot write '" + (fs::path(target_) / rel).string() + "': '" +
                              dest.string() + "' is in the way (" +
                              (fs::is_directory(st) ? "a folder" : "a file") + ")");
    }
  }
  for (const auto& rel : files) {
    const fs::path dest = fs::path(target_) / rel;
    fs::create_directories(dest.parent_path(), ec);
    if (!ec) fs::rename(fs::path(staging_) / rel, dest, ec);
    if (ec)
      throw RunFailure("cannot move " + rel.string() + " into " + target_ + ": " + reason(ec));
  }
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace rehab::io
