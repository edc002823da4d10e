// `rehab sweep` (issue 8, docs/SWEEP.md): the library part (flattening, statistics against hand
// computations, the --vary draw, POSIX quoting of emitted lines, failure reasons, job records,
// aggregation) and the command end to end: the CLI binary runs as a child process from an
// argument vector (rehab::io::run_process, never a shell), with a timeout. The emitted job lines
// are run by GNU parallel when it is installed (else that test is skipped) and, always, one by
// one after parsing them back with the small POSIX-quote parser below; collected, they give the
// same JSON as the in-process sweep.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "rehab/core/error.hpp"
#include "rehab/io/process.hpp"
#include "rehab/io/sweep.hpp"

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using namespace rehab::io;
using rehab::ConfigError;

namespace {

const std::string kCli = REHAB_CLI_PATH;
constexpr double kTimeoutS = 120.0;

struct Cli {
  int code = -1;
  std::string out, err;
};

Cli run_cli(const std::vector<std::string>& args) {
  std::vector<std::string> argv{kCli};
  argv.insert(argv.end(), args.begin(), args.end());
  ProcessOptions opt;
  opt.timeout_s = kTimeoutS;
  const ProcessResult r = run_process(argv, opt);
  EXPECT_TRUE(r.started) << r.error;
  EXPECT_FALSE(r.timed_out);
  return {r.exit_code, r.out, r.err};
}

json parse_object(const std::string& out) {
  json j = json::parse(out, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << out;
  EXPECT_TRUE(j.is_object());
  return j;
}

/// A fresh folder under /tmp, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string t = "/tmp/rehab-sweep-test-XXXXXX";
    if (!::mkdtemp(t.data())) std::abort();
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    if (!std::getenv("REHAB_KEEP_TEST_TMP")) fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

/// Splits a line of POSIX shell words as sh would for the forms shell_quote produces and a few
/// more: unquoted characters, '...' (everything literal up to the next '), and \c outside quotes.
/// Fails the test on anything else a shell would treat specially ($, `, ", ;, |, &, <, >, ...).
std::vector<std::string> parse_posix_words(const std::string& line) {
  std::vector<std::string> words;
  std::string cur;
  bool in_word = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == ' ' || c == '\t') {
      if (in_word) words.push_back(cur);
      cur.clear();
      in_word = false;
    } else if (c == '\'') {
      const size_t end = line.find('\'', i + 1);
      if (end == std::string::npos) {
        ADD_FAILURE() << "unterminated quote in " << line;
        return words;
      }
      cur += line.substr(i + 1, end - i - 1);
      i = end;
      in_word = true;
    } else if (c == '\\') {
      if (i + 1 >= line.size()) {
        ADD_FAILURE() << "trailing backslash in " << line;
        return words;
      }
      cur += line[++i];
      in_word = true;
    } else if (std::string("$`\"!;|&<>()*?[]{}~#\n\r").find(c) != std::string::npos) {
      ADD_FAILURE() << "unquoted shell character '" << c << "' in " << line;
      return words;
    } else {
      cur += c;
      in_word = true;
    }
  }
  if (in_word) words.push_back(cur);
  return words;
}

std::vector<std::string> read_lines(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(f, l);) lines.push_back(l);
  return lines;
}

RunOutcome outcome(uint64_t seed, int exit_code, const std::string& out,
                   const std::string& err = "") {
  RunOutcome o;
  o.seed = seed;
  o.exit_code = exit_code;
  o.out = out;
  o.err = err;
  return o;
}

// --- flattening ----------------------------------------------------------------------------------

TEST(SweepFlatten, NestedObjectsAndListsByDottedPathInDocumentOrder) {
  const json j = json::parse(R"({
    "mean_error_m": 0.0012,
    "estimate": {"stiffness_n_per_m": 250, "inner": {"deep": [1.5, {"x": -2}]}},
    "max_error_deg": [3.5, 4.25],
    "targets": [{"name": "P2", "mean_error_m": 0.001}]
  })");
  const auto f = flatten_numeric(j);
  const std::vector<std::pair<std::string, double>> want = {
      {"mean_error_m", 0.0012},         {"estimate.stiffness_n_per_m", 250.0},
      {"estimate.inner.deep.0", 1.5},   {"estimate.inner.deep.1.x", -2.0},
      {"max_error_deg.0", 3.5},         {"max_error_deg.1", 4.25},
      {"targets.0.mean_error_m", 0.001}};
  ASSERT_EQ(f.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(f[i].path, want[i].first);
    EXPECT_EQ(f[i].value, want[i].second);
  }
}

TEST(SweepFlatten, SkipsBooleansStringsAndNulls) {
  const json j = json::parse(
      R"({"completed": true, "name": "P1", "nan": null, "n": 3, "u": 18446744073709551615,
          "l": [false, "a", 2]})");
  const auto f = flatten_numeric(j);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].path, "n");
  EXPECT_EQ(f[1].path, "u");
  EXPECT_EQ(f[1].value, 18446744073709551615.0);
  EXPECT_EQ(f[2].path, "l.2");
  EXPECT_TRUE(flatten_numeric(json::object()).empty());
}

// --- statistics ----------------------------------------------------------------------------------

TEST(SweepStats, QuantilesInterpolateLinearlyBetweenOrderStatistics) {
  // By hand, x = 1 2 3 4 10 (n = 5): median h = 4 * 0.5 = 2 -> x[2] = 3;
  // p95 h = 4 * 0.95 = 3.8 -> x[3] + 0.8 (x[4] - x[3]) = 4 + 0.8 * 6 = 8.8 (numpy: 8.8).
  const Summary s = summarize({10.0, 3.0, 1.0, 4.0, 2.0});
  EXPECT_EQ(s.n, 5u);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.p95, 8.8);
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 10.0);
  EXPECT_DOUBLE_EQ(s.mean, 4.0);
  // n = 4: median h = 1.5 -> (2 + 3) / 2; p95 h = 2.85 -> 3 + 0.85 * (7 - 3) = 6.4.
  const Summary e = summarize({7.0, 1.0, 3.0, 2.0});
  EXPECT_DOUBLE_EQ(e.median, 2.5);
  EXPECT_DOUBLE_EQ(e.p95, 6.4);
  // n = 2: p95 h = 0.95 -> 0.95 of the way from 0 to 1.
  EXPECT_DOUBLE_EQ(summarize({1.0, 0.0}).p95, 0.95);
  // n = 20 of 1..20: p95 h = 19 * 0.95 = 18.05 -> 19 + 0.05 = 19.05.
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(i);
  EXPECT_DOUBLE_EQ(summarize(v).p95, 19.05);
  EXPECT_DOUBLE_EQ(summarize(v).median, 10.5);
}

TEST(SweepStats, OneValueIsEveryStatistic) {
  const Summary s = summarize({0.25});
  EXPECT_EQ(s.n, 1u);
  EXPECT_EQ(s.median, 0.25);
  EXPECT_EQ(s.p95, 0.25);
  EXPECT_EQ(s.min, 0.25);
  EXPECT_EQ(s.max, 0.25);
  EXPECT_EQ(quantile_sorted({1.0, 2.0}, 0.0), 1.0);
  EXPECT_EQ(quantile_sorted({1.0, 2.0}, 1.0), 2.0);
}

// --- --vary --------------------------------------------------------------------------------------

TEST(SweepVary, ParsesKeyAndBounds) {
  const VarySpec v = parse_vary("exercise.clock.radius_m=0.10:0.14");
  EXPECT_EQ(v.key, "exercise.clock.radius_m");
  EXPECT_EQ(v.lo, 0.10);
  EXPECT_EQ(v.hi, 0.14);
  EXPECT_FALSE(v.integer);
  const VarySpec w = parse_vary("a.b=-1e-3:2", /*check_schema=*/false);
  EXPECT_EQ(w.lo, -1e-3);
  EXPECT_EQ(w.hi, 2.0);
  EXPECT_EQ(parse_vary("exercise.clock.radius_m=0.12:0.12").lo, 0.12);  // LO == HI is fine
}

TEST(SweepVary, RefusesBadTextNamingTheOption) {
  for (const std::string bad :
       {"exercise.clock.radius_m", "exercise.clock.radius_m=0.1", "=0.1:0.2",
        "exercise.clock.radius_m=0.2:0.1", "exercise.clock.radius_m=nan:0.2",
        "exercise.clock.radius_m=0.1:inf", "exercise.clock.radius_m=0.1:x",
        "exercise.clock.radius_m=:0.2", "exercise.clock.radius_m=0.1:0.2:0.3",
        "exercise.clock.radius_m=0.1 :0.2", "exercise.clock.radius_m=0.1:2",  // outside (0, 1]
        "plant.friction.coulomb=1:2",                                         // a list key
        "no.such.key=1:2", "exercise.clock=1:2"}) {                           // unknown, a table
    try {
      parse_vary(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const rehab::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("--vary"), std::string::npos) << e.what();
    }
  }
  try {
    parse_vary("plant.friction.coulomb=1:2");
  } catch (const rehab::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("list"), std::string::npos) << e.what();
  }
}

TEST(SweepVary, DrawIsDeterministicPerSeedAndKeyAndWithinBounds) {
  const VarySpec a{"exercise.clock.radius_m", 0.10, 0.14, false};
  const VarySpec b{"exercise.clock.move_time_s", 1.5, 2.5, false};
  std::set<double> seen;
  double sum = 0.0;
  const int n = 2000;
  for (uint64_t seed = 0; seed < n; ++seed) {
    const double x = draw_vary(seed, a);
    EXPECT_GE(x, a.lo);
    EXPECT_LE(x, a.hi);
    EXPECT_EQ(x, draw_vary(seed, a));  // same (seed, key), same value, bit for bit
    seen.insert(x);
    sum += x;
    const double y = draw_vary(seed, b);
    EXPECT_GE(y, b.lo);
    EXPECT_LE(y, b.hi);
  }
  EXPECT_GT(seen.size(), n * 0.99);   // a different value per seed
  EXPECT_NEAR(sum / n, 0.12, 0.002);  // uniform: mean (lo + hi) / 2, sd 0.0115 / sqrt(n)
  // The value depends on the key, and not on the bounds' draw order or other keys.
  const VarySpec a2{"exercise.clock.hold_time_s", 0.10, 0.14, false};
  EXPECT_NE(draw_vary(7, a), draw_vary(7, a2));
  SweepPlan p1, p2;
  p1.command = p2.command = {"clock"};
  p1.runs = p2.runs = 5;
  p1.vary = {a, b};
  p2.vary = {b, a};
  const auto j1 = make_jobs(p1), j2 = make_jobs(p2);
  for (size_t i = 0; i < j1.size(); ++i) {
    EXPECT_EQ(j1[i].values[0].second, j2[i].values[1].second);
    EXPECT_EQ(j1[i].values[1].second, j2[i].values[0].second);
  }
  // A single-point range and a whole-number key.
  EXPECT_EQ(draw_vary(3, {"k", 0.5, 0.5, false}), 0.5);
  std::set<double> ints;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const double k = draw_vary(seed, {"k", 1.5, 4.2, true});
    EXPECT_EQ(k, std::floor(k));
    ints.insert(k);
  }
  EXPECT_EQ(ints, (std::set<double>{2.0, 3.0, 4.0}));
}

TEST(SweepVary, NumbersAreWrittenSoTheyReadBackExactly) {
  for (double v : {0.1, 0.12013585031225156, 1e-5, 2.0, -3.25, 1.0 / 3.0, 123456789.125}) {
    const std::string s = format_number(v);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), v) << s;
  }
  EXPECT_EQ(format_number(2.0), "2");
  EXPECT_EQ(format_number(0.5), "0.5");
}

// --- jobs ----------------------------------------------------------------------------------------

TEST(SweepJobs, EachSeedGetsSeedJsonAndSetArguments) {
  SweepPlan p;
  p.experiment = {"identify", "friction"};
  p.command = {"identify", "friction", "--device", "cbm-motus"};
  p.first_seed = 41;
  p.runs = 3;
  p.vary = {{"exercise.clock.radius_m", 0.1, 0.14, false}};
  const auto jobs = make_jobs(p);
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(p.experiment_name(), "identify friction");
  for (size_t i = 0; i < jobs.size(); ++i) {
    const uint64_t seed = 41 + i;
    EXPECT_EQ(jobs[i].seed, seed);
    const std::string set = "exercise.clock.radius_m=" + format_number(draw_vary(seed, p.vary[0]));
    const std::vector<std::string> want = {"identify",  "friction", "--device",
                                           "cbm-motus", "--seed",   std::to_string(seed),
                                           "--json",    "--set",    set};
    EXPECT_EQ(jobs[i].args, want);
  }
  // --json after -- is not given twice.
  p.command = {"ellipses", "--json"};
  p.vary.clear();
  EXPECT_EQ(make_jobs(p)[0].args, (std::vector<std::string>{"ellipses", "--json", "--seed", "41"}));
}

// --- shell quoting -------------------------------------------------------------------------------

TEST(SweepShell, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(shell_quote("clock"), "clock");
  EXPECT_EQ(shell_quote("--device"), "--device");
  EXPECT_EQ(shell_quote("/work/build/bin/rehab"), "/work/build/bin/rehab");
  EXPECT_EQ(shell_quote("0.12,x:y@z%+"), "0.12,x:y@z%+");
  EXPECT_EQ(shell_quote(""), "''");
  EXPECT_EQ(shell_quote("a b"), "'a b'");
  EXPECT_EQ(shell_quote("k=v"), "'k=v'");  // never read as an assignment
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
  EXPECT_EQ(shell_quote("'"), "''\\'''");
  EXPECT_EQ(shell_quote("$(rm -rf ~)"), "'$(rm -rf ~)'");
  EXPECT_EQ(shell_quote("`x`;y|z&"), "'`x`;y|z&'");
  EXPECT_EQ(shell_quote("~"), "'~'");
  EXPECT_EQ(shell_quote("*.json"), "'*.json'");
  EXPECT_EQ(shell_quote("a\\b"), "'a\\b'");
  EXPECT_EQ(shell_join({"rehab", "--set", "a.b=[1, 2]", ""}), "rehab --set 'a.b=[1, 2]' ''");
}

TEST(SweepShell, QuotedLinesParseBackToTheSameWords) {
  std::vector<std::string> words = {
      "plain",     "",  "two words", "'",  "''", "a'b'c",    "$HOME", "\"dq\"", "back\\slash",
      "tab\there", "*", "-",         "--", "=",  "#comment", "!",     "~user",  "é ü 日本"};
  // Every byte but NUL and line breaks (which emitted lines refuse), in one word each.
  for (int c = 1; c < 256; ++c)
    if (c != '\n' && c != '\r') words.push_back(std::string(1, static_cast<char>(c)) + "x");
  EXPECT_EQ(parse_posix_words(shell_join(words)), words);
}

// --- outcomes and aggregation --------------------------------------------------------------------

TEST(SweepOutcome, ReasonIsTheLastNonEmptyStderrLineTrimmed) {
  nlohmann::ordered_json result;
  EXPECT_EQ(failure_reason(outcome(1, 0, R"({"a": 1})"), &result), "");
  EXPECT_EQ(result["a"], 1);
  EXPECT_EQ(failure_reason(outcome(1, 1, "", "warning: x\n  rehab: safety stop at t = 2 s  \n\n")),
            "rehab: safety stop at t = 2 s");
  EXPECT_EQ(failure_reason(outcome(1, 1, "", "progress 10%\rprogress 20%\r")), "progress 20%");
  EXPECT_EQ(failure_reason(outcome(1, 3, "")), "exit 3 with nothing on stderr");
  EXPECT_EQ(failure_reason(outcome(1, 0, "")), "exit 0 but stdout is not exactly one JSON object");
  EXPECT_EQ(failure_reason(outcome(1, 0, "[1, 2]")),
            "exit 0 but stdout is not exactly one JSON object");
  EXPECT_EQ(failure_reason(outcome(1, 0, "{} {}")),
            "exit 0 but stdout is not exactly one JSON object");
  // Long lines are cut to kMaxReasonChars, and invalid UTF-8 cannot break the JSON output.
  const std::string longline = failure_reason(outcome(1, 1, "", std::string(1000, 'x') + "\n"));
  EXPECT_LE(longline.size(), kMaxReasonChars);
  EXPECT_EQ(longline.substr(longline.size() - 3), "...");
  const std::string bad = failure_reason(outcome(1, 1, "", "bad \xff\xfe byte"));
  EXPECT_NO_THROW((void)json(bad).dump());
  std::string cut(kMaxReasonChars - 4, 'x');
  for (int i = 0; i < 10; ++i) cut += "\xc3\xa9";  // é across the cut
  EXPECT_NO_THROW((void)json(failure_reason(outcome(1, 1, "", cut))).dump());
  // Signals, timeouts, unstarted and unrecorded runs.
  RunOutcome sig = outcome(4, -1, "");
  sig.signal = 11;
  EXPECT_EQ(reported_exit(sig), 139);
  EXPECT_EQ(failure_reason(sig), "killed by signal 11");
  RunOutcome slow = sig;
  slow.signal = 9;
  slow.timed_out = true;
  slow.timeout_s = 2.5;
  EXPECT_EQ(reported_exit(slow), 137);
  EXPECT_NE(failure_reason(slow).find("timed out after 2.5 s"), std::string::npos);
  RunOutcome missing;
  missing.seed = 9;
  missing.recorded = false;
  EXPECT_EQ(reported_exit(missing), -1);
  EXPECT_NE(failure_reason(missing).find("seed-9.exit"), std::string::npos);
}

TEST(SweepAggregate, MetricsOverSuccessesAndFailuresInSeedOrder) {
  SweepPlan p;
  p.experiment = {"clock"};
  p.command = {"clock"};
  p.first_seed = 10;
  p.runs = 5;
  p.vary = {{"exercise.clock.radius_m", 0.1, 0.2, false}};
  const auto jobs = make_jobs(p);
  const std::vector<RunOutcome> outs = {
      outcome(10, 0, R"({"e_m": 1, "l_deg": [1, 10], "ok": true})"),
      outcome(11, 1, "", "rehab: safety stop\n"),
      outcome(12, 0, R"({"e_m": 3, "l_deg": [2, 20], "extra_n": 7})"),
      outcome(13, 0, R"({"e_m": 2, "l_deg": [3, 30]})"),
      outcome(14, 0, "not json"),
  };
  const json a = aggregate(p, jobs, outs);
  EXPECT_EQ(a["experiment"], "clock");
  EXPECT_EQ(a["runs"], 5);
  EXPECT_EQ(a["succeeded"], 3);
  EXPECT_EQ(a["first_seed"], 10);
  EXPECT_EQ(a["last_seed"], 14);
  EXPECT_EQ(a["varied"]["exercise.clock.radius_m"], json::array({0.1, 0.2}));
  ASSERT_EQ(a["failures"].size(), 2u);
  EXPECT_EQ(a["failures"][0]["seed"], 11);
  EXPECT_EQ(a["failures"][0]["exit"], 1);
  EXPECT_EQ(a["failures"][0]["reason"], "rehab: safety stop");
  EXPECT_EQ(a["failures"][0]["set"]["exercise.clock.radius_m"], jobs[1].values[0].second);
  EXPECT_EQ(a["failures"][1]["seed"], 14);
  EXPECT_EQ(a["failures"][1]["exit"], 0);
  const auto& m = a["metrics"];
  std::vector<std::string> keys;
  for (auto it = m.begin(); it != m.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"e_m", "l_deg.0", "l_deg.1", "extra_n"}));
  EXPECT_EQ(m["e_m"]["median"], 2.0);
  EXPECT_DOUBLE_EQ(m["e_m"]["p95"].get<double>(), 2.9);  // h = 2 * 0.95 = 1.9: 2 + 0.9 * 1
  EXPECT_EQ(m["e_m"]["min"], 1.0);
  EXPECT_EQ(m["e_m"]["max"], 3.0);
  EXPECT_EQ(m["e_m"]["mean"], 2.0);
  EXPECT_EQ(m["e_m"]["n"], 3);
  EXPECT_EQ(m["l_deg.1"]["median"], 20.0);
  EXPECT_EQ(m["extra_n"]["n"], 1);
  // The readable table carries the units of the names and the failures.
  const std::string t = format_table(a);
  EXPECT_NE(t.find("metric"), std::string::npos);
  EXPECT_NE(t.find("p95"), std::string::npos);
  EXPECT_NE(t.find("l_deg.1"), std::string::npos);
  EXPECT_NE(t.find("deg"), std::string::npos);
  EXPECT_NE(t.find("seed 11: exit 1"), std::string::npos) << t;
  EXPECT_NE(t.find("rehab: safety stop"), std::string::npos);
}

TEST(SweepAggregate, UnitsComeFromTheNameSuffix) {
  EXPECT_EQ(unit_of("mean_error_m"), "m");
  EXPECT_EQ(unit_of("max_error_deg.0"), "deg");
  EXPECT_EQ(unit_of("estimate.stiffness_n_per_m"), "N/m");
  EXPECT_EQ(unit_of("targets.3.max_error_m"), "m");
  EXPECT_EQ(unit_of("min_force_n"), "N");
  EXPECT_EQ(unit_of("fit_rms_nm"), "N m");
  EXPECT_EQ(unit_of("viscous_ns_per_m.1"), "N s/m");
  EXPECT_EQ(unit_of("stribeck_velocity_pos_rad_s.0"), "rad/s");
  EXPECT_EQ(unit_of("slope_n_per_a"), "N/A");
  EXPECT_EQ(unit_of("max_accel_mps2"), "m/s^2");
  EXPECT_EQ(unit_of("torque_estimate_error_pct"), "%");
  EXPECT_EQ(unit_of("load_estimate_kg"), "kg");
  EXPECT_EQ(unit_of("gain_nm_per_deg"), "N m/deg");
  EXPECT_EQ(unit_of("effort_rms"), "");
  EXPECT_EQ(unit_of("r"), "");
  EXPECT_EQ(unit_of("m"), "");
  EXPECT_EQ(unit_of("points.0.x"), "");
}

TEST(SweepRecord, JobRecordsReadBackAsTheSameOutcome) {
  TempDir tmp;
  RunOutcome o = outcome(5, 1, "{\"a\": 1}\n", "rehab: stop\n");
  o.timeout_s = 60;
  const std::string stem = job_stem(tmp.path().string(), 5);
  EXPECT_EQ(fs::path(stem).filename(), "seed-5");
  write_job_record(stem, o);
  const RunOutcome r = read_job_record(tmp.path().string(), 5);
  EXPECT_TRUE(r.recorded);
  EXPECT_EQ(r.seed, 5u);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, o.out);
  EXPECT_EQ(r.err, o.err);
  EXPECT_EQ(r.timeout_s, 60.0);
  EXPECT_EQ(failure_reason(r), failure_reason(o));
  EXPECT_FALSE(read_job_record(tmp.path().string(), 6).recorded);
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
}

// --- the record limits and the strict reading of a results folder (issue 34) ---------------------

std::string nested_arrays(int depth) {
  return std::string(static_cast<size_t>(depth), '[') + "1" +
         std::string(static_cast<size_t>(depth), ']');
}

/// A JSON list of `n` zeros: n + 1 values with the list.
std::string zeros(size_t n) {
  std::string t = "[";
  for (size_t i = 0; i < n; ++i) t += i ? ",0" : "0";
  return t + "]";
}

TEST(SweepRecordLimits, NestingAtTheLimitIsReadAndOneLevelDeeperIsRefused) {
  std::string limit = "unset";
  const json at = parse_record_json(nested_arrays(kMaxSweepRecordDepth), &limit);
  EXPECT_FALSE(at.is_discarded());
  EXPECT_EQ(limit, "");
  const json deeper = parse_record_json(nested_arrays(kMaxSweepRecordDepth + 1), &limit);
  EXPECT_TRUE(deeper.is_discarded());
  EXPECT_EQ(limit, "nested deeper than 16 levels (limit)");
  // The crafted record of the issue: refused by the counting pass, no tree built or walked.
  EXPECT_TRUE(parse_record_json(std::string(100000, '['), &limit).is_discarded());
  EXPECT_EQ(limit, "nested deeper than 16 levels (limit)");
  // Text that is simply not JSON exceeds no limit.
  EXPECT_TRUE(parse_record_json("{\"a\": ", &limit).is_discarded());
  EXPECT_EQ(limit, "");
}

TEST(SweepRecordLimits, ValuesAndBytesAtTheLimitAreReadAndBeyondRefused) {
  std::string limit = "unset";
  EXPECT_FALSE(parse_record_json(zeros(kMaxSweepRecordValues - 1), &limit).is_discarded());
  EXPECT_EQ(limit, "");
  EXPECT_TRUE(parse_record_json(zeros(kMaxSweepRecordValues), &limit).is_discarded());
  EXPECT_EQ(limit, "holds more than 100000 values (limit)");
  // Bytes: spaces around a value count.
  const std::string big = "1" + std::string(kMaxSweepRecordBytes - 1, ' ');
  EXPECT_FALSE(parse_record_json(big, &limit).is_discarded());
  EXPECT_TRUE(parse_record_json(big + " ", &limit).is_discarded());
  EXPECT_EQ(limit, "is larger than 16777216 bytes (limit)");
}

TEST(SweepRecordLimits, ARunPrintingBeyondTheLimitsIsAFailureWithTheLimitAsReason) {
  EXPECT_EQ(failure_reason(outcome(1, 0, "{\"a\": " + nested_arrays(15) + "}")), "");
  EXPECT_EQ(failure_reason(outcome(1, 0, "{\"a\": " + nested_arrays(16) + "}")),
            "exit 0 but stdout nested deeper than 16 levels (limit)");
}

/// A complete results folder of two runs of `ellipses` with a varied key, as --emit-jobs and
/// --run-job leave it.
struct ResultsFolder {
  TempDir tmp;
  SweepPlan plan;
  std::vector<SweepJob> jobs;
  ResultsFolder() {
    plan.experiment = {"ellipses"};
    plan.command = {"ellipses", "--device", "cbm-motus"};
    plan.first_seed = 3;
    plan.runs = 2;
    plan.vary = {parse_vary("exercise.clock.radius_m=0.10:0.14")};
    jobs = make_jobs(plan);
    write("sweep.json", plan_manifest(plan, jobs).dump(2));
    for (const auto& j : jobs)
      write_job_record(job_stem(dir(), j.seed),
                       outcome(j.seed, 0, "{\"y_m\": " + std::to_string(j.seed) + "}\n"));
  }
  std::string dir() const { return tmp.path().string(); }
  fs::path file(const std::string& name) const { return tmp.path() / name; }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream f(file(name), std::ios::binary | std::ios::trunc);
    f << text;
  }
  json manifest() const { return plan_manifest(plan, jobs); }
};

/// The ConfigError `f` throws (fails the test when it throws none).
template <typename F>
ConfigError config_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError("", "", "");
}

TEST(SweepRecordLimits, AnObjectOfMoreThan1000KeysIsRefused) {
  const auto object = [](int n) {
    std::string t = "{";
    for (int i = 0; i < n; ++i) t += (i ? ",\"k" : "\"k") + std::to_string(i) + "\": 0";
    return t + "}";
  };
  std::string limit = "unset";
  EXPECT_FALSE(parse_record_json("[" + object(1000) + "]", &limit).is_discarded());
  EXPECT_EQ(limit, "");
  EXPECT_TRUE(parse_record_json("[" + object(1001) + "]", &limit).is_discarded());
  EXPECT_EQ(limit, "holds an object of more than 1000 keys (limit)");
  // Counted per object: keys of a nested object do not add to its parent's.
  EXPECT_FALSE(
      parse_record_json("{\"a\": " + object(1000) + ", \"b\": " + object(999) + "}", &limit)
          .is_discarded());
}

TEST(SweepRecordLimits, DistinctMetricsOverAllRunsAreBounded) {
  // Two results of 6000 fields each, within the per-record limit: the same names are 6000
  // metrics, different names would be 12000 and are refused.
  const auto result = [](const std::string& name) {
    return "{\"" + name + "\": " + zeros(6000) + "}";
  };
  SweepPlan plan;
  plan.experiment = plan.command = {"ellipses"};
  plan.runs = 2;
  const auto jobs = make_jobs(plan);
  const json same = aggregate(plan, jobs, {outcome(1, 0, result("a")), outcome(2, 0, result("a"))});
  EXPECT_EQ(same["metrics"].size(), 6000u);
  const ConfigError e = config_error([&] {
    aggregate(plan, jobs, {outcome(1, 0, result("a")), outcome(2, 0, result("b"))});
  });
  EXPECT_EQ(e.file(), "seed 2");
  EXPECT_NE(e.reason().find("more than 10000 different numeric fields"), std::string::npos);
}

TEST(SweepCollect, ACompleteFolderIsCollected) {
  const ResultsFolder r;
  const json a = collect(r.dir());
  EXPECT_EQ(a["succeeded"], 2);
  EXPECT_EQ(a["metrics"]["y_m"]["min"], 3);
  EXPECT_EQ(a["metrics"]["y_m"]["max"], 4);
}

TEST(SweepCollect, ARecordBeyondTheLimitsIsRefusedNamingItsFile) {
  const ResultsFolder r;
  r.write("seed-4.json", std::string(100000, '['));
  const ConfigError e = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(e.file(), r.file("seed-4.json").string());
  EXPECT_EQ(e.reason(), "nested deeper than 16 levels (limit)");
  // One byte over the size limit: refused before it is read.
  r.write("seed-4.json", "{}");
  fs::resize_file(r.file("seed-4.err"), kMaxSweepRecordBytes + 1);
  const ConfigError big = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(big.file(), r.file("seed-4.err").string());
  EXPECT_NE(big.reason().find("larger than 16777216 bytes"), std::string::npos) << big.what();
  fs::resize_file(r.file("seed-4.err"), kMaxSweepRecordBytes);
  EXPECT_EQ(collect(r.dir())["succeeded"], 2);  // at the limit: read
}

TEST(SweepCollect, OnlyRegularFilesAreReadLinksNeverFollowed) {
  const ResultsFolder r;
  fs::remove(r.file("seed-3.json"));
  fs::create_symlink("/dev/zero", r.file("seed-3.json"));
  const ConfigError zero = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(zero.file(), r.file("seed-3.json").string());
  EXPECT_NE(zero.reason().find("symbolic link"), std::string::npos) << zero.what();
  // A link to a good record is refused as well: rehab never writes one there.
  fs::remove(r.file("seed-3.json"));
  r.write("elsewhere.json", "{\"y_m\": 3}\n");
  fs::create_symlink(r.file("elsewhere.json"), r.file("seed-3.json"));
  EXPECT_NE(config_error([&] { collect(r.dir()); }).reason().find("symbolic link"),
            std::string::npos);
  // A fifo is refused without being opened (opening it would wait for a writer).
  fs::remove(r.file("seed-3.json"));
  ASSERT_EQ(::mkfifo(r.file("seed-3.json").c_str(), 0600), 0);
  const ConfigError fifo = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(fifo.file(), r.file("seed-3.json").string());
  EXPECT_NE(fifo.reason().find("not a regular file"), std::string::npos) << fifo.what();
  // The manifest too.
  fs::rename(r.file("sweep.json"), r.file("plan.json"));
  fs::create_symlink(r.file("plan.json"), r.file("sweep.json"));
  EXPECT_EQ(config_error([&] { collect(r.dir()); }).file(), r.file("sweep.json").string());
}

TEST(SweepCollect, AnIncompleteOrMalformedRecordIsRefusedAMissingOneIsNotRecorded) {
  const ResultsFolder r;
  fs::remove(r.file("seed-4.json"));
  const ConfigError missing = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(missing.file(), r.file("seed-4.json").string());
  EXPECT_NE(missing.reason().find("missing although seed-4.exit exists"), std::string::npos);
  r.write("seed-4.json", "{}");
  // A signal number that would overflow 128 + signal; an unknown key.
  for (
      const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
          {R"({"exit": 0, "signal": 1000000000000, "timed_out": false, "timeout_s": 1, "started": true, "error": ""})",
           "signal"},
          {R"({"exit": 0, "signal": 18446744073709551615, "timed_out": false, "timeout_s": 1, "started": true, "error": ""})",
           "signal"},
          {R"({"exit": 18446744073709551615, "signal": 0, "timed_out": false, "timeout_s": 1, "started": true, "error": ""})",
           "exit"},
          {R"({"exit": 256, "signal": 0, "timed_out": false, "timeout_s": 1, "started": true, "error": ""})",
           "exit"},
          {R"({"exit": 0, "signal": 0, "timed_out": 0, "timeout_s": 1, "started": true, "error": ""})",
           "timed_out"},
          {R"({"exit": 0, "signal": 0, "timed_out": false, "timeout_s": 1, "started": true, "error": "", "x": 1})",
           "x"}}) {
    r.write("seed-4.exit", text);
    const ConfigError e = config_error([&] { collect(r.dir()); });
    EXPECT_EQ(e.file(), r.file("seed-4.exit").string()) << text;
    EXPECT_EQ(e.key(), key) << e.what();
  }
  // No .exit at all: the job did not run, a failure of the sweep, not an error.
  fs::remove(r.file("seed-4.exit"));
  const json a = collect(r.dir());
  EXPECT_EQ(a["succeeded"], 1);
  ASSERT_EQ(a["failures"].size(), 1u);
  EXPECT_EQ(a["failures"][0]["seed"], 4);
  EXPECT_EQ(a["failures"][0]["exit"], -1);
}

TEST(SweepManifest, EveryKeyIsCheckedAndTheJobsMustBeThePlans) {
  const ResultsFolder r;
  const std::string source = "here/sweep.json";
  const SweepPlan p = plan_from_manifest(r.manifest(), source);
  EXPECT_EQ(p.first_seed, 3u);
  EXPECT_EQ(p.runs, 2u);
  ASSERT_EQ(p.vary.size(), 1u);
  EXPECT_EQ(make_jobs(p)[1].args, r.jobs[1].args);
  using Edit = std::function<void(json&)>;
  const std::vector<std::tuple<std::string, Edit, std::string>> cases = {
      {"fractional first_seed", [](json& m) { m["first_seed"] = 1.5; }, "first_seed"},
      {"float first_seed", [](json& m) { m["first_seed"] = 3.0; }, "first_seed"},
      {"negative first_seed", [](json& m) { m["first_seed"] = -1; }, "first_seed"},
      {"text first_seed", [](json& m) { m["first_seed"] = "3"; }, "first_seed"},
      {"no runs", [](json& m) { m["runs"] = 0; }, "runs"},
      {"too many runs", [](json& m) { m["runs"] = kMaxSweepSeeds + 1; }, "runs"},
      {"last seed beyond 2^64-1", [](json& m) { m["first_seed"] = UINT64_MAX; }, "runs"},
      {"timeout 0", [](json& m) { m["timeout_s"] = 0; }, "timeout_s"},
      {"lo > hi", [](json& m) { m["vary"][0]["lo"] = 0.2; }, "vary.0.lo"},
      {"lo null", [](json& m) { m["vary"][0]["lo"] = nullptr; }, "vary.0.lo"},
      {"unknown vary key", [](json& m) { m["vary"][0]["key"] = "no.such"; }, "vary.0.key"},
      {"list vary key", [](json& m) { m["vary"][0]["key"] = "plant.friction.coulomb"; },
       "vary.0.key"},
      {"integer flag wrong", [](json& m) { m["vary"][0]["integer"] = true; }, "vary.0.integer"},
      {"varied twice", [](json& m) { m["vary"].push_back(m["vary"][0]); }, "vary.1.key"},
      {"a job fewer", [](json& m) { m["jobs"].erase(1); }, "jobs"},
      {"a job more", [](json& m) { m["jobs"].push_back(m["jobs"][0]); }, "jobs"},
      {"jobs swapped", [](json& m) { std::swap(m["jobs"][0], m["jobs"][1]); }, "jobs.0.seed"},
      {"a seed changed", [](json& m) { m["jobs"][1]["seed"] = 9; }, "jobs.1.seed"},
      {"a drawn value changed",
       [](json& m) { m["jobs"][0]["set"]["exercise.clock.radius_m"] = 0.11; }, "jobs.0.set"},
      {"an argument added",
       [](json& m) {
         m["jobs"][0]["args"].push_back("--kp");
         m["jobs"][0]["args"].push_back("nan");
       },
       "jobs.0.args"},
      {"unknown key", [](json& m) { m["extra"] = 1; }, "extra"},
      {"experiment not the command's", [](json& m) { m["experiment"] = {"clock"}; }, "experiment"},
      {"wrong format", [](json& m) { m["format"] = "rehab-sweep-0"; }, "format"},
  };
  for (const auto& [what, edit, key] : cases) {
    json m = r.manifest();
    edit(m);
    const ConfigError e = config_error([&] { plan_from_manifest(m, source); });
    EXPECT_EQ(e.file(), source) << what;
    EXPECT_EQ(e.key(), key) << what << ": " << e.what();
  }
  // Through --collect, the file is named.
  json m = r.manifest();
  m["first_seed"] = 1.5;
  r.write("sweep.json", m.dump());
  const ConfigError e = config_error([&] { collect(r.dir()); });
  EXPECT_EQ(e.file(), r.file("sweep.json").string());
  EXPECT_EQ(e.key(), "first_seed");
}

// --- the command, end to end ---------------------------------------------------------------------

TEST(SweepRun, JobsOnSeveralWorkersComeBackInJobOrderAndEachIsReported) {
  // The runner alone: /bin/echo prints each job's argument, so every outcome must hold its own
  // job's words whatever worker ran it.
  std::vector<SweepJob> jobs;
  for (uint64_t s = 1; s <= 9; ++s) {
    SweepJob j;
    j.seed = s;
    j.args = {"{\"seed\":" + std::to_string(s) + "}"};
    jobs.push_back(j);
  }
  size_t reported = 0;
  const auto out = run_jobs("/bin/echo", jobs, 3, 30.0, [&](const RunOutcome&) { ++reported; });
  ASSERT_EQ(out.size(), jobs.size());
  EXPECT_EQ(reported, jobs.size());
  for (size_t k = 0; k < jobs.size(); ++k) {
    nlohmann::ordered_json j;
    EXPECT_EQ(failure_reason(out[k], &j), "") << k;
    EXPECT_EQ(j["seed"], k + 1);
    EXPECT_EQ(out[k].seed, k + 1);
  }
}

TEST(SweepCli, SeedIndependentExperimentGivesOneValuePerMetric) {
  const Cli r =
      run_cli({"sweep", "--seeds", "3", "--json", "--", "ellipses", "--device", "cbm-motus"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json a = parse_object(r.out);
  EXPECT_EQ(a["experiment"], "ellipses");
  EXPECT_EQ(a["runs"], 3);
  EXPECT_TRUE(a["failures"].is_array());
  EXPECT_TRUE(a["failures"].empty());
  const auto& m = a["metrics"];
  ASSERT_TRUE(m.contains("points.0.inertia_norm_kg")) << a.dump(1);
  ASSERT_TRUE(m.contains("points.0.inertia_axes_kg.1"));
  EXPECT_FALSE(m.contains("points.0.name"));  // strings are not metrics
  for (auto it = m.begin(); it != m.end(); ++it) {
    const auto& s = it.value();
    EXPECT_EQ(s["median"], s["p95"]) << it.key();
    EXPECT_EQ(s["median"], s["min"]) << it.key();
    EXPECT_EQ(s["median"], s["max"]) << it.key();
    EXPECT_EQ(s["n"], 3) << it.key();
  }
  // The progress line went to stderr and ended with every run done.
  EXPECT_NE(r.err.find("sweep: 3/3 done, 0 failed"), std::string::npos) << r.err;
}

TEST(SweepCli, VariedKeyIsDrawnPerRunAndTheOutputIndependentOfJobs) {
  const std::vector<std::string> base = {
      "sweep", "--seeds", "4", "--vary", "exercise.clock.radius_m=0.10:0.14", "--json"};
  auto with_jobs = [&](const std::string& j) {
    std::vector<std::string> a = base;
    a.insert(a.end(), {"--jobs", j, "--", "ellipses", "--device", "cbm-motus"});
    return a;
  };
  const Cli r2 = run_cli(with_jobs("2"));
  ASSERT_EQ(r2.code, 0) << r2.err;
  const Cli r1 = run_cli(with_jobs("1"));
  ASSERT_EQ(r1.code, 0) << r1.err;
  EXPECT_EQ(r1.out, r2.out);  // results in seed order whatever the number of workers
  const json a = parse_object(r2.out);
  EXPECT_EQ(a["varied"]["exercise.clock.radius_m"], json::array({0.10, 0.14}));
  // P2 lies at (0, radius): its y is each run's drawn radius.
  std::vector<double> drawn;
  for (uint64_t s = 1; s <= 4; ++s)
    drawn.push_back(draw_vary(s, {"exercise.clock.radius_m", 0.10, 0.14, false}));
  const Summary want = summarize(drawn);
  const auto& y = a["metrics"]["points.1.y"];
  EXPECT_NEAR(y["min"].get<double>(), want.min, 1e-15);
  EXPECT_NEAR(y["max"].get<double>(), want.max, 1e-15);
  EXPECT_NEAR(y["median"].get<double>(), want.median, 1e-15);
  EXPECT_NEAR(y["p95"].get<double>(), want.p95, 1e-15);
  EXPECT_LT(y["min"].get<double>(), y["max"].get<double>());
  EXPECT_GE(y["min"].get<double>(), 0.10);
  EXPECT_LE(y["max"].get<double>(), 0.14);
}

TEST(SweepCli, TwoWordSubcommandAndFirstSeed) {
  const Cli r = run_cli({"sweep", "--seeds", "2", "--first-seed", "5", "--json", "--", "identify",
                         "friction", "--device", "cbm-motus"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json a = parse_object(r.out);
  EXPECT_EQ(a["experiment"], "identify friction");
  EXPECT_EQ(a["first_seed"], 5);
  EXPECT_EQ(a["last_seed"], 6);
  EXPECT_TRUE(a["failures"].empty()) << a["failures"].dump();
  EXPECT_TRUE(a["metrics"].contains("static_n.0")) << a["metrics"].dump();
  EXPECT_TRUE(a["metrics"].contains("truth.static_n.1"));
}

TEST(SweepCli, FailedRunsAreFailureEntriesAndTheTableShowsUnits) {
  // A clock radius of more than the 0.25 m workspace stops the run (safety, exit 1); 0.1 m runs.
  // Seeds 1..4 draw 0.30, 0.33, 0.21 and 0.14 m in [0.10, 0.50].
  const Cli r =
      run_cli({"sweep", "--seeds", "4", "--jobs", "2", "--vary",
               "exercise.clock.radius_m=0.10:0.50", "--", "clock", "--device", "cbm-motus"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("metric"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("median"), std::string::npos);
  EXPECT_NE(r.out.find("p95"), std::string::npos);
  EXPECT_NE(r.out.find("mean_error_m"), std::string::npos);
  EXPECT_NE(r.out.find(" m "), std::string::npos);  // the unit column
  EXPECT_NE(r.out.find("failures ("), std::string::npos);
  EXPECT_NE(r.out.find("seed 1: exit 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("safety stop"), std::string::npos);
  EXPECT_NE(r.err.find("sweep: 4/4 done"), std::string::npos) << r.err;
}

TEST(SweepCli, BadInputExits2NamingTheOption) {
  TempDir tmp;
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--seeds", "0", "--", "ellipses"}, "--seeds"},
      {{"--seeds", "-3", "--", "ellipses"}, "--seeds"},
      {{"--seeds", "100001", "--", "ellipses"}, "--seeds"},
      {{"--seeds", "10001", "--", "ellipses"}, "--seeds"},
      {{"--seeds", "2.5", "--", "ellipses"}, "--seeds"},
      {{"--", "ellipses"}, "--seeds"},
      {{"--seeds", "3", "--jobs", "0", "--", "ellipses"}, "--jobs"},
      {{"--seeds", "3", "--first-seed", "-1", "--", "ellipses"}, "--first-seed"},
      {{"--seeds", "3", "--first-seed", "18446744073709551615", "--", "ellipses"}, "--first-seed"},
      {{"--seeds", "3", "--timeout-s", "0", "--", "ellipses"}, "--timeout-s"},
      {{"--seeds", "3", "--vary", "exercise.clock.radius_m", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "exercise.clock.radius_m=0.1", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "exercise.clock.radius_m=0.2:0.1", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "exercise.clock.radius_m=nan:0.1", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "exercise.clock.radius_m=0.1:inf", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "plant.friction.coulomb=1:2", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--vary", "no.such=1:2", "--", "ellipses"}, "--vary"},
      {{"--seeds", "3", "--"}, "--"},
      {{"--seeds", "3"}, "--"},
      {{"--seeds", "3", "ellipses"}, "--"},
      {{"--seeds", "3", "--", "bogus"}, "bogus"},
      {{"--seeds", "3", "--", "devices"}, "devices"},
      {{"--seeds", "3", "--", "identify"}, "identify"},
      {{"--seeds", "3", "--", "sweep", "--seeds", "2"}, "sweep"},
      {{"--seeds", "3", "--", "ellipses", "--seed", "4"}, "--seed"},
      {{"--seeds", "3", "--", "ellipses", "--out", (tmp.path() / "o").string()}, "--out"},
      {{"--collect", (tmp.path() / "missing").string()}, "--collect"},
      {{"--collect", tmp.path().string()}, "--collect"},
      {{"--seeds", "3", "--emit-jobs", (tmp.path() / "no" / "jobs.txt").string(), "--", "ellipses"},
       "--emit-jobs"},
  };
  for (const auto& [args, name] : cases) {
    std::vector<std::string> argv{"sweep"};
    argv.insert(argv.end(), args.begin(), args.end());
    const Cli r = run_cli(argv);
    std::string shown;
    for (const auto& a : args) shown += a + " ";
    EXPECT_EQ(r.code, 2) << shown << "\n" << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << shown << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << shown;
  }
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

TEST(SweepCli, OptionsTheExperimentRefusesAreRefusedBeforeAnyRunOrJobLine) {
  // The experiment's own rules decide (checked by the run's --validate-only), in process and
  // for --emit-jobs, before anything runs or is written.
  TempDir tmp;
  const std::string jobs = (tmp.path() / "jobs.txt").string();
  for (const auto& [bad, name] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"clock", "--kp", "nan"}, "--kp"},
           {{"clock", "--device", "/nonexistent"}, "/nonexistent"},
           {{"clock", "--set", "controller.kp=[1,2,3]"}, "controller.kp"}}) {
    for (const bool emit : {true, false}) {
      std::vector<std::string> argv{"sweep", "--seeds", "3", "--json"};
      if (emit) argv.insert(argv.end(), {"--emit-jobs", jobs});
      argv.push_back("--");
      argv.insert(argv.end(), bad.begin(), bad.end());
      const Cli r = run_cli(argv);
      EXPECT_EQ(r.code, 2) << name << "\n" << r.err;
      EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("refuses its options (seed 1)"), std::string::npos) << r.err;
      EXPECT_EQ(r.err.find("done,"), std::string::npos) << "a run started:\n" << r.err;
      EXPECT_TRUE(r.out.empty());
    }
  }
  EXPECT_TRUE(fs::is_empty(tmp.path()));
  // The same options that pass the check run (the check refuses nothing good).
  const Cli ok = run_cli(
      {"sweep", "--seeds", "1", "--json", "--emit-jobs", jobs, "--", "clock", "--kp", "500"});
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(fs::is_regular_file(jobs));
  // reproduce writes its own folder: refused.
  const Cli rep = run_cli({"sweep", "--seeds", "2", "--", "reproduce"});
  EXPECT_EQ(rep.code, 2);
  EXPECT_NE(rep.err.find("cannot run reproduce"), std::string::npos) << rep.err;
}

TEST(SweepCli, ValidateOnlyStopsEveryExperimentBeforeItRuns) {
  // Every experiment a sweep can run stops at --validate-only without printing or writing: the
  // list is the one the sweep gives for a subcommand that is not an experiment.
  const Cli list = run_cli({"sweep", "--seeds", "1", "--", "devices"});
  const std::string marker = "the experiments are: ";
  const size_t at = list.err.find(marker);
  ASSERT_NE(at, std::string::npos) << list.err;
  std::string names = list.err.substr(at + marker.size());
  names = names.substr(0, names.find_first_of("\n"));
  std::vector<std::vector<std::string>> experiments;
  std::istringstream in(names);
  for (std::string e; std::getline(in, e, ',');) {
    std::istringstream w(e);
    std::vector<std::string> words;
    for (std::string x; w >> x;) words.push_back(x);
    experiments.push_back(words);
  }
  ASSERT_GE(experiments.size(), 15u) << names;
  TempDir tmp;
  for (auto args : experiments) {
    const std::string name = args[0] + (args.size() > 1 ? " " + args[1] : "");
    args.insert(args.end(), {"--validate-only", "--json", "--db", (tmp.path() / "s.db").string()});
    const Cli r = run_cli(args);
    // Each on its default device, whose options are good: exit 0, nothing printed.
    EXPECT_EQ(r.code, 0) << name << "\n" << r.err;
    EXPECT_EQ(r.out, "") << name << " ran instead of stopping";
    EXPECT_EQ(r.err, "") << name;
  }
  EXPECT_TRUE(fs::is_empty(tmp.path())) << "a check opened the session database";
}

TEST(SweepCli, EveryRunFailingIsAnError) {
  // Options every run refuses: exit 2 with the child's reason; a run-time failure: exit 1.
  const Cli u = run_cli({"sweep", "--seeds", "2", "--json", "--", "clock", "--device", "tti-exo"});
  EXPECT_EQ(u.code, 2) << u.err;
  EXPECT_TRUE(u.out.empty());
  EXPECT_NE(u.err.find("tti-exo"), std::string::npos) << u.err;
  const Cli t = run_cli({"sweep", "--seeds", "2", "--json", "--timeout-s", "0.01", "--", "clock"});
  EXPECT_EQ(t.code, 1) << t.err;
  EXPECT_TRUE(t.out.empty());
  EXPECT_NE(t.err.find("timed out"), std::string::npos) << t.err;
}

// --- emitted jobs and --collect
// --------------------------------------------------------------------

/// The sweep of these tests: two successes and two safety stops (see above).
const std::vector<std::string> kStudy = {"--seeds", "4", "--vary",
                                         "exercise.clock.radius_m=0.10:0.50"};
const std::vector<std::string> kStudyCommand = {"--", "clock", "--device", "cbm-motus"};

std::vector<std::string> study(std::vector<std::string> middle) {
  std::vector<std::string> a{"sweep"};
  a.insert(a.end(), kStudy.begin(), kStudy.end());
  a.insert(a.end(), middle.begin(), middle.end());
  a.insert(a.end(), kStudyCommand.begin(), kStudyCommand.end());
  return a;
}

/// Emits the study's jobs to `jobs` (results in `jobs`.results), checks every line, returns them.
std::vector<std::string> emit_study(const fs::path& jobs) {
  const Cli e = run_cli(study({"--json", "--emit-jobs", jobs.string()}));
  EXPECT_EQ(e.code, 0) << e.err;
  const json info = parse_object(e.out);
  const fs::path results = jobs.string() + ".results";
  EXPECT_EQ(info["results"], results.string());
  EXPECT_EQ(info["runs"], 4);
  EXPECT_TRUE(fs::is_regular_file(results / "sweep.json"));
  const auto lines = read_lines(jobs);
  EXPECT_EQ(lines.size(), 4u);
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto words = parse_posix_words(lines[i]);
    // rehab sweep --run-job STEM --timeout-s T -- clock --device cbm-motus --seed S --json --set..
    EXPECT_GE(words.size(), 15u) << lines[i];
    if (words.size() < 15) continue;
    EXPECT_EQ(fs::canonical(words[0]), fs::canonical(kCli));
    EXPECT_EQ(words[2], "--run-job");
    EXPECT_EQ(words[3], job_stem(results.string(), i + 1));
    const std::vector<std::string> tail(words.begin() + 6, words.end());
    const std::string set =
        "exercise.clock.radius_m=" + format_number(draw_vary(i + 1, parse_vary(kStudy[3])));
    EXPECT_EQ(tail, (std::vector<std::string>{"--", "clock", "--device", "cbm-motus", "--seed",
                                              std::to_string(i + 1), "--json", "--set", set}));
  }
  return lines;
}

void expect_same_as_in_process(const fs::path& results, const json& in_process) {
  const Cli c = run_cli({"sweep", "--collect", results.string(), "--json"});
  ASSERT_EQ(c.code, 0) << c.err;
  const json collected = parse_object(c.out);
  EXPECT_EQ(collected["metrics"], in_process["metrics"]);
  EXPECT_EQ(collected["failures"], in_process["failures"]);
  EXPECT_EQ(collected, in_process);             // the whole object, key for key
  EXPECT_GT(collected["failures"].size(), 0u);  // failures are collected too
  EXPECT_GT(collected["succeeded"].get<int>(), 0);
  // The readable form as well.
  const Cli t = run_cli({"sweep", "--collect", results.string()});
  EXPECT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("mean_error_m"), std::string::npos);
}

json in_process_study() {
  const Cli r = run_cli(study({"--json", "--jobs", "2"}));
  EXPECT_EQ(r.code, 0) << r.err;
  return parse_object(r.out);
}

TEST(SweepEmit, GnuParallelThenCollectGivesTheInProcessMetrics) {
  const std::string parallel = find_on_path("parallel");
  if (parallel.empty()) GTEST_SKIP() << "GNU parallel is not installed (Debian package parallel)";
  TempDir tmp;
  const fs::path jobs = tmp.path() / "study jobs.txt";  // a space: the lines must quote it
  const auto lines = emit_study(jobs);
  ASSERT_EQ(lines.size(), 4u);
  ProcessOptions opt;
  opt.timeout_s = kTimeoutS;
  opt.working_dir = tmp.path().string();
  const ProcessResult p =
      run_process({parallel, "--will-cite", "--jobs", "2", "--arg-file", jobs.string()}, opt);
  ASSERT_TRUE(p.started) << p.error;
  ASSERT_EQ(p.exit_code, 0) << p.err;
  expect_same_as_in_process(jobs.string() + ".results", in_process_study());
}

TEST(SweepEmit, LinesRunOneByOneThenCollectGiveTheInProcessMetrics) {
  TempDir tmp;
  const fs::path jobs = tmp.path() / "jobs.txt";
  const auto lines = emit_study(jobs);
  ASSERT_EQ(lines.size(), 4u);
  ProcessOptions opt;
  opt.timeout_s = kTimeoutS;
  // Seed 3 never runs: a job that did not run is a failure of the collected sweep.
  for (size_t i = 0; i < lines.size(); ++i) {
    if (i == 2) continue;
    const ProcessResult p = run_process(parse_posix_words(lines[i]), opt);
    ASSERT_TRUE(p.started) << p.error;
    EXPECT_EQ(p.exit_code, 0) << p.err;  // the job recorded its run, whatever the run's outcome
  }
  const fs::path results = jobs.string() + ".results";
  const Cli c = run_cli({"sweep", "--collect", results.string(), "--json"});
  ASSERT_EQ(c.code, 0) << c.err;
  const json partial = parse_object(c.out);
  bool found = false;
  for (const auto& f : partial["failures"])
    if (f["seed"] == 3) {
      found = true;
      EXPECT_EQ(f["exit"], -1);
      EXPECT_NE(f["reason"].get<std::string>().find("seed-3.exit"), std::string::npos);
    }
  EXPECT_TRUE(found) << partial["failures"].dump();
  const ProcessResult p = run_process(parse_posix_words(lines[2]), opt);
  ASSERT_EQ(p.exit_code, 0) << p.err;
  expect_same_as_in_process(results, in_process_study());
  // The results folder of an earlier sweep is not reused.
  const Cli again = run_cli(study({"--emit-jobs", jobs.string()}));
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.err.find("--emit-jobs"), std::string::npos) << again.err;
  const Cli other = run_cli(study({"--emit-jobs", jobs.string(), "--results", results.string()}));
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.err.find("--results"), std::string::npos) << other.err;
}

}  // namespace
