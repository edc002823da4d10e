// The one place that starts processes (argument vector, no shell) and the staged output folder
// (all or nothing).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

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

TEST(OutputFolder, ExistingTargetIsMergedUnlessSomethingIsInTheWay) {
  const fs::path base = fresh_dir("merge");
  const fs::path target = base / "out";
  fs::create_directories(target / "plot.png");  // a folder where a file must go
  std::ofstream(target / "old.txt") << "keep";
  {
    auto out = OutputFolder::open(target.string(), true);
    rehab::io::write_file_atomic(out->path("data.csv"), "1\n");
    rehab::io::write_file_atomic(out->path("plot.png"), "png");
    EXPECT_THROW(out->commit(), rehab::ConfigError);
  }
  EXPECT_EQ(entries(target), 2u);  // untouched: old.txt and the folder plot.png
  EXPECT_FALSE(fs::exists(target / "data.csv"));
  EXPECT_EQ(entries(base), 1u);
  fs::remove(target / "plot.png");
  {
    auto out = OutputFolder::open(target.string(), true);
    fs::create_directories(out->path("fig"));
    rehab::io::write_file_atomic(out->path("fig/a.png"), "png");
    rehab::io::write_file_atomic(out->path("a.gp"), "plot x\n");
    out->commit();
  }
  EXPECT_TRUE(fs::exists(target / "fig" / "a.png"));
  EXPECT_TRUE(fs::exists(target / "a.gp"));  // kept with keep_plot_data
  EXPECT_TRUE(fs::exists(target / "old.txt"));
  fs::remove_all(base);
}

TEST(OutputFolder, TargetThatIsAFileOrUnderAFileIsRefusedAtOpen) {
  const fs::path base = fresh_dir("file");
  std::ofstream(base / "f.txt") << "x";
  EXPECT_THROW(OutputFolder::open((base / "f.txt").string(), false), rehab::ConfigError);
  EXPECT_THROW(OutputFolder::open((base / "f.txt" / "sub").string(), false), rehab::ConfigError);
  EXPECT_EQ(entries(base), 1u);
  fs::remove_all(base);
}
