// `rehab sweep`: any experiment subcommand over many seeds (each seed a different drawn unit and
// subject), a child `rehab` process per run, J at once; prints the distribution of every numeric
// field of the experiment's JSON and the failures (docs/SWEEP.md). `--emit-jobs` writes the runs
// as shell command lines for GNU parallel or a Slurm array instead, and `--collect` aggregates
// what they left, the same way. The library part is rehab/io/sweep.hpp.
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/sweep.hpp"

namespace fs = std::filesystem;

namespace rehab::cli {
namespace {

struct SweepOptions {
  std::optional<uint64_t> seeds;
  uint64_t first_seed = 1;
  std::optional<int> jobs;
  std::vector<std::string> vary;
  bool json = false;
  std::optional<double> timeout_s;
  std::string emit_jobs;
  std::string results;
  std::string collect;
  std::string run_job;
  std::vector<std::string> command;
};

std::string shown(const std::string& s) {
  return s.size() <= 60 ? "'" + s + "'" : "'" + s.substr(0, 40) + "...'";
}

const CLI::App* find_sub(const CLI::App& app, const std::string& name) {
  for (const auto* s : app.get_subcommands([](const CLI::App*) { return true; }))
    if (s->get_name() == name) return s;
  return nullptr;
}

bool is_experiment(const CLI::App* s) {
  return s->get_option_no_throw("--seed") && s->get_option_no_throw("--json");
}

/// The subcommands a sweep can run: those with --seed and --json, one or two words.
std::string experiment_list(const CLI::App& root) {
  std::string list;
  for (const auto* s : root.get_subcommands([](const CLI::App*) { return true; })) {
    if (s->get_name() == "sweep" || s->get_name() == "reproduce") continue;
    if (is_experiment(s)) list += (list.empty() ? "" : ", ") + s->get_name();
    for (const auto* t : s->get_subcommands([](const CLI::App*) { return true; }))
      if (is_experiment(t))
        list += (list.empty() ? "" : ", ") + s->get_name() + " " + t->get_name();
  }
  return list;
}

/// The experiment's words at the start of `command` (one, or two for `identify friction`).
/// Throws ConfigError naming `--` for anything that is not an experiment subcommand.
std::vector<std::string> experiment_words(const CLI::App& root,
                                          const std::vector<std::string>& command) {
  if (command.empty())
    throw ConfigError("--", "",
                      "nothing after --: give the experiment to sweep, e.g. "
                      "`rehab sweep --seeds 10 -- clock --device cbm-motus`");
  const std::string& w0 = command[0];
  const std::string hint = "; the experiments are: " + experiment_list(root);
  if (w0 == "sweep") throw ConfigError("--", "", "a sweep cannot run a sweep" + hint);
  // reproduce writes its own --out folder (every run of a sweep would write the same one) and
  // already runs its headline experiments over many units itself.
  if (w0 == "reproduce")
    throw ConfigError("--", "",
                      "a sweep cannot run reproduce: it writes an output folder and runs its "
                      "experiments over many units itself (`rehab reproduce --units N`)" +
                          hint);
  const CLI::App* sub = find_sub(root, w0);
  if (!sub) throw ConfigError("--", "", "unknown subcommand " + shown(w0) + hint);
  std::vector<std::string> words{w0};
  const CLI::App* leaf = sub;
  const auto nested = sub->get_subcommands([](const CLI::App*) { return true; });
  if (!nested.empty()) {
    const CLI::App* second = command.size() > 1 ? find_sub(*sub, command[1]) : nullptr;
    if (second) {
      words.push_back(command[1]);
      leaf = second;
    } else if (sub->get_require_subcommand_min() > 0) {
      throw ConfigError("--", "", "'" + w0 + "' needs one of its subcommands" + hint);
    }
  }
  if (!is_experiment(leaf))
    throw ConfigError(
        "--", "",
        "'" + words.back() + "' is not an experiment (it has no --seed and --json)" + hint);
  return words;
}

/// Options the sweep itself sets, or that N runs cannot share.
void check_passthrough(const std::vector<std::string>& command) {
  for (const auto& a : command) {
    if (a == "--seed" || a.rfind("--seed=", 0) == 0)
      throw ConfigError("--seed", "",
                        "the sweep sets each run's seed; use --first-seed S and --seeds N "
                        "(before --)");
    if (a == "--out" || a.rfind("--out=", 0) == 0)
      throw ConfigError("--out", "",
                        "every run of a sweep would write the same folder; a sweep keeps the JSON "
                        "results only");
    if (a == "--") throw ConfigError("--", "", "only one -- (before the experiment)");
  }
}

/// Exit status when nothing succeeded: 2 if every run refused its options (bad usage after --,
/// the same for all), else 1. The JSON is not printed then: stdout holds a JSON object only on
/// success, as for every subcommand.
void fail_if_none_succeeded(const nlohmann::ordered_json& agg) {
  const auto& f = agg["failures"];
  if (agg["succeeded"].get<size_t>() > 0 || f.empty()) return;
  std::cerr << io::format_table(agg);
  const std::string first = "seed " + std::to_string(f[0]["seed"].get<uint64_t>()) + ": " +
                            f[0]["reason"].get<std::string>();
  const bool usage = std::all_of(f.begin(), f.end(), [](const auto& x) { return x["exit"] == 2; });
  if (usage) throw ConfigError("--", "", "every run refused its options (exit 2); " + first);
  throw RunFailure("sweep: every run failed (" + std::to_string(f.size()) + " of " +
                   std::to_string(f.size()) + "); " + first);
}

void print_result(const nlohmann::ordered_json& agg, bool json) {
  fail_if_none_succeeded(agg);
  if (json) {
    print_json(agg);
    return;
  }
  std::cout << io::format_table(agg);
  std::cout.flush();
  if (!std::cout) throw RunFailure("cannot write to standard output");
}

/// The progress line on stderr: rewritten in place on a terminal, else a line every 10 % and at
/// the end (so a log file gets about ten lines whatever N is).
class Progress {
 public:
  explicit Progress(size_t total) : total_(total), tty_(::isatty(2) == 1) {}
  void finished(bool failed) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    failed_ += failed ? 1 : 0;
    const size_t decile = done_ * 10 / total_;
    if (tty_ || decile != last_decile_ || done_ == total_) {
      last_decile_ = decile;
      std::cerr << (tty_ ? "\r" : "") << "sweep: " << done_ << "/" << total_ << " done, " << failed_
                << " failed" << (tty_ && done_ < total_ ? "" : "\n") << std::flush;
    }
  }

 private:
  std::mutex mutex_;
  size_t total_, done_ = 0, failed_ = 0, last_decile_ = 0;
  bool tty_;
};

/// The last line of a child's refusal, without CLI11's closing hint ("Run with --help for more
/// information.", after a bad option's own line) and the child's "rehab: configuration error: "
/// (the sweep adds its own).
std::string child_reason(io::RunOutcome r) {
  const std::string hint = "Run with --help for more information.";
  for (size_t p = r.err.find(hint); p != std::string::npos; p = r.err.find(hint, p))
    r.err.erase(p, hint.size());
  std::string reason = io::failure_reason(r);
  for (const std::string prefix : {"rehab: configuration error: ", "rehab: "})
    if (reason.rfind(prefix, 0) == 0) return reason.substr(prefix.size());
  return reason;
}

/// Checks the first run's command line as the run itself does, before any run starts or any job
/// line is written: the same binary with the same arguments and its hidden --validate-only, which
/// stops where the run would begin (common.hpp ValidatedOnly). The experiment's own rules (its
/// option ranges, the device, the --set overrides, its features) decide; none is repeated here.
void check_runs_options(const std::string& exe, const io::SweepJob& first) {
  // Generous: a check loads the device model and nothing more (well under a second).
  constexpr double kCheckTimeoutS = 120.0;
  io::SweepJob check = first;
  // After the sweep's own --seed/--json/--set words, so it is never taken as an option's value.
  check.args.push_back("--validate-only");
  const io::RunOutcome r = io::run_job(exe, check, kCheckTimeoutS);
  if (r.started && !r.timed_out && r.signal == 0 && r.exit_code == 0 && r.out.empty()) return;
  if (r.started && !r.timed_out && r.signal == 0 && r.exit_code == 2)
    throw ConfigError("--", "",
                      "the experiment refuses its options (seed " + std::to_string(first.seed) +
                          "): " + child_reason(r));
  if (r.started && r.exit_code == 0)
    throw RunFailure(
        "sweep: the experiment ran instead of only checking its options "
        "(--validate-only); nothing was run or written");
  throw RunFailure("sweep: checking the experiment's options failed (exit " +
                   std::to_string(io::reported_exit(r)) + "): " + child_reason(r));
}

std::vector<io::RunOutcome> run_all(const std::string& exe, const std::vector<io::SweepJob>& jobs,
                                    int n_workers, double timeout_s) {
  Progress progress(jobs.size());
  return io::run_jobs(exe, jobs, n_workers, timeout_s, [&](const io::RunOutcome& o) {
    progress.finished(!io::failure_reason(o).empty());
  });
}

void emit_jobs(const SweepOptions& o, const io::SweepPlan& plan,
               const std::vector<io::SweepJob>& jobs, const std::string& exe) {
  std::error_code ec;
  const fs::path file = fs::absolute(o.emit_jobs, ec);
  if (ec || o.emit_jobs.empty() || fs::is_directory(file, ec))
    throw ConfigError("--emit-jobs", "", shown(o.emit_jobs) + " is not a file name");
  if (!fs::is_directory(file.parent_path(), ec))
    throw ConfigError("--emit-jobs", "", "the folder of " + shown(o.emit_jobs) + " does not exist");
  const std::string res_opt = o.results.empty() ? "--emit-jobs" : "--results";
  const fs::path dir = fs::absolute(o.results.empty() ? file.string() + ".results" : o.results, ec)
                           .lexically_normal();
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw ConfigError(res_opt, "", shown(dir.string()) + " exists and is not a folder");
    if (!fs::is_empty(dir, ec))
      throw ConfigError(res_opt, "",
                        "the results folder " + shown(dir.string()) +
                            " already holds files (of an earlier sweep?); give a new or empty "
                            "folder with --results DIR");
  }
  // One job per line: a newline inside an argument would split a job in two.
  for (const auto& a : plan.command)
    if (a.find_first_of("\n\r") != std::string::npos)
      throw ConfigError("--emit-jobs", "", "an argument after -- holds a line break");
  if ((dir.string() + exe).find_first_of("\n\r") != std::string::npos)
    throw ConfigError(res_opt, "", "the path holds a line break");
  // --collect reads the manifest with the record limits: a plan it would refuse is not written.
  const std::string manifest = io::plan_manifest(plan, jobs).dump(2) + "\n";
  if (manifest.size() > io::kMaxSweepRecordBytes)
    throw ConfigError("--emit-jobs", "",
                      "the plan (sweep.json) would be larger than " +
                          std::to_string(io::kMaxSweepRecordBytes) +
                          " bytes, the --collect limit: fewer --seeds or a shorter command");
  fs::create_directories(dir, ec);
  if (ec)
    throw ConfigError(res_opt, "", "cannot create " + shown(dir.string()) + ": " + ec.message());
  io::write_file_atomic((dir / "sweep.json").string(), manifest);
  std::string lines;
  for (const auto& j : jobs) {
    std::vector<std::string> words{exe,           "sweep",
                                   "--run-job",   io::job_stem(dir.string(), j.seed),
                                   "--timeout-s", io::format_number(plan.timeout_s),
                                   "--"};
    words.insert(words.end(), j.args.begin(), j.args.end());
    lines += io::shell_join(words) + "\n";
  }
  io::write_file_atomic(file.string(), lines);
  const std::vector<std::string> collect{exe, "sweep", "--collect", dir.string()};
  if (o.json) {
    print_json({{"jobs_file", file.string()},
                {"results", dir.string()},
                {"runs", jobs.size()},
                {"collect", io::shell_join(collect)}});
    return;
  }
  std::cout << "sweep: wrote " << jobs.size() << " job lines to " << file.string()
            << "\nrun them, e.g.\n  parallel --will-cite < " << io::shell_quote(file.string())
            << "\nor as a Slurm array (--array=1-" << jobs.size() << "):\n  sh -c \"$(sed -n "
            << "\"${SLURM_ARRAY_TASK_ID}p\" " << io::shell_quote(file.string())
            << ")\"\nthen collect:\n  " << io::shell_join(collect) << "\n";
}

/// `--run-job STEM -- ARGS`: one emitted job. Runs this binary with ARGS, records its stdout,
/// stderr and exit status under STEM and exits 0 once recorded (the run's own outcome is the
/// record's, reported by --collect).
void run_one_job(const SweepOptions& o, const std::string& exe) {
  const fs::path stem(o.run_job);
  std::error_code ec;
  if (!fs::is_directory(stem.parent_path().empty() ? "." : stem.parent_path(), ec))
    throw ConfigError("--run-job", "", "the folder of " + shown(o.run_job) + " does not exist");
  io::SweepJob job;
  job.args = o.command;
  const double timeout = o.timeout_s.value_or(io::kDefaultSweepTimeoutS);
  const io::RunOutcome r = io::run_job(exe, job, timeout);
  io::write_job_record(o.run_job, r);
  const std::string reason = io::failure_reason(r);
  if (!reason.empty())
    std::cerr << "sweep job " << stem.filename().string() << ": exit " << io::reported_exit(r)
              << ": " << reason << std::endl;
}

void run_sweep(const CLI::App& root, const SweepOptions& o, bool dashdash) {
  const std::string exe = core::rehab_executable();
  if (!o.collect.empty()) {
    if (o.seeds || !o.command.empty() || !o.vary.empty() || !o.emit_jobs.empty() ||
        !o.run_job.empty())
      throw ConfigError("--collect", "",
                        "takes only --json: the plan is in the results folder's sweep.json");
    print_result(io::collect(o.collect), o.json);
    return;
  }
  if (!o.command.empty() && !dashdash)
    throw ConfigError(
        "--", "",
        "put the experiment after --, e.g. `rehab sweep --seeds 10 -- " + o.command[0] + " ...`");
  const std::vector<std::string> words = experiment_words(root, o.command);
  if (!o.run_job.empty()) {
    run_one_job(o, exe);
    return;
  }
  if (!o.seeds)
    throw ConfigError(
        "--seeds", "",
        "required: the number of runs (1 to " + std::to_string(io::kMaxSweepSeeds) + ")");
  check_passthrough(o.command);
  io::SweepPlan plan;
  plan.experiment = words;
  plan.command = o.command;
  plan.runs = *o.seeds;
  plan.first_seed = o.first_seed;
  if (plan.first_seed > UINT64_MAX - (plan.runs - 1))
    throw ConfigError("--first-seed", "", "the last seed would exceed 18446744073709551615");
  plan.timeout_s = o.timeout_s.value_or(io::kDefaultSweepTimeoutS);
  for (const auto& v : o.vary) {
    plan.vary.push_back(io::parse_vary(v));
    for (size_t k = 0; k + 1 < plan.vary.size(); ++k)
      if (plan.vary[k].key == plan.vary.back().key)
        throw ConfigError("--vary " + plan.vary.back().key, "", "given twice");
  }
  const std::vector<io::SweepJob> jobs = io::make_jobs(plan);
  if (o.emit_jobs.empty() && !o.results.empty())
    throw ConfigError("--results", "", "goes with --emit-jobs");
  check_runs_options(exe, jobs.front());
  if (!o.emit_jobs.empty()) {
    emit_jobs(o, plan, jobs, exe);
    return;
  }
  const unsigned cores = std::thread::hardware_concurrency();
  const int workers = o.jobs.value_or(cores > 0 ? static_cast<int>(cores) : 1);
  const auto outcomes = run_all(exe, jobs, workers, plan.timeout_s);
  print_result(io::aggregate(plan, jobs, outcomes), o.json);
}

}  // namespace

void register_sweep(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "sweep",
      "run an experiment over many seeds (a process per run, all cores) and print the "
      "distribution (median, p95, min, max) of every numeric field of its JSON, and the failures "
      "(docs/SWEEP.md). Example: rehab sweep --seeds 50 --json -- clock --device cbm-motus");
  auto o = std::make_shared<SweepOptions>();
  sub->add_option_function<std::string>(
         "--seeds",
         [o](const std::string& s) { o->seeds = parse_whole("--seeds", s, 1, io::kMaxSweepSeeds); },
         "number of runs N, 1 to " + std::to_string(io::kMaxSweepSeeds) + " (seeds S .. S+N-1)")
      ->type_name("N");
  sub->add_option_function<std::string>(
         "--first-seed",
         [o](const std::string& s) {
           o->first_seed = parse_whole("--first-seed", s, 0, UINT64_MAX);
         },
         "first seed S (default 1)")
      ->type_name("S");
  sub->add_option_function<std::string>(
         "--jobs",
         [o](const std::string& s) {
           o->jobs = static_cast<int>(parse_whole("--jobs", s, 1, io::kMaxSweepJobs));
         },
         "runs at once, 1 to " + std::to_string(io::kMaxSweepJobs) +
             " (default: the number of cores)")
      ->type_name("J");
  sub->add_option("--vary", o->vary,
                  "draw a scalar --set key uniformly in [LO, HI] for each run, from the run's "
                  "seed and the key (repeatable), e.g. --vary exercise.clock.radius_m=0.10:0.14")
      ->type_name("KEY=LO:HI")
      // One value per --vary: a list option would otherwise swallow the `--` that follows it.
      ->allow_extra_args(false);
  add_number(sub, "--timeout-s", o->timeout_s,
             "kill a run after this long and record it as a failure (default 3600)",
             io::kMinSweepTimeoutS, io::kMaxSweepTimeoutS);
  sub->add_flag("--json", o->json, "print exactly one JSON object on stdout");
  sub->add_option("--emit-jobs", o->emit_jobs,
                  "write one shell command line per run to FILE instead of running (for GNU "
                  "parallel or a Slurm array); each leaves its result in the results folder")
      ->type_name("FILE");
  sub->add_option("--results", o->results,
                  "results folder of --emit-jobs (default FILE.results); must be new or empty")
      ->type_name("DIR");
  sub->add_option("--collect", o->collect,
                  "aggregate the results folder of --emit-jobs jobs like a sweep")
      ->type_name("DIR");
  // Used by the emitted lines only.
  sub->add_option(
         "--run-job", o->run_job,
         "(used by emitted job lines) run the command after -- and record it as STEM.json, "
         "STEM.err, STEM.exit")
      ->type_name("STEM")
      ->group("");
  sub->add_option("command", o->command, "the experiment and its options, after --")
      ->expected(1, -1);
  sub->callback([o, sub, &app] {
    // CLI11 keeps the `--` among the remaining arguments: it tells an explicit `--` from a
    // positional given without one.
    const auto rem = sub->remaining();
    const bool dashdash = std::find(rem.begin(), rem.end(), "--") != rem.end();
    run_sweep(app, *o, dashdash);
  });
}

}  // namespace rehab::cli
