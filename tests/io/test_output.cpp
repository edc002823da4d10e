// The one place that starts processes (argument vector, no shell) and the staged output folder
// (all or nothing: refused targets, --overwrite, the staging folders of dead owners).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/output_folder.hpp"
#include "rehab/io/process.hpp"

namespace fs = std::filesystem;
using rehab::io::OutputFolder;

namespace {

fs::path fresh_dir(const std::string& tag) {
  const fs::path d =
      fs::temp_directory_path() / ("rehab_out_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

size_t entries(const fs::path& d) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d)) ++n;
  return n;
}

}  // namespace

TEST(Process, ArgumentsReachTheChildLiterally) {
  const std::string tricky = "a'b\"c $(touch pwned) `x`; d";
  const auto r = rehab::io::run_process({"printf", "%s|", tricky, "two words"});
  ASSERT_TRUE(r.started) << r.error;
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, tricky + "|two words|");
  EXPECT_FALSE(fs::exists("pwned"));
}

TEST(Process, ExitCodeStdinAndTimeout) {
  rehab::io::ProcessOptions opt;
  opt.stdin_data = "hello";
  const auto cat = rehab::io::run_process({"cat"}, opt);
  EXPECT_EQ(cat.out, "hello");
  EXPECT_EQ(rehab::io::run_process({"false"}).exit_code, 1);
  rehab::io::ProcessOptions t;
  t.timeout_s = 0.2;
  const auto sleep = rehab::io::run_process({"sleep", "30"}, t);
  EXPECT_TRUE(sleep.timed_out);
  EXPECT_NE(sleep.signal, 0);
  const auto none = rehab::io::run_process({"no-such-program-rehab"});
  EXPECT_FALSE(none.started);
  EXPECT_NE(none.error.find("not found"), std::string::npos);
}

TEST(Gnuplot, StringLiteralDoublesQuotes) {
  EXPECT_EQ(rehab::io::gp("a'b"), "'a''b'");
  EXPECT_EQ(rehab::io::gp("x\ny"), "'x y'");
}

TEST(OutputFolder, NewTargetAppearsWholeAtCommitAndNotBefore) {
  const fs::path base = fresh_dir("new");
  const fs::path target = base / "sub dir" / "run 1";
  {
    auto out = OutputFolder::open(target.string(), false);
    rehab::io::write_file_atomic(out->path("a.csv"), "x\n");
    rehab::io::write_file_atomic(out->path("a.gp"), "plot x\n");
    EXPECT_FALSE(fs::exists(target));
    out->commit();
  }
  EXPECT_TRUE(fs::exists(target / "a.csv"));
  EXPECT_FALSE(fs::exists(target / "a.gp"));  // scratch dropped without --keep-plot-data
  EXPECT_EQ(entries(base / "sub dir"), 1u);   // no staging folder left beside it
  fs::remove_all(base);
}

TEST(OutputFolder, FailedRunLeavesNothingNotEvenParents) {
  const fs::path base = fresh_dir("fail");
  {
    auto out = OutputFolder::open((base / "p" / "q" / "run").string(), false);
    rehab::io::write_file_atomic(out->path("big.csv"), std::string(1000, 'x'));
    // no commit: the run failed
  }
  EXPECT_EQ(entries(base), 0u);
  fs::remove_all(base);
}

TEST(OutputFolder, ExistingNonEmptyTargetIsRefusedUnlessOverwriteAndAnEmptyOneIsFilled) {
  const fs::path base = fresh_dir("nonempty");
  const fs::path target = base / "out";
  fs::create_directories(target);
  std::ofstream(target / "passive.csv") << "stale";
  try {
    OutputFolder::open(target.string(), false);
    ADD_FAILURE() << "a non-empty folder was accepted";
  } catch (const rehab::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("not empty"), std::string::npos) << m;
    EXPECT_NE(m.find("passive.csv"), std::string::npos) << m;
    EXPECT_NE(m.find("--overwrite"), std::string::npos) << m;
  }
  EXPECT_EQ(entries(base), 1u);  // no staging folder made
  EXPECT_EQ(entries(target), 1u);

  const fs::path empty = base / "empty";
  fs::create_directories(empty);
  {
    auto out = OutputFolder::open(empty.string(), false);
    rehab::io::write_file_atomic(out->path("metadata.json"), "{}\n");
    out->commit();
  }
  EXPECT_TRUE(fs::is_regular_file(empty / "metadata.json"));
  EXPECT_EQ(entries(empty), 1u);
  EXPECT_EQ(entries(base), 2u);  // out and empty, no staging folder
  fs::remove_all(base);
}

TEST(OutputFolder, OverwriteReplacesTheFolderWholeAndAFailedRunLeavesItIntact) {
  const fs::path base = fresh_dir("overwrite");
  const fs::path target = base / "out";
  fs::create_directories(target / "fig");
  std::ofstream(target / "passive.csv") << "stale";
  std::ofstream(target / "fig" / "old.png") << "old";
  {
    auto out = OutputFolder::open(target.string(), false, "--out", true);
    rehab::io::write_file_atomic(out->path("metadata.json"), "{}\n");
    // no commit: the run failed, the old folder stays as it was
  }
  EXPECT_EQ(entries(base), 1u);
  EXPECT_TRUE(fs::is_regular_file(target / "passive.csv"));
  EXPECT_TRUE(fs::is_regular_file(target / "fig" / "old.png"));
  EXPECT_FALSE(fs::exists(target / "metadata.json"));
  {
    auto out = OutputFolder::open(target.string(), false, "--out", true);
    rehab::io::write_file_atomic(out->path("metadata.json"), "{}\n");
    out->subfolder("fig");
    rehab::io::write_file_atomic(out->path("fig/new.png"), "new");
    out->commit();
  }
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(target))
    files.push_back(e.path().lexically_relative(target).string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"fig", "fig/new.png", "metadata.json"}));
  EXPECT_EQ(entries(base), 1u);  // neither the staging folder nor the old content beside it
  fs::remove_all(base);
}

TEST(OutputFolder, ATargetFilledDuringTheRunIsNotMergedInto) {
  const fs::path base = fresh_dir("filled");
  const fs::path target = base / "out";
  {
    auto out = OutputFolder::open(target.string(), false);
    rehab::io::write_file_atomic(out->path("data.csv"), "1\n");
    fs::create_directories(target);
    std::ofstream(target / "other.txt") << "someone else's";
    EXPECT_THROW(out->commit(), rehab::ConfigError);
  }
  EXPECT_EQ(entries(target), 1u);
  EXPECT_FALSE(fs::exists(target / "data.csv"));
  EXPECT_EQ(entries(base), 1u);
  fs::remove_all(base);
}

TEST(OutputFolder, RootControlCharactersDanglingLinksAndTheWorkingFolderAreRefused) {
  const fs::path base = fresh_dir("refused");
  const auto refused = [](const std::string& target, const std::string& says, bool overwrite) {
    try {
      OutputFolder::open(target, false, "--out", overwrite);
      ADD_FAILURE() << "accepted: " << target;
    } catch (const rehab::ConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(says), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << "a raw newline in the message: " << m;
    }
  };
  for (const bool overwrite : {false, true}) {
    refused("/", "file-system root", overwrite);
    refused("/tmp/..", "file-system root", overwrite);
    refused((base / "a\nb").string(), "control character", overwrite);
    refused((base / "tab\there").string(), "control character", overwrite);
  }
  fs::create_symlink(base / "nowhere", base / "dangling");
  refused((base / "dangling").string(), "symbolic link", false);
  refused((base / "dangling").string(), "does not exist", true);
  fs::create_symlink("loop", base / "loop");
  refused((base / "loop").string(), "a loop of links", false);
  EXPECT_EQ(entries(base), 2u);  // the two links, nothing else
  EXPECT_FALSE(fs::exists(base / "nowhere"));

  // The working folder (or a folder holding it) would be pulled away by a replacement.
  const fs::path cwd = fs::current_path();
  fs::create_directories(base / "work" / "deeper");
  std::ofstream(base / "work" / "deeper" / "x") << "x";
  fs::current_path(base / "work" / "deeper");
  refused(".", "working folder", true);
  refused((base / "work").string(), "working folder", true);
  fs::current_path(cwd);
  fs::remove_all(base);
}

TEST(OutputFolder, ALinkToAFolderStandsForThatFolder) {
  const fs::path base = fresh_dir("link");
  fs::create_directories(base / "real");
  fs::create_symlink(base / "real", base / "link");
  {
    auto out = OutputFolder::open((base / "link").string(), false);
    rehab::io::write_file_atomic(out->path("metadata.json"), "{}\n");
    out->commit();
  }
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(base / "link")));
  EXPECT_TRUE(fs::is_regular_file(base / "real" / "metadata.json"));
  EXPECT_EQ(entries(base), 2u);
  fs::remove_all(base);
}

namespace {

/// The first 8 hex digits of this boot's id, as a staging folder's name carries them.
std::string boot8() {
  std::ifstream f("/proc/sys/kernel/random/boot_id");
  std::string id;
  f >> id;
  std::string hex;
  for (char ch : id)
    if (ch != '-') hex += ch;
  return hex.substr(0, 8);
}

/// Field 22 of /proc/PID/stat: the start time in clock ticks since boot.
std::string start_ticks(long pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::istringstream rest(text.substr(text.rfind(')') + 1));
  std::string field;
  for (int i = 3; i <= 22 && rest >> field; ++i) {
  }
  return field;
}

/// A process id that no process holds now: a child that has exited and been reaped.
long dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

}  // namespace

TEST(OutputFolder, StagingFoldersOfDeadOwnersAreRemovedAndLiveOnesKept) {
  const std::string boot = boot8();
  ASSERT_EQ(boot.size(), 8u) << "no /proc boot id on this machine";
  const long live = static_cast<long>(::getppid());
  const std::string live_start = start_ticks(live);
  ASSERT_FALSE(live_start.empty());
  const std::string other_boot = std::string(boot[0] == 'a' ? "b" : "a") + boot.substr(1);
  const std::string dead =
      ".out.rehab-" + boot + "-" + std::to_string(dead_pid()) + "-" + live_start + "-AbC123";
  const std::string reused =  // the live pid, but started at another time: its owner is gone
      ".run.rehab-" + boot + "-" + std::to_string(live) + "-" + live_start + "0-xyz789";
  const std::string earlier_boot =
      ".out.rehab-" + other_boot + "-" + std::to_string(live) + "-" + live_start + "-q1w2e3";
  const std::string alive =
      ".out.rehab-" + boot + "-" + std::to_string(live) + "-" + live_start + "-Zz9Zz9";
  const std::string self = ".out.rehab-" + boot + "-" + std::to_string(::getpid()) + "-" +
                           start_ticks(::getpid()) + "-S3lf00";
  const std::vector<std::string> kept = {
      alive,
      self,
      ".out.rehab-Ab12Cd",                  // an older rehab's name: no owner to tell
      ".out.rehab-old-Ab12Cd",              // a replaced folder moved aside: never removed
      "out.rehab-" + boot + "-1-1-AbC123",  // not hidden: not ours
      ".out.rehab-" + boot + "-x-1-AbC123"};
  const std::vector<std::string> removed = {
      dead, reused, earlier_boot,
      ".out.rehab-" + boot + "-" + std::to_string(dead_pid()) + "-1-AbC123-stopping"};
  for (const auto& n : removed) EXPECT_TRUE(rehab::io::is_stale_staging_name(n)) << n;
  for (const auto& n : kept) EXPECT_FALSE(rehab::io::is_stale_staging_name(n)) << n;

  const fs::path base = fresh_dir("stale");
  for (const auto& n : removed) {
    fs::create_directories(base / n / "sub");
    std::ofstream(base / n / "sub" / "clock.csv.tmp") << "partial";
  }
  for (const auto& n : kept) fs::create_directories(base / n);
  // A file (not a folder) of a dead owner's name and a link to a folder outside are left alone.
  const std::string file = ".f.rehab-" + boot + "-" + std::to_string(dead_pid()) + "-1-F1le00";
  const std::string link = ".l.rehab-" + boot + "-" + std::to_string(dead_pid()) + "-1-L1nk00";
  ASSERT_TRUE(rehab::io::is_stale_staging_name(file));
  ASSERT_TRUE(rehab::io::is_stale_staging_name(link));
  std::ofstream(base / file) << "x";
  const fs::path outside = fresh_dir("stale_outside");
  std::ofstream(outside / "keep.txt") << "x";
  fs::create_symlink(outside, base / link);
  {
    auto out = OutputFolder::open((base / "new").string(), false);
    out->commit();
  }
  for (const auto& n : removed) EXPECT_FALSE(fs::exists(base / n)) << n;
  for (const auto& n : kept) EXPECT_TRUE(fs::is_directory(base / n)) << n;
  EXPECT_TRUE(fs::is_regular_file(base / file));
  EXPECT_TRUE(fs::is_regular_file(outside / "keep.txt"));
  EXPECT_EQ(entries(base), kept.size() + 3);  // the kept, the file, the link, new
  fs::remove_all(base);
  fs::remove_all(outside);
}

TEST(OutputFolder, TargetThatIsAFileOrUnderAFileIsRefusedAtOpen) {
  const fs::path base = fresh_dir("file");
  std::ofstream(base / "f.txt") << "x";
  EXPECT_THROW(OutputFolder::open((base / "f.txt").string(), false), rehab::ConfigError);
  EXPECT_THROW(OutputFolder::open((base / "f.txt" / "sub").string(), false), rehab::ConfigError);
  EXPECT_EQ(entries(base), 1u);
  fs::remove_all(base);
}
