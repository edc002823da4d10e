#include "rehab/io/sweep.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/io/output.hpp"
#include "rehab/model/device_schema.hpp"

namespace fs = std::filesystem;

namespace rehab::io {
namespace {

constexpr const char* kManifestFormat = "rehab-sweep-1";

std::string shown(const std::string& s) {
  return s.size() <= 60 ? "'" + s + "'" : "'" + s.substr(0, 40) + "...'";
}

void flatten_into(const nlohmann::ordered_json& j, const std::string& path,
                  std::vector<Field>& out) {
  const auto join = [&](const std::string& part) {
    return path.empty() ? part : path + "." + part;
  };
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) flatten_into(it.value(), join(it.key()), out);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) flatten_into(j[i], join(std::to_string(i)), out);
  } else if (j.is_number()) {
    // Booleans are not numbers to nlohmann; nulls (a non-finite value in the child) are skipped.
    out.push_back({path, j.get<double>()});
  }
}

/// Strict finite number: the whole text must parse.
bool parse_double(const std::string& s, double& v) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s.front()))) return false;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0';
}

/// FNV-1a: a hash fixed by this code (std::hash is not), so a key draws the same stream on every
/// build and platform.
uint64_t key_hash(const std::string& key) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : key) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

/// Valid UTF-8 (invalid bytes become '?'), so that any stderr text can go into the JSON output.
std::string valid_utf8(const std::string& s) {
  std::string r;
  r.reserve(s.size());
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xE  ? 3
                 : (c >> 3) == 0x1E ? 4
                                    : 0;
    bool ok = len > 0 && i + len <= s.size();
    for (size_t k = 1; ok && k < len; ++k)
      ok = (static_cast<unsigned char>(s[i + k]) & 0xC0) == 0x80;
    if (ok && len == 2) ok = c >= 0xC2;  // no overlong forms
    if (ok && len == 3) {
      const auto c1 = static_cast<unsigned char>(s[i + 1]);
      ok = !(c == 0xE0 && c1 < 0xA0) && !(c == 0xED && c1 >= 0xA0);  // overlong, surrogates
    }
    if (ok && len == 4) {
      const auto c1 = static_cast<unsigned char>(s[i + 1]);
      ok = c <= 0xF4 && !(c == 0xF0 && c1 < 0x90) && !(c == 0xF4 && c1 >= 0x90);
    }
    if (ok) {
      r.append(s, i, len);
      i += len;
    } else {
      r += '?';
      ++i;
    }
  }
  return r;
}

std::string trim(const std::string& s) {
  const char* ws = " \t\r\n\v\f";
  const auto a = s.find_first_not_of(ws);
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(ws) - a + 1);
}

/// The last non-empty line of a child's stderr, trimmed and bounded. A '\r' counts as a line end
/// too, so that a progress line rewritten in place yields its last state.
std::string last_line(const std::string& err) {
  std::string last;
  size_t start = 0;
  while (start <= err.size()) {
    size_t end = err.find_first_of("\r\n", start);
    if (end == std::string::npos) end = err.size();
    std::string line = trim(err.substr(start, end - start));
    if (!line.empty()) last = std::move(line);
    start = end + 1;
  }
  if (last.size() > kMaxReasonChars) {
    last.resize(kMaxReasonChars - 3);
    // Do not cut a UTF-8 sequence in two.
    while (!last.empty() && (static_cast<unsigned char>(last.back()) & 0xC0) == 0x80)
      last.pop_back();
    if (!last.empty() && (static_cast<unsigned char>(last.back()) & 0x80)) last.pop_back();
    last += "...";
  }
  return valid_utf8(last);
}

/// A SAX handler for nlohmann's parser that builds nothing: it counts the nesting and the values
/// and stops the parse at the first limit exceeded, so that a crafted text (100 000 nested
/// brackets, millions of numbers) is refused before a tree is built or walked recursively.
class LimitCheck {
 public:
  using json = nlohmann::ordered_json;
  std::string exceeded;  ///< the limit that stopped the parse, else empty

  bool null() { return value(); }
  bool boolean(bool) { return value(); }
  bool number_integer(json::number_integer_t) { return value(); }
  bool number_unsigned(json::number_unsigned_t) { return value(); }
  bool number_float(json::number_float_t, const json::string_t&) { return value(); }
  bool string(json::string_t&) { return value(); }
  bool binary(json::binary_t&) { return value(); }
  bool start_object(size_t) {
    if (!open()) return false;
    keys_[static_cast<size_t>(depth_)] = 0;
    return true;
  }
  bool key(json::string_t&) {
    // A key belongs to the innermost container, an object.
    if (++keys_[static_cast<size_t>(depth_)] <= kMaxSweepRecordKeys) return true;
    exceeded =
        "holds an object of more than " + std::to_string(kMaxSweepRecordKeys) + " keys (limit)";
    return false;
  }
  bool end_object() { return close(); }
  bool start_array(size_t) { return open(); }
  bool end_array() { return close(); }
  bool parse_error(size_t, const std::string&, const nlohmann::detail::exception&) { return false; }

 private:
  bool value() {
    if (++values_ <= kMaxSweepRecordValues) return true;
    exceeded = "holds more than " + std::to_string(kMaxSweepRecordValues) + " values (limit)";
    return false;
  }
  bool open() {
    if (++depth_ <= kMaxSweepRecordDepth) return value();
    exceeded = "nested deeper than " + std::to_string(kMaxSweepRecordDepth) + " levels (limit)";
    return false;
  }
  bool close() {
    --depth_;
    return true;
  }
  int depth_ = 0;
  size_t values_ = 0;
  std::array<size_t, kMaxSweepRecordDepth + 1> keys_{};  ///< keys so far of the object per depth
};

/// lstat() of a file of a results folder: false when it does not exist; ConfigError naming it
/// when it is anything but a regular file. The link itself is examined, never its target: a
/// results folder holds only files that `rehab sweep` wrote there by rename, so a link is
/// someone else's doing (to /dev/zero, a fifo, another user's file) and is refused unopened.
bool results_file_exists(const fs::path& p) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) {
    if (errno == ENOENT) return false;
    throw ConfigError(p.string(), "", plain_errno_reason(errno));
  }
  if (S_ISLNK(st.st_mode))
    throw ConfigError(p.string(), "",
                      "is a symbolic link; a results folder holds only the regular files that "
                      "`rehab sweep` writes (copy the file itself in)");
  if (S_ISDIR(st.st_mode)) throw ConfigError(p.string(), "", "is a folder, not a file");
  if (!S_ISREG(st.st_mode))
    throw ConfigError(p.string(), "", "is not a regular file (a device, fifo or socket)");
  return true;
}

/// The text of an existing file of a results folder, size checked before it is read.
std::string read_results_file(const fs::path& p) {
  return core::read_text_file(p.string(), kMaxSweepRecordBytes);
}

std::string format_g(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace

// --- flattening and statistics -------------------------------------------------------------------

std::vector<Field> flatten_numeric(const nlohmann::ordered_json& j) {
  std::vector<Field> out;
  flatten_into(j, "", out);
  return out;
}

double quantile_sorted(const std::vector<double>& x, double p) {
  if (x.empty()) throw std::invalid_argument("quantile of no values");
  const double h = static_cast<double>(x.size() - 1) * std::clamp(p, 0.0, 1.0);
  const auto lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= x.size()) return x.back();
  return x[lo] + (h - static_cast<double>(lo)) * (x[lo + 1] - x[lo]);
}

Summary summarize(std::vector<double> values) {
  if (values.empty()) throw std::invalid_argument("summary of no values");
  std::sort(values.begin(), values.end());
  Summary s;
  s.n = values.size();
  s.median = quantile_sorted(values, 0.5);
  s.p95 = quantile_sorted(values, 0.95);
  s.min = values.front();
  s.max = values.back();
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  return s;
}

// --- --vary
// ---------------------------------------------------------------------------------------

VarySpec parse_vary(const std::string& text, bool check_schema) {
  const std::string opt = "--vary";
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(opt, "", "expected KEY=LO:HI, got " + shown(text));
  VarySpec v;
  v.key = text.substr(0, eq);
  const std::string range = text.substr(eq + 1);
  const auto colon = range.find(':');
  if (colon == std::string::npos)
    throw ConfigError(opt, "", "expected KEY=LO:HI (a ':' between the bounds), got " + shown(text));
  const std::string lo = range.substr(0, colon), hi = range.substr(colon + 1);
  const std::string label = opt + " " + v.key;
  if (!parse_double(lo, v.lo) || !parse_double(hi, v.hi))
    throw ConfigError(label, v.key, "LO and HI must be numbers, got " + shown(range));
  if (!std::isfinite(v.lo) || !std::isfinite(v.hi))
    throw ConfigError(label, v.key, "LO and HI must be finite, got " + shown(range));
  if (v.lo > v.hi) throw ConfigError(label, v.key, "LO must not exceed HI, got " + shown(range));
  if (!check_schema) return v;
  const auto& schema = model::device_schema();
  const core::KeySpec* spec = schema.find(v.key);
  if (!spec) {
    if (schema.is_table(v.key))
      throw ConfigError(label, v.key, "is a table of parameters; vary one of its keys");
    throw ConfigError(label, v.key, "unknown parameter (see `rehab params` and docs/CONFIG.md)");
  }
  if (spec->kind == core::ValueKind::kNumberList || spec->kind == core::ValueKind::kIntegerList)
    throw ConfigError(label, v.key,
                      "is a list (one entry per joint or axis); sweep varies scalar keys only "
                      "(set the list with --set after --)");
  if (spec->kind != core::ValueKind::kNumber && spec->kind != core::ValueKind::kInteger)
    throw ConfigError(label, v.key, "is not a number");
  v.integer = spec->kind == core::ValueKind::kInteger;
  if (v.integer && std::ceil(v.lo) > std::floor(v.hi))
    throw ConfigError(label, v.key, "is a whole number and [LO, HI] holds none");
  // The child checks the drawn value against the key's range; checking the bounds here refuses a
  // sweep whose every run would fail before it starts.
  if (!spec->range.contains(v.lo) || !spec->range.contains(v.hi))
    throw ConfigError(label, v.key, "LO and HI must lie in " + spec->range.describe());
  return v;
}

double draw_vary(uint64_t seed, const VarySpec& v) {
  core::RandomStream rng(seed, key_hash(v.key));
  const double u = rng.uniform();  // [0, 1)
  if (v.integer) {
    const double lo = std::ceil(v.lo), hi = std::floor(v.hi);
    return std::min(hi, lo + std::floor(u * (hi - lo + 1.0)));
  }
  return std::clamp(v.lo + u * (v.hi - v.lo), v.lo, v.hi);
}

std::string format_number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// --- jobs
// -----------------------------------------------------------------------------------------

std::string SweepPlan::experiment_name() const {
  std::string s;
  for (const auto& w : experiment) s += (s.empty() ? "" : " ") + w;
  return s;
}

std::vector<SweepJob> make_jobs(const SweepPlan& plan) {
  std::vector<SweepJob> jobs;
  jobs.reserve(plan.runs);
  const bool has_json =
      std::find(plan.command.begin(), plan.command.end(), "--json") != plan.command.end();
  for (uint64_t i = 0; i < plan.runs; ++i) {
    SweepJob job;
    job.seed = plan.first_seed + i;
    job.args = plan.command;
    job.args.push_back("--seed");
    job.args.push_back(std::to_string(job.seed));
    if (!has_json) job.args.push_back("--json");
    for (const auto& v : plan.vary) {
      const double x = draw_vary(job.seed, v);
      job.values.emplace_back(v.key, x);
      job.args.push_back("--set");
      job.args.push_back(v.key + "=" + format_number(x));
    }
    jobs.push_back(std::move(job));
  }
  return jobs;
}

// --- outcomes
// -------------------------------------------------------------------------------------

RunOutcome run_job(const std::string& exe, const SweepJob& job, double timeout_s) {
  std::vector<std::string> argv{exe};
  argv.insert(argv.end(), job.args.begin(), job.args.end());
  ProcessOptions opt;
  opt.timeout_s = timeout_s;
  ProcessResult r = run_process(argv, opt);
  RunOutcome o;
  o.seed = job.seed;
  o.started = r.started;
  o.exit_code = r.exit_code;
  o.signal = r.signal;
  o.timed_out = r.timed_out;
  o.timeout_s = timeout_s;
  o.out = std::move(r.out);
  o.err = std::move(r.err);
  o.error = std::move(r.error);
  return o;
}

std::vector<RunOutcome> run_jobs(const std::string& exe, const std::vector<SweepJob>& jobs,
                                 int workers, double timeout_s,
                                 const std::function<void(const RunOutcome&)>& on_finished) {
  std::vector<RunOutcome> outcomes(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex report;
  // Each worker writes only its own slots; the caller reads them in job order after the join.
  auto worker = [&] {
    for (size_t i = next++; i < jobs.size(); i = next++) {
      outcomes[i] = run_job(exe, jobs[i], timeout_s);
      if (on_finished) {
        std::lock_guard<std::mutex> lock(report);
        on_finished(outcomes[i]);
      }
    }
  };
  {
    std::vector<std::jthread> pool;
    const size_t n = std::min<size_t>(static_cast<size_t>(std::max(workers, 1)), jobs.size());
    for (size_t k = 0; k < n; ++k) pool.emplace_back(worker);
  }
  return outcomes;
}

int reported_exit(const RunOutcome& o) {
  if (!o.recorded || !o.started) return -1;
  if (o.signal != 0) return 128 + o.signal;
  return o.exit_code;
}

std::string failure_reason(const RunOutcome& o, nlohmann::ordered_json* result) {
  if (!o.recorded)
    return o.error.empty() ? "no record: the job did not run or did not finish (no seed-" +
                                 std::to_string(o.seed) + ".exit)"
                           : o.error;
  if (!o.started) return last_line("cannot start the run: " + o.error);
  if (o.timed_out)
    return "timed out after " + format_number(o.timeout_s) + " s and was killed (--timeout-s)";
  if (o.signal != 0 || o.exit_code != 0) {
    std::string line = last_line(o.err);
    if (!line.empty()) return line;
    if (o.signal != 0) return "killed by signal " + std::to_string(o.signal);
    return "exit " + std::to_string(o.exit_code) + " with nothing on stderr";
  }
  std::string limit;
  nlohmann::ordered_json j = parse_record_json(o.out, &limit);
  if (!limit.empty()) return "exit 0 but stdout " + limit;
  if (j.is_discarded() || !j.is_object()) return "exit 0 but stdout is not exactly one JSON object";
  if (result) *result = std::move(j);
  return "";
}

nlohmann::ordered_json parse_record_json(const std::string& text, std::string* limit) {
  using json = nlohmann::ordered_json;
  if (limit) limit->clear();
  if (text.size() > kMaxSweepRecordBytes) {
    if (limit) *limit = "is larger than " + std::to_string(kMaxSweepRecordBytes) + " bytes (limit)";
    return json(json::value_t::discarded);
  }
  LimitCheck check;
  if (!json::sax_parse(text, &check)) {
    if (limit) *limit = check.exceeded;
    return json(json::value_t::discarded);
  }
  // Within the limits and valid: nlohmann's parser (iterative) builds the tree.
  return json::parse(text, nullptr, /*allow_exceptions=*/false);
}

namespace {

/// The aggregation of a sweep, one outcome at a time (in job order), so that --collect holds one
/// record's texts at a time. The metrics are bounded in number (kMaxSweepMetrics) whatever the
/// records hold.
class Aggregation {
 public:
  using json = nlohmann::ordered_json;
  explicit Aggregation(const SweepPlan& plan) : plan_(plan) {}

  /// Counts the outcome of `job`. `source` names the record in an error (--collect), else empty.
  void add(const SweepJob* job, const RunOutcome& o, const std::string& source = "") {
    ++runs_;
    json result;
    const std::string reason = failure_reason(o, &result);
    if (!reason.empty()) {
      json f = {{"seed", o.seed}, {"exit", reported_exit(o)}, {"reason", reason}};
      if (o.timed_out) f["timed_out"] = true;
      if (job && !job->values.empty()) {
        json set = json::object();
        for (const auto& [k, x] : job->values) set[k] = x;
        f["set"] = std::move(set);
      }
      failures_.push_back(std::move(f));
      return;
    }
    ++succeeded_;
    for (auto& field : flatten_numeric(result)) {
      if (field.path.empty()) continue;
      auto it = index_.find(field.path);
      if (it == index_.end()) {
        if (metrics_.size() >= kMaxSweepMetrics)
          throw ConfigError(source.empty() ? "seed " + std::to_string(o.seed) : source, "",
                            "the runs' results hold more than " + std::to_string(kMaxSweepMetrics) +
                                " different numeric fields (limit)");
        it = index_.emplace(field.path, metrics_.size()).first;
        metrics_.push_back({field.path, {}});
      }
      metrics_[it->second].second.push_back(field.value);
    }
  }

  json result() const {
    json varied = json::object();
    for (const auto& v : plan_.vary) varied[v.key] = json::array({v.lo, v.hi});
    json m = json::object();
    for (const auto& [name, values] : metrics_) {
      const Summary s = summarize(values);
      m[name] = {{"median", s.median}, {"p95", s.p95},   {"min", s.min},
                 {"max", s.max},       {"mean", s.mean}, {"n", s.n}};
    }
    json command = json::array();
    for (const auto& a : plan_.command) command.push_back(valid_utf8(a));
    return {{"experiment", valid_utf8(plan_.experiment_name())},
            {"runs", runs_},
            {"succeeded", succeeded_},
            {"first_seed", plan_.first_seed},
            {"last_seed", plan_.first_seed + (plan_.runs ? plan_.runs - 1 : 0)},
            {"command", std::move(command)},
            {"varied", std::move(varied)},
            {"failures", failures_},
            {"metrics", std::move(m)}};
  }

 private:
  const SweepPlan& plan_;
  size_t runs_ = 0, succeeded_ = 0;
  json failures_ = json::array();  // in seed order
  // Metrics in order of first appearance (seed order), values in seed order.
  std::vector<std::pair<std::string, std::vector<double>>> metrics_;
  std::unordered_map<std::string, size_t> index_;
};

}  // namespace

nlohmann::ordered_json aggregate(const SweepPlan& plan, const std::vector<SweepJob>& jobs,
                                 const std::vector<RunOutcome>& outcomes) {
  Aggregation a(plan);
  for (size_t i = 0; i < outcomes.size(); ++i)
    a.add(i < jobs.size() ? &jobs[i] : nullptr, outcomes[i]);
  return a.result();
}

std::string unit_of(const std::string& metric) {
  // The last path segment that is not a list index carries the name.
  std::string name = metric;
  while (true) {
    const size_t dot = name.rfind('.');
    const std::string last = dot == std::string::npos ? name : name.substr(dot + 1);
    const bool index = !last.empty() && last.find_first_not_of("0123456789") == std::string::npos;
    if (!index || dot == std::string::npos) {
      name = last;
      break;
    }
    name.resize(dot);
  }
  // Compound suffixes before their parts ("n_per_m" before "m", "rad_s" before "s").
  static const std::vector<std::pair<std::string, std::string>> kSuffixes = {
      {"nms_per_rad", "N m s/rad"},
      {"nm_per_rad", "N m/rad"},
      {"ns_per_m", "N s/m"},
      {"n_per_m", "N/m"},
      {"nm_per_a", "N m/A"},
      {"n_per_a", "N/A"},
      {"rad_s", "rad/s"},
      {"deg_s", "deg/s"},
      {"m_s", "m/s"},
      {"kg_m2", "kg m^2"},
      {"mps2", "m/s^2"},
      {"mps", "m/s"},
      {"dps", "deg/s"},
      {"nms", "N m s"},
      {"ns", "N s"},
      {"nm", "N m"},
      {"mm", "mm"},
      {"ms", "ms"},
      {"m", "m"},
      {"n", "N"},
      {"deg", "deg"},
      {"rad", "rad"},
      {"s2", "s^2"},
      {"s", "s"},
      {"kg", "kg"},
      {"a", "A"},
      {"v", "V"},
      {"w", "W"},
      {"j", "J"},
      {"hz", "Hz"},
      {"pct", "%"},
      {"percent", "%"}};
  const auto suffix_unit = [&](const std::string& n) -> std::string {
    for (const auto& [suffix, unit] : kSuffixes)
      if (n.size() > suffix.size() + 1 && n.ends_with("_" + suffix)) return unit;
    return "";
  };
  const size_t per = name.rfind("_per_");
  // A listed suffix; with "_per_" only a listed "_per_" compound, else the generic
  // "<quantity>_<unit>_per_<unit>" (so "gain_nm_per_deg" is N m/deg, not deg).
  const std::string listed = suffix_unit(name);
  if (per == std::string::npos || listed.find('/') != std::string::npos) return listed;
  const std::string num = suffix_unit(name.substr(0, per));
  const std::string den = suffix_unit("x_" + name.substr(per + 5));
  return num.empty() || den.empty() ? "" : num + "/" + den;
}

std::string format_table(const nlohmann::ordered_json& a) {
  std::ostringstream s;
  const auto runs = a.value("runs", 0UL);
  const auto failed = a.contains("failures") ? a["failures"].size() : 0UL;
  s << "sweep: " << a.value("experiment", std::string()) << " over " << runs << " runs (seeds "
    << a.value("first_seed", 0UL) << ".." << a.value("last_seed", 0UL) << "): " << runs - failed
    << " succeeded, " << failed << " failed\n";
  if (a.contains("varied"))
    for (auto it = a["varied"].begin(); it != a["varied"].end(); ++it)
      s << "varied: " << it.key() << " uniform in [" << format_g(it.value()[0].get<double>())
        << ", " << format_g(it.value()[1].get<double>()) << "]\n";
  const auto& m = a["metrics"];
  size_t w = 6;
  for (auto it = m.begin(); it != m.end(); ++it) w = std::max(w, it.key().size());
  size_t uw = 4;
  for (auto it = m.begin(); it != m.end(); ++it) uw = std::max(uw, unit_of(it.key()).size());
  char line[512];
  if (m.empty()) {
    s << "no numeric fields (no run succeeded, or the results hold none)\n";
  } else {
    s << "\n";
    std::snprintf(line, sizeof(line), "%-*s  %-*s  %12s  %12s  %12s  %12s  %5s\n",
                  static_cast<int>(w), "metric", static_cast<int>(uw), "unit", "median", "p95",
                  "min", "max", "n");
    s << line;
    for (auto it = m.begin(); it != m.end(); ++it) {
      const auto& v = it.value();
      const std::string unit = unit_of(it.key());
      // Names longer than the buffer allows are printed whole, without alignment.
      if (w + uw > 400) {
        s << it.key() << "  " << (unit.empty() ? "-" : unit) << "  "
          << format_g(v["median"].get<double>()) << "  " << format_g(v["p95"].get<double>()) << "  "
          << format_g(v["min"].get<double>()) << "  " << format_g(v["max"].get<double>()) << "  "
          << v["n"].get<size_t>() << "\n";
        continue;
      }
      std::snprintf(line, sizeof(line), "%-*s  %-*s  %12s  %12s  %12s  %12s  %5zu\n",
                    static_cast<int>(w), it.key().c_str(), static_cast<int>(uw),
                    unit.empty() ? "-" : unit.c_str(), format_g(v["median"].get<double>()).c_str(),
                    format_g(v["p95"].get<double>()).c_str(),
                    format_g(v["min"].get<double>()).c_str(),
                    format_g(v["max"].get<double>()).c_str(), v["n"].get<size_t>());
      s << line;
    }
  }
  if (failed > 0) {
    s << "\nfailures (" << failed << "):\n";
    for (const auto& f : a["failures"]) {
      s << "  seed " << f["seed"].get<uint64_t>() << ": exit " << f["exit"].get<int>();
      if (f.contains("set"))
        for (auto it = f["set"].begin(); it != f["set"].end(); ++it)
          s << ", " << it.key() << "=" << format_number(it.value().get<double>());
      s << ": " << f["reason"].get<std::string>() << "\n";
    }
  }
  return s.str();
}

// --- emitted jobs and --collect
// --------------------------------------------------------------------

std::string shell_quote(const std::string& word) {
  static const std::string kSafe =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_@%+:,./-";
  if (!word.empty() && word.find_first_not_of(kSafe) == std::string::npos) return word;
  std::string q = "'";
  for (char c : word) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

std::string shell_join(const std::vector<std::string>& words) {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : " ") + shell_quote(w);
  return s;
}

std::string job_stem(const std::string& dir, uint64_t seed) {
  return (fs::path(dir) / ("seed-" + std::to_string(seed))).string();
}

void write_job_record(const std::string& stem, const RunOutcome& o) {
  write_file_atomic(stem + ".json", o.out);
  write_file_atomic(stem + ".err", o.err);
  // Written last: its presence says the other two are complete.
  const nlohmann::ordered_json rec = {{"exit", o.exit_code},      {"signal", o.signal},
                                      {"timed_out", o.timed_out}, {"timeout_s", o.timeout_s},
                                      {"started", o.started},     {"error", valid_utf8(o.error)}};
  write_file_atomic(stem + ".exit", rec.dump() + "\n");
}

namespace {

/// Strict access to the keys of a results folder's JSON (the manifest, a job's .exit): every
/// failure a ConfigError naming the file and the dotted key (`vary.0.lo`, `jobs.3.seed`).
class StrictReader {
 public:
  using json = nlohmann::ordered_json;
  explicit StrictReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
    throw ConfigError(source_, key, reason);
  }
  /// `node` is an object with exactly `keys` (each present, no other).
  void keys(const json& node, const std::string& where, const std::set<std::string>& keys) const {
    if (!node.is_object()) fail(where, "expected a JSON object");
    for (const auto& k : keys)
      if (!node.contains(k)) fail(join(where, k), "missing");
    for (auto it = node.begin(); it != node.end(); ++it)
      if (!keys.count(it.key())) fail(join(where, it.key()), "unknown key");
  }
  /// A whole number in [lo, hi] written as a JSON integer (1.5 and 1.0 are refused: rehab writes
  /// seeds and counts as integers, and a double cannot hold every 64-bit seed).
  uint64_t whole(const json& v, const std::string& key, uint64_t lo, uint64_t hi) const {
    const std::string range =
        "expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi);
    if (!v.is_number_unsigned()) fail(key, range + ", got " + shown(v.dump()));
    const uint64_t x = v.get<uint64_t>();
    if (x < lo || x > hi) fail(key, range + ", got " + std::to_string(x));
    return x;
  }
  int integer(const json& v, const std::string& key, int lo, int hi) const {
    // An unsigned value above 2^63-1 would wrap to a negative int64_t: compared as unsigned.
    const bool in_range =
        v.is_number_unsigned()
            ? v.get<uint64_t>() <= static_cast<uint64_t>(std::max(hi, 0)) &&
                  static_cast<int64_t>(v.get<uint64_t>()) >= lo
            : v.is_number_integer() && v.get<int64_t>() >= lo && v.get<int64_t>() <= hi;
    if (!in_range)
      fail(key, "expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi) +
                    ", got " + shown(v.dump()));
    return static_cast<int>(v.get<int64_t>());
  }
  bool boolean(const json& v, const std::string& key) const {
    if (!v.is_boolean()) fail(key, "expected true or false, got " + shown(v.dump()));
    return v.get<bool>();
  }
  std::string text(const json& v, const std::string& key) const {
    if (!v.is_string()) fail(key, "expected a string, got " + shown(v.dump()));
    return v.get<std::string>();
  }
  double finite(const json& v, const std::string& key) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      fail(key, "expected a finite number, got " + shown(v.dump()));
    return v.get<double>();
  }
  std::vector<std::string> words(const json& v, const std::string& key) const {
    if (!v.is_array()) fail(key, "expected a list of strings");
    std::vector<std::string> w;
    for (size_t i = 0; i < v.size(); ++i) {
      w.push_back(text(v[i], join(key, std::to_string(i))));
    }
    return w;
  }
  static std::string join(const std::string& a, const std::string& b) {
    return a.empty() ? b : a + "." + b;
  }

 private:
  std::string source_;
};

/// Parses a file of a results folder within the record limits; ConfigError naming it otherwise.
nlohmann::ordered_json read_results_json(const fs::path& file) {
  std::string limit;
  auto j = parse_record_json(read_results_file(file), &limit);
  if (!limit.empty()) throw ConfigError(file.string(), "", limit);
  if (j.is_discarded()) throw ConfigError(file.string(), "", "not valid JSON");
  return j;
}

}  // namespace

RunOutcome read_job_record(const std::string& dir, uint64_t seed) {
  RunOutcome o;
  o.seed = seed;
  const std::string stem = job_stem(dir, seed);
  const fs::path exit_file = stem + ".exit";
  if (!results_file_exists(exit_file)) {
    o.recorded = false;
    return o;
  }
  // What write_job_record writes, each key checked: a signal number out of range would make
  // 128 + signal overflow the reported exit status.
  const StrictReader r(exit_file.string());
  const auto rec = read_results_json(exit_file);
  r.keys(rec, "", {"exit", "signal", "timed_out", "timeout_s", "started", "error"});
  o.exit_code = r.integer(rec["exit"], "exit", -1, 255);
  o.signal = r.integer(rec["signal"], "signal", 0, 127);
  o.timed_out = r.boolean(rec["timed_out"], "timed_out");
  o.started = r.boolean(rec["started"], "started");
  o.timeout_s = r.finite(rec["timeout_s"], "timeout_s");
  if (o.timeout_s < 0.0) r.fail("timeout_s", "must be >= 0");
  o.error = r.text(rec["error"], "error");
  // The .exit file is written last: the other two exist in every complete record.
  for (const auto& [ext, text] : {std::pair{".json", &o.out}, std::pair{".err", &o.err}}) {
    const fs::path file = stem + ext;
    if (!results_file_exists(file))
      throw ConfigError(file.string(), "",
                        "missing although " + exit_file.filename().string() +
                            " exists (a record is written .exit last); remove seed-" +
                            std::to_string(seed) + ".* to count the run as not recorded");
    *text = read_results_file(file);
  }
  // A stdout beyond the limits is a crafted record, not a run's outcome: refused here, before
  // the aggregation parses it (stdout that is simply not JSON is the run's failure).
  std::string limit;
  parse_record_json(o.out, &limit);
  if (!limit.empty()) throw ConfigError(stem + ".json", "", limit);
  return o;
}

nlohmann::ordered_json plan_manifest(const SweepPlan& plan, const std::vector<SweepJob>& jobs) {
  using json = nlohmann::ordered_json;
  json vary = json::array();
  for (const auto& v : plan.vary)
    vary.push_back({{"key", v.key}, {"lo", v.lo}, {"hi", v.hi}, {"integer", v.integer}});
  json js = json::array();
  for (const auto& j : jobs) {
    json set = json::object();
    for (const auto& [k, x] : j.values) set[k] = x;
    js.push_back({{"seed", j.seed}, {"set", std::move(set)}, {"args", j.args}});
  }
  return {{"format", kManifestFormat}, {"experiment", plan.experiment},
          {"command", plan.command},   {"first_seed", plan.first_seed},
          {"runs", plan.runs},         {"timeout_s", plan.timeout_s},
          {"vary", std::move(vary)},   {"jobs", std::move(js)}};
}

SweepPlan plan_from_manifest(const nlohmann::ordered_json& m, const std::string& source) {
  const StrictReader r(source);
  if (!m.is_object())
    r.fail("", "expected a JSON object (the sweep.json of `rehab sweep --emit-jobs`)");
  if (!m.contains("format") || m["format"] != kManifestFormat)
    r.fail("format", "expected \"" + std::string(kManifestFormat) +
                         "\": not a manifest of `rehab sweep --emit-jobs` of this version");
  r.keys(m, "",
         {"format", "experiment", "command", "first_seed", "runs", "timeout_s", "vary", "jobs"});
  SweepPlan p;
  p.experiment = r.words(m["experiment"], "experiment");
  p.command = r.words(m["command"], "command");
  if (p.experiment.empty() || p.experiment.size() > 2 || p.command.size() < p.experiment.size() ||
      !std::equal(p.experiment.begin(), p.experiment.end(), p.command.begin()))
    r.fail("experiment", "expected the first one or two words of command");
  p.first_seed = r.whole(m["first_seed"], "first_seed", 0, UINT64_MAX);
  p.runs = r.whole(m["runs"], "runs", 1, kMaxSweepSeeds);
  if (p.first_seed > UINT64_MAX - (p.runs - 1))
    r.fail("runs", "the last seed, first_seed + runs - 1, would exceed 18446744073709551615");
  p.timeout_s = r.finite(m["timeout_s"], "timeout_s");
  if (!(p.timeout_s >= kMinSweepTimeoutS && p.timeout_s <= kMaxSweepTimeoutS))
    r.fail("timeout_s", "expected " + format_number(kMinSweepTimeoutS) + " to " +
                            format_number(kMaxSweepTimeoutS) + " s (the --timeout-s range)");
  if (!m["vary"].is_array()) r.fail("vary", "expected a list");
  for (size_t i = 0; i < m["vary"].size(); ++i) {
    const std::string at = "vary." + std::to_string(i);
    const auto& v = m["vary"][i];
    r.keys(v, at, {"key", "lo", "hi", "integer"});
    if (!v["key"].is_string()) r.fail(at + ".key", "expected a string");
    if (!v["integer"].is_boolean()) r.fail(at + ".integer", "expected true or false");
    const double lo = r.finite(v["lo"], at + ".lo"), hi = r.finite(v["hi"], at + ".hi");
    if (lo > hi)
      r.fail(at + ".lo", "greater than hi (" + format_number(lo) + " > " + format_number(hi) + ")");
    // The rules of --vary itself (a scalar number key of the schema, the bounds in its range).
    VarySpec spec;
    const std::string key = v["key"].get<std::string>();
    try {
      spec = parse_vary(key + "=" + format_number(lo) + ":" + format_number(hi));
    } catch (const ConfigError& e) {
      r.fail(at + ".key", shown(key) + ": " + e.reason());
    }
    if (spec.key != key || spec.lo != lo || spec.hi != hi)
      r.fail(at + ".key", "not a --vary KEY: " + shown(key));
    if (spec.integer != v["integer"].get<bool>())
      r.fail(at + ".integer", std::string("must be ") + (spec.integer ? "true" : "false") +
                                  ": the schema's " + key + " is " +
                                  (spec.integer ? "a whole number" : "a number"));
    for (const auto& earlier : p.vary)
      if (earlier.key == key) r.fail(at + ".key", shown(key) + " is varied twice");
    p.vary.push_back(spec);
  }
  // The jobs list must be the plan's own: --collect draws the runs again from the plan, and a
  // list that says otherwise means the lines that ran were not these.
  const auto& js = m["jobs"];
  if (!js.is_array()) r.fail("jobs", "expected a list");
  if (js.size() != p.runs)
    r.fail("jobs", "holds " + std::to_string(js.size()) + (js.size() == 1 ? " job" : " jobs") +
                       "; the plan has runs = " + std::to_string(p.runs));
  const std::vector<SweepJob> want = make_jobs(p);
  for (size_t i = 0; i < want.size(); ++i) {
    const std::string at = "jobs." + std::to_string(i);
    const auto& j = js[i];
    r.keys(j, at, {"seed", "set", "args"});
    const uint64_t seed = r.whole(j["seed"], at + ".seed", 0, UINT64_MAX);
    if (seed != want[i].seed)
      r.fail(at + ".seed", "is " + std::to_string(seed) + "; run " + std::to_string(i) +
                               " of the plan has seed " + std::to_string(want[i].seed) +
                               " (first_seed + " + std::to_string(i) + ")");
    nlohmann::ordered_json set = nlohmann::ordered_json::object();
    for (const auto& [k, x] : want[i].values) set[k] = x;
    if (j["set"] != set)
      r.fail(at + ".set", "is not what the plan draws for seed " + std::to_string(seed) + ": " +
                              shown(set.dump()));
    if (r.words(j["args"], at + ".args") != want[i].args)
      r.fail(at + ".args", "are not the plan's arguments for seed " + std::to_string(seed));
  }
  return p;
}

nlohmann::ordered_json collect(const std::string& dir) {
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec))
    throw ConfigError("--collect", "", shown(dir) + " is not a folder");
  const fs::path manifest = fs::path(dir) / "sweep.json";
  if (!results_file_exists(manifest))
    throw ConfigError("--collect", "",
                      shown(dir) +
                          " holds no sweep.json: not a results folder of "
                          "`rehab sweep --emit-jobs`");
  const auto m = read_results_json(manifest);
  const SweepPlan plan = plan_from_manifest(m, manifest.string());
  // The jobs are drawn again from the plan: the same values as emitted, by construction (and
  // plan_from_manifest checked that the manifest's list says the same).
  const std::vector<SweepJob> jobs = make_jobs(plan);
  Aggregation a(plan);
  for (const auto& j : jobs)
    a.add(&j, read_job_record(dir, j.seed), job_stem(dir, j.seed) + ".json");
  return a.result();
}

}  // namespace rehab::io
