// Bad input fails clearly (issue 7): every case runs the `rehab` binary as a child process from an
// argument vector (never a shell) and checks
//   (a) the exit code: 2 for bad input, 1 only for a failed write to stdout;
//   (b) that stderr names the option, file or key concerned, and holds no raw library text;
//   (c) that the run finishes within 2 s (a 20 s timeout catches hangs);
//   (d) that nothing is left behind: the child runs in a fresh per-case working folder that also
//       holds its `--out` target, and that folder must look exactly as before the run (no output
//       folder, no sibling temporary folder, no *.tmp, no MUJOCO_LOG.TXT); TMPDIR points at an
//       empty per-case folder that must stay empty;
//   (e) with --json, stdout is empty on failure.
// Bad device files are copies of a built-in device with one textual edit; every edit asserts that
// it happened, so that a change of the built-in files cannot make a case test nothing.
// A few positive cases (exit 0) check that odd --out names work and that outputs are complete.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "rehab/io/process.hpp"
#include "rehab/model/device.hpp"
#include "rehab/task/sim_server.hpp"
#include "rehab/io/session_store.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kCli = REHAB_CLI_PATH;
const std::string kDevices = REHAB_DEVICES_DIR;
constexpr double kMaxWallS = 2.0;   // every bad input is refused within this
constexpr double kTimeoutS = 20.0;  // a hang is killed after this
/// Raw library texts that must never reach the user.
const std::vector<std::string> kRawTexts = {
    "filesystem error", "basic_filebuf", "bad_alloc",     "terminate called",
    "what():",          "std::",         "json.exception"};

// --- temporary folders ---------------------------------------------------------------------------

void make_writable(const fs::path& p) {
  std::error_code ec;
  fs::permissions(p, fs::perms::owner_all, fs::perm_options::add, ec);
  if (fs::is_directory(fs::symlink_status(p, ec)))
    for (const auto& e : fs::directory_iterator(p, ec)) make_writable(e.path());
}

/// One mkdtemp'd base folder per test process; every case gets a folder under it.
class TempBase : public ::testing::Environment {
 public:
  static const fs::path& path() {
    static const fs::path base = [] {
      std::string t = "/tmp/rehab-bad-input-XXXXXX";
      if (!::mkdtemp(t.data())) std::abort();
      return fs::path(t);
    }();
    created_ = true;
    return base;
  }
  void TearDown() override {
    if (!created_ || std::getenv("REHAB_KEEP_TEST_TMP")) return;
    make_writable(path());
    std::error_code ec;
    fs::remove_all(path(), ec);
  }

 private:
  static inline bool created_ = false;
};
[[maybe_unused]] ::testing::Environment* const kTempBase =
    ::testing::AddGlobalTestEnvironment(new TempBase);

/// The folders of one case: `work` is the child's working directory and holds its --out target;
/// `in` holds the inputs (device copies, calibration files); `tmp` is the child's TMPDIR.
struct Dirs {
  fs::path root, work, in, tmp;
  fs::path out() const { return work / "out"; }
  fs::path dev() const { return in / "dev"; }
};

Dirs make_dirs(const std::string& name) {
  Dirs d;
  d.root = TempBase::path() / name;
  std::error_code ec;
  if (fs::exists(fs::symlink_status(d.root, ec))) {
    make_writable(d.root);
    fs::remove_all(d.root);
  }
  d.work = d.root / "work";
  d.in = d.root / "in";
  d.tmp = d.root / "tmp";
  fs::create_directories(d.work);
  fs::create_directories(d.in);
  fs::create_directories(d.tmp);
  return d;
}

/// Every entry under `dir` (not following symlinks), with its type.
std::set<std::string> snapshot(const fs::path& dir) {
  std::set<std::string> s;
  std::error_code ec;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const auto st = it->symlink_status(ec);
    const char* kind = fs::is_symlink(st) ? "link" : fs::is_directory(st) ? "dir" : "file";
    s.insert(it->path().lexically_relative(dir).string() + " (" + kind + ")");
  }
  return s;
}

std::string join(const std::set<std::string>& s) {
  std::string r;
  for (const auto& x : s) r += "  " + x + "\n";
  return r.empty() ? "  (nothing)\n" : r;
}

/// Every path under `dir` whose file name starts with `prefix`.
std::vector<std::string> find_named(const fs::path& dir, const std::string& prefix) {
  std::vector<std::string> r;
  std::error_code ec;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    if (it->path().filename().string().rfind(prefix, 0) == 0) r.push_back(it->path().string());
  }
  return r;
}

// --- editing copies of the built-in devices ------------------------------------------------------

std::string read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
  if (!f) ADD_FAILURE() << "cannot write " << p;
}

/// Copies devices/<name> to the case's in/dev and returns that folder.
fs::path copy_device(const Dirs& d, const std::string& name = "cbm-motus") {
  fs::copy(fs::path(kDevices) / name, d.dev(), fs::copy_options::recursive);
  return d.dev();
}

/// Replaces every occurrence of `from` in the file; fails the case when there is none.
void replace(const fs::path& file, const std::string& from, const std::string& to) {
  std::string t = read_text(file);
  size_t n = 0;
  for (size_t p = t.find(from); p != std::string::npos; p = t.find(from, p + to.size())) {
    t.replace(p, from.size(), to);
    ++n;
  }
  if (n == 0) ADD_FAILURE() << "setup: '" << from << "' not found in " << file;
  write_text(file, t);
}

/// Removes the one line holding `needle`; fails the case unless exactly one line holds it.
void remove_line(const fs::path& file, const std::string& needle) {
  std::istringstream in(read_text(file));
  std::string line, out;
  int n = 0;
  while (std::getline(in, line)) {
    if (line.find(needle) != std::string::npos) {
      ++n;
      continue;
    }
    out += line + "\n";
  }
  if (n != 1) ADD_FAILURE() << "setup: " << n << " lines hold '" << needle << "' in " << file;
  write_text(file, out);
}

/// Inserts `text` after the first line that equals `line` (without its comment).
void insert_after(const fs::path& file, const std::string& line, const std::string& text) {
  std::string t = read_text(file);
  const size_t p = t.find("\n" + line);
  if (p == std::string::npos) {
    ADD_FAILURE() << "setup: line '" << line << "' not found in " << file;
    return;
  }
  const size_t eol = t.find('\n', p + 1);
  t.insert(eol == std::string::npos ? t.size() : eol + 1, text);
  write_text(file, t);
}

void append(const fs::path& file, const std::string& text) {
  write_text(file, read_text(file) + "\n" + text);
}

// --- running the CLI -----------------------------------------------------------------------------

std::string substitute(std::string s, const Dirs& d) {
  const std::pair<std::string, std::string> subs[] = {
      {"{OUT}", d.out().string()},
      {"{WORK}", d.work.string()},
      {"{DEV}", d.dev().string()},
      {"{IN}", d.in.string()},
      {"{CLI}", kCli},
  };
  for (const auto& [k, v] : subs)
    for (size_t p = s.find(k); p != std::string::npos; p = s.find(k, p + v.size()))
      s.replace(p, k.size(), v);
  return s;
}

std::string shorten(const std::string& s, size_t n = 600) {
  return s.size() <= n ? s : s.substr(0, n) + "... (" + std::to_string(s.size()) + " bytes)";
}

std::string describe(const std::vector<std::string>& argv, const rehab::io::ProcessResult& r) {
  std::ostringstream s;
  s << "argv:";
  for (const auto& a : argv) s << " [" << shorten(a, 120) << "]";
  s << "\nexit " << r.exit_code << ", signal " << r.signal << (r.timed_out ? ", TIMED OUT" : "")
    << ", " << r.wall_s << " s" << (r.started ? "" : ", not started: " + r.error)
    << "\nstderr: " << shorten(r.err) << "\nstdout: " << shorten(r.out, 300);
  return s.str();
}

/// Runs `rehab args...` (or `prefix... rehab args...`) in d.work with TMPDIR = d.tmp.
rehab::io::ProcessResult run_cli(const Dirs& d, const std::vector<std::string>& args,
                                 std::vector<std::string>* argv_out = nullptr,
                                 const std::vector<std::string>& env = {},
                                 const std::vector<std::string>& prefix = {},
                                 double timeout_s = kTimeoutS) {
  std::vector<std::string> argv = {"/usr/bin/env", "TMPDIR=" + d.tmp.string()};
  argv.insert(argv.end(), env.begin(), env.end());
  argv.insert(argv.end(), prefix.begin(), prefix.end());
  argv.push_back(kCli);
  for (const auto& a : args) argv.push_back(substitute(a, d));
  rehab::io::ProcessOptions opt;
  opt.timeout_s = timeout_s;
  opt.working_dir = d.work.string();
  if (argv_out) *argv_out = argv;
  return rehab::io::run_process(argv, opt);
}

// --- the table of bad inputs ---------------------------------------------------------------------

struct Case {
  std::string name;
  std::vector<std::string> args;     ///< after the binary; {OUT} {WORK} {DEV} {IN} substituted
  std::vector<std::string> err_has;  ///< stderr must hold each (substituted)
  std::function<void(const Dirs&)> setup = nullptr;  ///< prepares in/ and work/
  bool json = true;                                  ///< append --json; stdout must be empty
  std::vector<std::string> err_lacks = {};           ///< besides kRawTexts
  bool non_root = false;                             ///< needs permissions that root ignores
  std::vector<std::string> prefix = {};              ///< e.g. a memory limit
  size_t max_err_bytes = 0;                          ///< > 0: stderr at most this long
  int exit_code = 2;
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.name;
}

// --- calibration records made by the CLI (issue 34) ---------------------------------------------

/// A record that `rehab identify` writes, made once per test process (seed 1) and reused:
/// "friction" (CBM-Motus, rehab-calibration), "exo" (TTI-Exo, rehab-exo-calibration) or
/// "crosstalk" (Rehab-Exos, rehab-crosstalk-calibration). Null if identify failed.
const nlohmann::ordered_json& made_record(const std::string& kind) {
  static std::map<std::string, nlohmann::ordered_json> made;
  auto it = made.find(kind);
  if (it != made.end()) return it->second;
  const Dirs d = make_dirs("record_" + kind);
  std::vector<std::string> args =
      kind == "friction" ? std::vector<std::string>{"identify", "friction", "--device", "cbm-motus"}
      : kind == "exo"    ? std::vector<std::string>{"identify", "friction", "--device", "tti-exo"}
                      : std::vector<std::string>{"identify", "crosstalk", "--device", "rehab-exos"};
  for (const char* a : {"--seed", "1", "--no-db", "--out", "{OUT}"}) args.push_back(a);
  std::vector<std::string> argv;
  const auto r = run_cli(d, args, &argv, {}, {}, 300.0);
  const fs::path file =
      d.out() / (kind == "crosstalk" ? "crosstalk_calibration.json" : "calibration.json");
  nlohmann::ordered_json j;
  if (r.exit_code == 0 && fs::is_regular_file(file))
    j = nlohmann::ordered_json::parse(read_text(file));
  else
    ADD_FAILURE() << "setup: cannot make the " << kind << " record\n" << describe(argv, r);
  return made.emplace(kind, j).first->second;
}

/// Writes the `kind` record, edited by `edit`, to in/cal.json.
void write_record(const Dirs& d, const std::string& kind,
                  const std::function<void(nlohmann::ordered_json&)>& edit) {
  nlohmann::ordered_json j = made_record(kind);
  if (j.is_null()) return;  // made_record has failed the case
  edit(j);
  write_text(d.in / "cal.json", j.dump(2));
}

// Fast experiments: ellipses runs in well under a second, so a case that the product does not yet
// refuse fails quickly (exit 0) instead of running; clock is used where the hazard is a long run.
std::vector<Case> cases() {
  const std::string cal_dir = "{IN}/caldir";
  std::vector<Case> c;

  // 2. Invalid CLI values are refused, naming the option.
  for (const auto& [n, opt, v] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"clock_kp_negative", "--kp", "-100"},
           {"clock_kp_nan", "--kp", "nan"},
           {"clock_kp_minus_inf", "--kp", "-inf"},
           {"clock_kp_inf", "--kp", "inf"},
           {"clock_kp_overflow", "--kp", "1e400"},
           {"clock_kd_negative", "--kd", "-10"},
           {"clock_kd_nan", "--kd", "nan"}})
    c.push_back({n, {"clock", opt, v, "--out", "{OUT}"}, {opt}});
  c.push_back({"clock_kp_equals_minus_inf", {"clock", "--kp=-inf", "--out", "{OUT}"}, {"--kp"}});
  c.push_back({"assist_load_negative",
               {"assist", "--device", "tti-exo", "--load-kg", "-1", "--out", "{OUT}"},
               {"--load-kg"}});
  c.push_back({"assist_load_nan",
               {"assist", "--device", "tti-exo", "--load-kg", "nan", "--out", "{OUT}"},
               {"--load-kg"}});
  c.push_back({"constrained_mass_inf",
               {"constrained", "--mass", "inf", "--out", "{OUT}"},
               {"--mass", "finite"}});
  for (const auto& [n, v] :
       std::vector<std::pair<std::string, std::string>>{{"seed_negative", "-1"},
                                                        {"seed_huge", "1e23"},
                                                        {"seed_empty", ""},
                                                        {"seed_text", "abc"},
                                                        {"seed_too_big", "18446744073709551616"}})
    c.push_back({n, {"ellipses", "--seed", v, "--out", "{OUT}"}, {"--seed"}});

  // 3. Hangs and blow-ups: sizes that follow from input are checked before anything runs.
  c.push_back({"set_physics_step_tiny",
               {"clock", "--set", "sensing.physics_timestep_s=1e-9", "--out", "{OUT}"},
               {"--set sensing.physics_timestep_s"}});
  c.push_back({"set_physics_step_zero",
               {"ellipses", "--set", "sensing.physics_timestep_s=0", "--out", "{OUT}"},
               {"--set sensing.physics_timestep_s"}});
  c.push_back({"set_physics_step_not_dividing",
               {"ellipses", "--set", "sensing.physics_timestep_s=0.0007", "--out", "{OUT}"},
               {"--set sensing.physics_timestep_s"}});
  c.push_back({"yaml_physics_step_tiny",
               {"clock", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml", "sensing.physics_timestep_s"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "physics_timestep_s: 0.001",
                         "physics_timestep_s: 1e-9");
               }});
  c.push_back({"set_passive_duration_huge",
               {"passive", "--device", "tti-exo", "--set", "exercise.passive.duration_s=1e9",
                "--out", "{OUT}"},
               {"--set exercise.passive.duration_s"}});
  c.push_back({"set_control_period_huge",
               {"clock", "--set", "sensing.control_period_s=1000", "--out", "{OUT}"},
               {"--set sensing.control_period_s"}});
  c.push_back({"yaml_alias_bomb",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml"},
               [](const Dirs& d) {
                 std::string bomb = "a: &a [x,x,x,x,x,x,x,x,x]\n";
                 for (char k = 'b'; k <= 'i'; ++k) {
                   bomb += std::string(1, k) + ": &" + k + " [";
                   for (int i = 0; i < 9; ++i)
                     bomb += std::string(i ? "," : "") + "*" + static_cast<char>(k - 1);
                   bomb += "]\n";
                 }
                 append(copy_device(d) / "device.yaml", bomb);
               },
               true,
               {},
               false,
               // A loader that expands the aliases would grow past many GB: cap the child.
               {"/usr/bin/prlimit", "--as=4294967296", "--"}});
  c.push_back({"yaml_anchor_alias",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml"},
               [](const Dirs& d) {
                 const auto y = copy_device(d) / "device.yaml";
                 replace(y, "  kd: [10.0, 10.0]", "  kd: &damp [10.0, 10.0]");
                 replace(y, "  damping_ns_per_m: [10.0, 10.0]", "  damping_ns_per_m: *damp");
               }});

  // 4. MuJoCo: a NaN or Inf anywhere in the model is refused at load; nothing on stdout, no log.
  for (const auto& [n, from, to] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"mjcf_rgba_nan", "rgba=\"0.8 0.8 0.8 1\"", "rgba=\"nan 0 0 1\""},
           {"mjcf_size_nan", "size=\"0.015 0.05\"", "size=\"nan 0.05\""},
           {"mjcf_body_pos_inf", "<body name=\"handle\" pos=\"0 0 0\">",
            "<body name=\"handle\" pos=\"inf 0 0\">"},
           {"mjcf_mass_nan", "mass=\"0.6844\"", "mass=\"nan\""},
           {"mjcf_gear_two", "joint=\"x\" gear=\"1\"", "joint=\"x\" gear=\"2\""},
           {"mjcf_gear_negative", "joint=\"y\" gear=\"1\"", "joint=\"y\" gear=\"-1\""},
           {"mjcf_not_xml", "<mujoco model=\"cbm-motus\">", "<mujoco model=\"cbm-motus\"><<<"}}) {
    std::vector<std::string> has = {"{DEV}/model.xml"};
    if (n.find("gear") != std::string::npos) has.push_back("gear");
    c.push_back({n,
                 {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
                 has,
                 [from = from, to = to](const Dirs& d) {
                   replace(copy_device(d) / "model.xml", from, to);
                 }});
  }

  // 5. `rehab params` and `rehab check` validate the whole device, like every experiment.
  c.push_back({"params_set_kp_nan",
               {"params", "--set", "controller.kp=[nan,nan]"},
               {"--set controller.kp"}});
  c.push_back({"check_set_kp_nan",
               {"check", "--device", "cbm-motus", "--set", "controller.kp=[nan,nan]"},
               {"--set controller.kp"},
               nullptr,
               false});
  const auto velocity_nan = [](const std::string& v) {
    return [v](const Dirs& d) {
      replace(copy_device(d) / "device.yaml", "velocity_filter_hz: 40.0",
              "velocity_filter_hz: " + v);
    };
  };
  const auto kd_missing = [](const Dirs& d) {
    remove_line(copy_device(d) / "device.yaml", "  kd: [10.0, 10.0]");
  };
  const auto kp_string = [](const Dirs& d) {
    replace(copy_device(d) / "device.yaml", "  kp: [100.0, 100.0]", "  kp: \"100, 100\"");
  };
  for (const std::string cmd : {"params", "check"}) {
    const bool json = cmd == "params";
    c.push_back({cmd + "_velocity_filter_nan",
                 {cmd, "--device", "{DEV}"},
                 {"{DEV}/device.yaml", "controller.velocity_filter_hz"},
                 velocity_nan("nan"),
                 json});
    c.push_back({cmd + "_velocity_filter_yaml_nan",
                 {cmd, "--device", "{DEV}"},
                 {"{DEV}/device.yaml", "controller.velocity_filter_hz"},
                 velocity_nan(".nan"),
                 json});
    c.push_back({cmd + "_kd_missing",
                 {cmd, "--device", "{DEV}"},
                 {"{DEV}/device.yaml", "controller.kd"},
                 kd_missing,
                 json});
    c.push_back({cmd + "_kp_string",
                 {cmd, "--device", "{DEV}"},
                 {"{DEV}/device.yaml", "controller.kp"},
                 kp_string,
                 json});
  }
  c.push_back({"check_invalid_utf8_string",
               {"check", "--device", "{DEV}"},
               {"{DEV}/device.yaml"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "description: Planar",
                         "description: \xffPlanar");
               },
               false});
  c.push_back({"check_lists_all_problems",
               {"check", "--device", "{DEV}"},
               {"{DEV}/device.yaml", "controller.kpp", "safety.max_force_n"},
               [](const Dirs& d) {
                 const auto y = copy_device(d) / "device.yaml";
                 insert_after(y, "controller:", "  kpp: [100.0, 100.0]\n");
                 replace(y, "max_force_n: 50.0", "max_force_n: -50.0");
               },
               false});

  // 6. device.yaml and model.xml accept nothing they should not.
  const auto yaml_case = [&c](const std::string& name, const std::vector<std::string>& has,
                              std::function<void(const fs::path&)> edit,
                              const std::string& cmd = "ellipses",
                              const std::string& dev = "cbm-motus") {
    std::vector<std::string> h = {"{DEV}/device.yaml"};
    h.insert(h.end(), has.begin(), has.end());
    c.push_back({name, {cmd, "--device", "{DEV}", "--out", "{OUT}"}, h, [edit, dev](const Dirs& d) {
                   edit(copy_device(d, dev) / "device.yaml");
                 }});
  };
  yaml_case("yaml_unknown_key", {"controller.kpp"},
            [](const fs::path& y) { insert_after(y, "controller:", "  kpp: [100.0, 100.0]\n"); });
  yaml_case("yaml_unknown_block", {"frobnicate"},
            [](const fs::path& y) { append(y, "frobnicate: {a: 1}\n"); });
  yaml_case("yaml_duplicate_key", {"sensing.control_period_s"}, [](const fs::path& y) {
    insert_after(y, "  control_period_s: 0.01", "  control_period_s: 0.01\n");
  });
  yaml_case("yaml_duplicate_block", {"controller"},
            [](const fs::path& y) { append(y, "controller:\n  kp: [1.0, 1.0]\n"); });
  yaml_case("yaml_encoder_fraction", {"sensing.encoder_counts_per_rev"}, [](const fs::path& y) {
    replace(y, "encoder_counts_per_rev: [16384, 16384]",
            "encoder_counts_per_rev: [16384.5, 16384]");
  });
  yaml_case("yaml_encoder_huge", {"sensing.encoder_counts_per_rev"}, [](const fs::path& y) {
    replace(y, "encoder_counts_per_rev: [16384, 16384]", "encoder_counts_per_rev: [1e30, 16384]");
  });
  yaml_case(
      "yaml_control_period_huge", {"sensing.control_period_s"},
      [](const fs::path& y) { replace(y, "control_period_s: 0.01 ", "control_period_s: 1000 "); },
      "clock");
  yaml_case("yaml_syntax_error", {},
            [](const fs::path& y) { replace(y, "sensing:\n", "sensing:\n  [unclosed: \n"); });
  yaml_case("yaml_empty", {}, [](const fs::path& y) { write_text(y, ""); });
  // Found by fuzz/fuzz_device: bytes that are not UTF-8 (YAML is UTF-8) in a value.
  yaml_case("yaml_invalid_utf8_number", {},
            [](const fs::path& y) { replace(y, "radius_m: 0.14", "radius_m: \xff\xfe"); });
  yaml_case("yaml_invalid_utf8_string", {}, [](const fs::path& y) {
    replace(y, "description: Planar", "description: \xffPlanar");
  });
  yaml_case(
      "yaml_tti_gear_nan", {"actuation.gear_ratio"},
      [](const fs::path& y) {
        replace(y, "gear_ratio: [100.0, 100.0]", "gear_ratio: [.nan, 100.0]");
      },
      "passive", "tti-exo");
  c.push_back(
      {"set_active_cycles_fraction",
       {"active", "--device", "tti-exo", "--set", "exercise.active.cycles=2.5", "--out", "{OUT}"},
       {"--set exercise.active.cycles"}});
  c.push_back({"set_unknown_key",
               {"ellipses", "--set", "controller.kpp=[1,1]", "--out", "{OUT}"},
               {"--set controller.kpp"},
               nullptr,
               true,
               {"device.yaml"}});
  c.push_back(
      {"set_without_equals", {"ellipses", "--set", "controller.kp", "--out", "{OUT}"}, {"--set"}});

  // 7. Filesystem problems are bad input (exit 2) in plain words, naming the path.
  c.push_back({"device_symlink_loop_relative",
               {"ellipses", "--device", "./loop", "--out", "{OUT}"},
               {"loop"},
               [](const Dirs& d) { fs::create_symlink("loop", d.work / "loop"); }});
  c.push_back({"device_symlink_loop_absolute",
               {"ellipses", "--device", "{WORK}/loop", "--out", "{OUT}"},
               {"{WORK}/loop"},
               [](const Dirs& d) { fs::create_symlink("loop", d.work / "loop"); }});
  c.push_back({"device_model_is_directory",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/model.xml"},
               [](const Dirs& d) {
                 const auto dev = copy_device(d);
                 fs::remove(dev / "model.xml");
                 fs::create_directory(dev / "model.xml");
               }});
  c.push_back({"device_yaml_missing",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}"},
               [](const Dirs& d) { fs::remove(copy_device(d) / "device.yaml"); }});
  c.push_back({"device_unknown_name",
               {"ellipses", "--device", "nosuch-robot", "--out", "{OUT}"},
               {"nosuch-robot"}});
  c.push_back({"device_name_100kB",
               {"ellipses", "--device", std::string(100000, 'a'), "--out", "{OUT}"},
               {"--device"},
               nullptr,
               true,
               {},
               false,
               {},
               2000});
  c.push_back({"device_folder_unreadable",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}"},
               [](const Dirs& d) { fs::permissions(copy_device(d), fs::perms::none); },
               true,
               {},
               true});
  c.push_back(
      {"model_unreadable",
       {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
       {"{DEV}/model.xml"},
       [](const Dirs& d) { fs::permissions(copy_device(d) / "model.xml", fs::perms::none); },
       true,
       {"FILE_NOT_FOUND"},
       true});
  c.push_back({"calibration_is_directory",
               {"clock", "--calibration", cal_dir, "--out", "{OUT}"},
               {cal_dir},
               [cal_dir](const Dirs& d) { fs::create_directory(substitute(cal_dir, d)); }});
  c.push_back({"out_under_regular_file",
               {"ellipses", "--out", "{WORK}/file.txt/sub"},
               {"{WORK}/file.txt"},
               [](const Dirs& d) { write_text(d.work / "file.txt", "not a folder\n"); }});
  c.push_back({"out_parent_read_only",
               {"ellipses", "--out", "{WORK}/ro/out"},
               {"{WORK}/ro"},
               [](const Dirs& d) {
                 fs::create_directory(d.work / "ro");
                 fs::permissions(d.work / "ro", fs::perms::owner_read | fs::perms::owner_exec);
               },
               true,
               {},
               true});
  c.push_back({"out_read_only",
               {"ellipses", "--out", "{WORK}/ro"},
               {"{WORK}/ro"},
               [](const Dirs& d) {
                 fs::create_directory(d.work / "ro");
                 fs::permissions(d.work / "ro", fs::perms::owner_read | fs::perms::owner_exec);
               },
               true,
               {},
               true});

  // Calibration files: bad content is refused naming the file.
  for (const auto& [n, text] : std::vector<std::pair<std::string, std::string>>{
           {"calibration_invalid_json", "{\"device\": \"cbm-motus\", \n"},
           {"calibration_wrong_shape", "[1, 2, 3]\n"},
           {"calibration_nan", "{\"device\": \"cbm-motus\", \"static_friction\": NaN}\n"},
           {"calibration_empty_object", "{}\n"}}) {
    c.push_back({n,
                 {"clock", "--calibration", "{IN}/cal.json", "--out", "{OUT}"},
                 {"{IN}/cal.json"},
                 [text = text](const Dirs& d) { write_text(d.in / "cal.json", text); }});
  }
  c.push_back({"calibration_missing",
               {"clock", "--calibration", "{IN}/none.json", "--out", "{OUT}"},
               {"{IN}/none.json"}});
  c.push_back(
      {"passive_calibration_invalid",
       {"passive", "--device", "tti-exo", "--calibration", "{IN}/cal.json", "--out", "{OUT}"},
       {"{IN}/cal.json"},
       [](const Dirs& d) { write_text(d.in / "cal.json", "{not json\n"); },
       true,
       {"not expected"}});  // refused as bad content, not as an unknown option

  // 9. Smaller.
  c.push_back({"unknown_subcommand", {"frobnicate"}, {"frobnicate", "clock"}, nullptr, false});
  c.push_back({"ellipses_on_tti_exo",
               {"ellipses", "--device", "tti-exo", "--out", "{OUT}"},
               {"cbm-motus"}});
  c.push_back({"set_bad_value_names_option",
               {"ellipses", "--set", "controller.kp=[abc,1]", "--out", "{OUT}"},
               {"--set controller.kp"},
               nullptr,
               true,
               {"device.yaml"}});
  c.push_back({"set_wrong_length_names_option",
               {"ellipses", "--set", "controller.kp=[1,2,3]", "--out", "{OUT}"},
               {"--set controller.kp"},
               nullptr,
               true,
               {"device.yaml"}});
  // The velocity drive's safety keys: a configured current limit above the motor's peak, a
  // reference rate limit on a device without velocity drives.
  c.push_back({"velocity_drive_current_limit_above_peak",
               {"bounce", "--device", "youbot-planar", "--set",
                "actuation.velocity_loop.current_limit_a=[2.41,3.76,9.0]", "--out", "{OUT}"},
               {"actuation.velocity_loop.current_limit_a", "peak current"}});
  c.push_back({"velocity_rate_limit_on_effort_drive",
               {"clock", "--set", "safety.max_velocity_command_rate=[10,10]", "--out", "{OUT}"},
               {"safety.max_velocity_command_rate", "velocity drive"}});

  // Issue 34, --out: checked before the run for every path (the root, a non-empty folder without
  // --overwrite, a control character in the name, a dangling link, the working folder, a folder
  // --overwrite could not empty), every subcommand that takes it; nothing is left behind.
  const auto stale_out = [](const Dirs& d) {
    fs::create_directories(d.out() / "fig");
    write_text(d.out() / "passive.csv", "stale\n");
  };
  for (const bool overwrite : {false, true}) {
    const std::string sfx = overwrite ? "_overwrite" : "";
    std::vector<std::string> extra =
        overwrite ? std::vector<std::string>{"--overwrite"} : std::vector<std::string>{};
    auto args = [&extra](std::vector<std::string> a) {
      a.insert(a.end(), extra.begin(), extra.end());
      return a;
    };
    c.push_back(
        {"out_root" + sfx, args({"ellipses", "--out", "/"}), {"--out", "file-system root"}});
    c.push_back({"out_root_dotdot" + sfx,
                 args({"ellipses", "--out", "{WORK}/../../../../../../../../.."}),
                 {"--out", "file-system root"}});
    c.push_back({"out_newline" + sfx,
                 args({"ellipses", "--out", "{WORK}/a\nb"}),
                 {"--out", "control character", "a\\nb"}});
    c.push_back({"out_control_char" + sfx,
                 args({"clock", "--out", std::string("o\x01ut")}),
                 {"--out", "control character"}});
    c.push_back({"out_dangling_symlink" + sfx,
                 args({"ellipses", "--out", "{OUT}"}),
                 {"--out", "{OUT}", "symbolic link", "does not exist"},
                 [](const Dirs& d) { fs::create_symlink(d.work / "nowhere", d.out()); }});
    c.push_back({"out_working_folder" + sfx,
                 args({"ellipses", "--out", "."}),
                 {"--out", "working folder"}});
  }
  c.push_back({"out_non_empty",
               {"ellipses", "--out", "{OUT}"},
               {"--out", "{OUT}", "not empty", "passive.csv", "--overwrite"},
               stale_out});
  for (const std::string cmd : {"clock", "reproduce"})
    c.push_back({cmd + "_out_non_empty",
                 {cmd, "--out", "{OUT}"},
                 {"--out", "{OUT}", "not empty", "--overwrite"},
                 stale_out});
  c.push_back({"overwrite_without_out", {"ellipses", "--overwrite"}, {"--overwrite", "--out"}});
  c.push_back({"out_overwrite_unwritable_subfolder",
               {"ellipses", "--out", "{OUT}", "--overwrite"},
               {"--out", "{OUT}/fig", "not writable"},
               [stale_out](const Dirs& d) {
                 stale_out(d);
                 fs::permissions(d.out() / "fig", fs::perms::owner_read | fs::perms::owner_exec);
               },
               true,
               {},
               true});

  // Issue 34, CLI options, exit codes and session readers: one number parser for every number
  // option (decimal only: no hex, no surrounding spaces, overflow and underflow refused), an
  // empty value refused rather than taken as absent, and one exit code per kind of problem (2:
  // the input given, found before the run).
  for (const auto& [n, args, has] :
       std::vector<std::tuple<std::string, std::vector<std::string>, std::vector<std::string>>>{
           {"number_kp_hex", {"clock", "--kp", "0x10"}, {"--kp", "decimal"}},
           {"number_seed_hex", {"ellipses", "--seed", "0x10"}, {"--seed", "whole number"}},
           {"number_kp_leading_space", {"clock", "--kp", " 5"}, {"--kp", "surrounding spaces"}},
           {"number_kp_trailing_space", {"clock", "--kp", "5 "}, {"--kp", "surrounding spaces"}},
           {"number_seed_leading_space", {"ellipses", "--seed", " 5"}, {"--seed"}},
           {"number_seed_trailing_space", {"ellipses", "--seed", "5 "}, {"--seed"}},
           {"number_kp_underflow", {"clock", "--kp", "1e-400"}, {"--kp", "underflows"}},
           {"number_kp_denormal", {"clock", "--kp", "1e-310"}, {"--kp", "underflows"}},
           {"number_kp_overflow_named", {"clock", "--kp", "1e400"}, {"--kp", "overflows"}},
           {"number_kd_hex_float", {"clock", "--kd", "0x1p3"}, {"--kd", "decimal"}},
           {"number_rt_loop_duration_underflow",
            {"rt-loop", "--duration", "1e-400"},
            {"--duration", "underflows"}},
           {"number_rt_loop_priority_fraction", {"rt-loop", "--priority", "80.0"}, {"--priority"}},
           {"number_transparency_subjects_hex",
            {"transparency", "--subjects", "0x2"},
            {"--subjects"}},
           {"number_persons_hex", {"stability-map", "--persons", "0x2"}, {"--persons"}},
           {"number_seeds_hex", {"sweep", "--seeds", "0x10", "--", "ellipses"}, {"--seeds"}},
           {"number_reproduce_jobs_hex", {"reproduce", "--jobs", "0x10"}, {"--jobs"}},
           {"number_reproduce_units_space", {"reproduce", "--units", " 5"}, {"--units"}},
           {"number_reproduce_people_fraction",
            {"reproduce", "--transparency-people", "2.5"},
            {"--transparency-people"}},
           {"number_bench_repetitions_hex", {"bench", "--repetitions", "0x10"}, {"--repetitions"}},
           {"number_set_underflow",
            {"ellipses", "--set", "controller.kp=[1e-400,100]"},
            {"--set controller.kp", "underflows"}},
           {"number_set_overflow",
            {"ellipses", "--set", "controller.kp=[1e400,100]"},
            {"--set controller.kp", "overflows"}},
           {"number_set_hex",
            {"ellipses", "--set", "controller.kp=[0x10,100]"},
            {"--set controller.kp"}},
           // Empty values were taken as the option left out.
           {"empty_calibration", {"clock", "--calibration", ""}, {"--calibration", "empty"}},
           {"empty_out", {"ellipses", "--out", ""}, {"--out", "empty"}},
           {"empty_out_equals", {"ellipses", "--out="}, {"--out", "empty"}},
           // CLI11 took the next argument as the value: a folder named --no-db.
           {"empty_out_equals_then_option", {"ellipses", "--out=", "--no-db"}, {"--out", "empty"}},
           {"empty_db", {"ellipses", "--db", ""}, {"--db", "empty"}},
           {"empty_device", {"ellipses", "--device", ""}, {"--device", "empty"}},
           {"empty_set", {"ellipses", "--set", ""}, {"--set", "empty"}},
           {"empty_subject", {"ellipses", "--subject", ""}, {"--subject", "empty"}},
           {"empty_format", {"clock", "--format", "", "--out", "{OUT}"}, {"--format", "empty"}},
           {"empty_robot", {"clock", "--robot", ""}, {"--robot", "empty"}},
           {"empty_kp", {"clock", "--kp", ""}, {"--kp", "empty"}},
           {"empty_sessions_db", {"sessions", "list", "--db", ""}, {"--db", "empty"}},
           {"empty_export_out", {"sessions", "export", "--out", ""}, {"--out", "empty"}},
           {"empty_export_csv", {"sessions", "export", "--csv", ""}, {"--csv", "empty"}},
           {"empty_reproduce_out", {"reproduce", "--out", ""}, {"--out", "empty"}}})
    c.push_back({n, args, has});
  for (const auto& [n, args, has] :
       std::vector<std::tuple<std::string, std::vector<std::string>, std::vector<std::string>>>{
           {"empty_serve_web_root", {"serve", "--web-root", ""}, {"--web-root", "empty"}},
           {"empty_serve_bind", {"serve", "--bind", ""}, {"--bind", "empty"}},
           {"empty_serve_calibration", {"serve", "--calibration", ""}, {"--calibration", "empty"}},
           {"empty_sim_server_bind",
            {"sim-server", "--port", "0", "--bind", ""},
            {"--bind", "empty"}},
           {"number_serve_port_hex", {"serve", "--port", "0x10"}, {"--port"}},
           {"number_serve_port_fraction", {"serve", "--port", "8080.5"}, {"--port"}},
           {"number_sim_server_port_hex", {"sim-server", "--port", "0x10"}, {"--port"}},
           // An address that is not this machine's (TEST-NET-1, RFC 5737): exit 2 for both
           // servers, before anything runs (it was 1 for sim-server).
           {"serve_bind_not_local",
            {"serve", "--bind", "192.0.2.1", "--port", "0", "--no-db"},
            {"--port", "192.0.2.1", "not an address of this machine"}},
           {"sim_server_bind_not_local",
            {"sim-server", "--bind", "192.0.2.1", "--port", "0"},
            {"--port", "192.0.2.1"}}})
    c.push_back({n, args, has, nullptr, false});

  // The session database given with --db: a foreign file that claims the schema version is
  // exit 2 for a writer (it was 1) and a reader alike; the files live in work/, so the table's
  // check that nothing appears there also checks that no -wal or -shm file is left.
  const auto foreign_db = [](const Dirs& d) {
    sqlite3* db = nullptr;
    if (sqlite3_open_v2((d.work / "foreign.db").c_str(), &db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK ||
        sqlite3_exec(db, "CREATE TABLE trials(x); PRAGMA user_version = 1", nullptr, nullptr,
                     nullptr) != SQLITE_OK)
      ADD_FAILURE() << "setup: cannot write foreign.db";
    sqlite3_close(db);
  };
  for (const auto& [n, args] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"db_foreign_clock", {"clock", "--db", "{WORK}/foreign.db"}},
           {"db_foreign_ellipses", {"ellipses", "--db", "{WORK}/foreign.db"}},
           {"db_foreign_sessions_list", {"sessions", "list", "--db", "{WORK}/foreign.db"}},
           {"db_foreign_sessions_show", {"sessions", "show", "1", "--db", "{WORK}/foreign.db"}},
           {"db_foreign_sessions_export",
            {"sessions", "export", "--out", "{OUT}", "--db", "{WORK}/foreign.db"}}})
    c.push_back({n, args, {"{WORK}/foreign.db", "not a rehab session database"}, foreign_db});
  // A real session database in work/ (one ellipses trial, written by the CLI).
  const auto session_db = [](const std::string& name) {
    return [name](const Dirs& d) {
      rehab::io::ProcessOptions opt;
      opt.timeout_s = kTimeoutS;
      const auto r =
          rehab::io::run_process({kCli, "ellipses", "--db", (d.work / name).string()}, opt);
      if (r.exit_code != 0) ADD_FAILURE() << "setup: " << r.err;
    };
  };
  // The export's target is checked before anything is read (it was exit 1 after reading all).
  c.push_back({"export_csv_to_existing_folder",
               {"sessions", "export", "--db", "{WORK}/s.db", "--csv", "{WORK}/folder"},
               {"--csv", "{WORK}/folder", "is a folder"},
               [session_db](const Dirs& d) {
                 session_db("s.db")(d);
                 fs::create_directory(d.work / "folder");
               }});
  c.push_back({"export_csv_in_missing_folder",
               {"sessions", "export", "--db", "{WORK}/s.db", "--csv", "{WORK}/none/t.csv"},
               {"--csv", "{WORK}/none"},
               session_db("s.db")});
  c.push_back({"export_out_is_a_file",
               {"sessions", "export", "--db", "{WORK}/s.db", "--out", "{WORK}/s.db"},
               {"--out", "{WORK}/s.db", "not a folder"},
               session_db("s.db")});
  // Read-only database file and folder: exit 2 for both (the file was exit 1), before the run.
  // Root ignores file modes (test_sessions.cpp runs these as the user nobody under root).
  c.push_back({"db_read_only_file",
               {"ellipses", "--db", "{WORK}/s.db"},
               {"{WORK}/s.db", "read-only"},
               [session_db](const Dirs& d) {
                 session_db("s.db")(d);
                 fs::permissions(d.work / "s.db", fs::perms::owner_read);
               },
               true,
               {},
               true});
  c.push_back({"db_read_only_folder",
               {"ellipses", "--db", "{WORK}/ro/s.db"},
               {"{WORK}/ro/s.db", "folder", "read-only"},
               [session_db](const Dirs& d) {
                 fs::create_directory(d.work / "ro");
                 session_db("ro/s.db")(d);
                 fs::permissions(d.work / "ro", fs::perms::owner_read | fs::perms::owner_exec);
               },
               true,
               {},
               true});

  // Issue 34, sweep: crafted results folders for --collect (a record nested 100 000 deep, one
  // linked to /dev/zero, a fifo; a plan with a fractional first_seed, lo > hi, a jobs list that
  // is not the plan's) exit 2 naming the file and key; options after -- that the experiment
  // refuses are refused before any job line is written or run starts; reproduce is refused.
  {
    // A valid one-run results folder of `sweep --seeds 1 --emit-jobs ... -- ellipses`, written
    // by hand in the documented format; `manifest` replaces its plan.
    const std::string plan_one =
        R"({"format": "rehab-sweep-1", "experiment": ["ellipses"], "command": ["ellipses"],
            "first_seed": 1, "runs": 1, "timeout_s": 3600, "vary": [],
            "jobs": [{"seed": 1, "set": {}, "args": ["ellipses", "--seed", "1", "--json"]}]})";
    const auto results = [plan_one](const std::string& manifest = "") {
      return [plan_one, manifest](const Dirs& d) {
        fs::create_directory(d.in / "res");
        write_text(d.in / "res" / "sweep.json", manifest.empty() ? plan_one : manifest);
        write_text(d.in / "res" / "seed-1.json", "{\"a\": 1}\n");
        write_text(d.in / "res" / "seed-1.err", "");
        write_text(d.in / "res" / "seed-1.exit",
                   R"({"exit": 0, "signal": 0, "timed_out": false, "timeout_s": 3600, )"
                   R"("started": true, "error": ""})");
      };
    };
    const std::vector<std::string> collect = {"sweep", "--collect", "{IN}/res"};
    c.push_back({"sweep_collect_nested_record",
                 collect,
                 {"{IN}/res/seed-1.json", "nested deeper than 16 levels"},
                 [results](const Dirs& d) {
                   results()(d);
                   write_text(d.in / "res" / "seed-1.json", std::string(100000, '['));
                 }});
    c.push_back({"sweep_collect_endless_record",
                 collect,
                 {"{IN}/res/seed-1.json", "symbolic link"},
                 [results](const Dirs& d) {
                   results()(d);
                   fs::remove(d.in / "res" / "seed-1.json");
                   fs::create_symlink("/dev/zero", d.in / "res" / "seed-1.json");
                 }});
    c.push_back({"sweep_collect_fifo_record",
                 collect,
                 {"{IN}/res/seed-1.err", "not a regular file"},
                 [results](const Dirs& d) {
                   results()(d);
                   fs::remove(d.in / "res" / "seed-1.err");
                   if (::mkfifo((d.in / "res" / "seed-1.err").c_str(), 0600) != 0)
                     ADD_FAILURE() << "setup: mkfifo";
                 }});
    const auto edited = [plan_one](const std::string& from, const std::string& to) {
      std::string m = plan_one;
      const size_t p = m.find(from);
      if (p == std::string::npos) ADD_FAILURE() << "setup: '" << from << "' not in the plan";
      return p == std::string::npos ? m : m.replace(p, from.size(), to);
    };
    c.push_back({"sweep_collect_fractional_first_seed",
                 collect,
                 {"{IN}/res/sweep.json", "first_seed", "whole number"},
                 results(edited(R"("first_seed": 1,)", R"("first_seed": 1.5,)"))});
    c.push_back({"sweep_collect_vary_lo_above_hi",
                 collect,
                 {"{IN}/res/sweep.json", "vary.0.lo", "greater than hi"},
                 results(edited(R"("vary": [])", R"("vary": [{"key": "exercise.clock.radius_m", )"
                                                 R"("lo": 0.14, "hi": 0.1, "integer": false}])"))});
    c.push_back({"sweep_collect_jobs_fewer_than_runs",
                 collect,
                 {"{IN}/res/sweep.json", "'jobs'", "runs = 2"},
                 results(edited(R"("runs": 1,)", R"("runs": 2,)"))});
    c.push_back({"sweep_collect_job_seed_not_the_plans",
                 collect,
                 {"{IN}/res/sweep.json", "jobs.0.seed"},
                 results(edited(R"({"seed": 1,)", R"({"seed": 7,)"))});
    // Options every run would refuse: nothing written (the working folder is checked unchanged).
    c.push_back({"sweep_emit_jobs_kp_nan",
                 {"sweep", "--seeds", "2", "--json", "--emit-jobs", "{WORK}/jobs.txt", "--",
                  "clock", "--kp", "nan"},
                 {"--kp", "refuses its options"},
                 nullptr,
                 false});
    c.push_back({"sweep_emit_jobs_device_missing",
                 {"sweep", "--seeds", "2", "--json", "--emit-jobs", "{WORK}/jobs.txt", "--",
                  "clock", "--device", "/nonexistent"},
                 {"/nonexistent", "refuses its options"},
                 nullptr,
                 false});
    // In process too: refused before the first run (no progress line).
    c.push_back({"sweep_runs_kp_nan",
                 {"sweep", "--seeds", "2", "--json", "--", "clock", "--kp", "nan"},
                 {"--kp", "refuses its options"},
                 nullptr,
                 false,
                 {"done,"}});
    c.push_back({"sweep_reproduce",
                 {"sweep", "--seeds", "2", "--json", "--", "reproduce"},
                 {"--", "reproduce", "output folder"},
                 nullptr,
                 false});
  }
  // Issue 34, device files and calibration records: a repeated task axis and a model path
  // outside the device folder are refused at load (and by `rehab check`); every calibration
  // record type refuses a negative level the loop applies, joint names other than the device's,
  // any key its format does not have and a malformed unit, naming the file and the key; a
  // record stored in the session database is refused alike, naming the database.
  c.push_back({"i34_task_axes_repeated",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml", "kinematics.task_axes", "twice"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "task_axes: xy", "task_axes: xx");
               }});
  c.push_back({"i34_task_axes_repeated_set",
               {"ellipses", "--set", "kinematics.task_axes=yy", "--out", "{OUT}"},
               {"--set kinematics.task_axes", "twice"}});
  c.push_back({"i34_check_task_axes_repeated",
               {"check", "--device", "{DEV}"},
               {"{DEV}/device.yaml", "kinematics.task_axes", "twice"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "task_axes: xy", "task_axes: xx");
               }});
  c.push_back({"i34_model_absolute",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml", "kinematics.model", "relative to the device folder"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "model: model.xml", "model: /etc/passwd");
               },
               true,
               {"root:"}});  // the file is never opened, so none of it is shown
  c.push_back({"i34_check_model_absolute",
               {"check", "--device", "{DEV}"},
               {"kinematics.model", "relative to the device folder"},
               [](const Dirs& d) {
                 replace(copy_device(d) / "device.yaml", "model: model.xml", "model: /etc/passwd");
               },
               true,
               {"root:"}});
  c.push_back({"i34_model_climbs_out",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml", "kinematics.model", "climbs out of the device folder"},
               [](const Dirs& d) {
                 const auto dev = copy_device(d);
                 fs::copy_file(dev / "model.xml", d.in / "model.xml");
                 replace(dev / "device.yaml", "model: model.xml", "model: ../model.xml");
               }});
  c.push_back(
      {"i34_model_climbs_out_set",
       {"ellipses", "--set", "kinematics.model=sub/../../cbm-motus/model.xml", "--out", "{OUT}"},
       {"--set kinematics.model", "climbs out"}});
  c.push_back({"i34_model_symlink_out",
               {"ellipses", "--device", "{DEV}", "--out", "{OUT}"},
               {"{DEV}/device.yaml", "kinematics.model", "outside the device folder"},
               [](const Dirs& d) {
                 // A valid MJCF, but the device folder's model.xml links out of the folder.
                 const auto dev = copy_device(d);
                 fs::rename(dev / "model.xml", d.in / "elsewhere.xml");
                 fs::create_symlink(d.in / "elsewhere.xml", dev / "model.xml");
               }});

  struct RecordEdit {
    std::string name, kind, key, reason;
    std::function<void(nlohmann::ordered_json&)> edit;
  };
  const std::vector<RecordEdit> edits = {
      // CBM-Motus friction record (rehab-calibration/2), read by clock.
      {"coulomb_pos_negative", "friction", "friction.coulomb_pos_n", ">= 0",
       [](auto& j) {
         j["friction"]["coulomb_pos_n"] = {-1.0, -1.0};
       }},
      {"viscous_neg_negative", "friction", "friction.viscous_neg_ns_per_m", ">= 0",
       [](auto& j) {
         j["friction"]["viscous_neg_ns_per_m"] = {-50.0, -50.0};
       }},
      {"joint_names_wrong", "friction", "joint_names", "not 'y'",
       [](auto& j) {
         j["joint_names"] = {"x", "z"};
       }},
      {"joint_names_extra", "friction", "joint_names", "extra joint 'z'",
       [](auto& j) {
         j["joint_names"] = {"x", "y", "z"};
       }},
      {"joint_names_missing", "friction", "joint_names", "joint 'y' is missing",
       [](auto& j) { j["joint_names"] = {"x"}; }},
      {"unknown_key", "friction", "friction.coulomb_offset_n", "unknown key",
       [](auto& j) {
         j["friction"]["coulomb_offset_n"] = {1.0, 1.0};
       }},
      {"unknown_top_key", "friction", "comment", "unknown key",
       [](auto& j) { j["comment"] = "hand-edited"; }},
      {"unknown_trial_key", "friction", "friction.static_trials[0].note", "unknown key",
       [](auto& j) { j["friction"]["static_trials"][0]["note"] = 1; }},
      {"unit_missing", "friction", "unit", "missing", [](auto& j) { j.erase("unit"); }},
      {"unit_other_device", "friction", "unit.device", "tti-exo",
       [](auto& j) { j["unit"]["device"] = "tti-exo"; }},
      {"unit_identity_empty", "friction", "unit.identity", "printable",
       [](auto& j) { j["unit"]["identity"] = ""; }},
      {"unit_in_old_format", "friction", "unit", "unknown key",
       [](auto& j) { j["format"] = "rehab-calibration/1"; }},
      // TTI-Exo record (rehab-exo-calibration/3), read by active.
      {"exo_stiction_pos_negative", "exo", "friction.stiction_pos_nm", ">= 0",
       [](auto& j) {
         j["friction"]["stiction_pos_nm"] = {-1.0, -1.0};
       }},
      {"exo_viscous_neg_negative", "exo", "friction.viscous_neg_nms_per_rad", ">= 0",
       [](auto& j) {
         j["friction"]["viscous_neg_nms_per_rad"] = {-50.0, -50.0};
       }},
      {"exo_stribeck_excess_negative", "exo", "friction.stribeck_excess_pos_nm", ">= 0",
       [](auto& j) { j["friction"]["stribeck_excess_pos_nm"][0] = -0.1; }},
      {"exo_stribeck_velocity_zero", "exo", "friction.stribeck_velocity_neg_rad_s", "> 0",
       [](auto& j) { j["friction"]["stribeck_velocity_neg_rad_s"][1] = 0.0; }},
      {"exo_joint_names_wrong", "exo", "joint_names", "not 'elbow'",
       [](auto& j) {
         j["joint_names"] = {"shoulder", "wrist"};
       }},
      {"exo_joint_names_extra", "exo", "joint_names", "extra joint 'wrist'",
       [](auto& j) {
         j["joint_names"] = {"shoulder", "elbow", "wrist"};
       }},
      {"exo_unknown_key", "exo", "drive.offset_nm", "unknown key",
       [](auto& j) {
         j["drive"]["offset_nm"] = {0.0, 0.0};
       }},
      {"exo_unit_other_device", "exo", "unit.device", "cbm-motus",
       [](auto& j) { j["unit"]["device"] = "cbm-motus"; }},
      // Rehab-Exos crosstalk record (rehab-crosstalk-calibration-2), read by wall.
      {"crosstalk_joint_names_wrong", "crosstalk", "joint_names", "not 'J2'",
       [](auto& j) {
         j["joint_names"] = {"J1", "J3", "J2", "J4"};
       }},
      {"crosstalk_joint_names_extra", "crosstalk", "joint_names", "extra joint 'J5'",
       [](auto& j) {
         j["joint_names"] = {"J1", "J2", "J3", "J4", "J5"};
       }},
      {"crosstalk_network_for_j3", "crosstalk", "networks.J3", "unknown key",
       [](auto& j) { j["networks"]["J3"] = j["networks"]["J1"]; }},
      {"crosstalk_unknown_key", "crosstalk", "networks.J2.bias", "unknown key",
       [](auto& j) { j["networks"]["J2"]["bias"] = 0.0; }},
      {"crosstalk_rms_negative", "crosstalk", "networks.J4.residual_rms_after_nm", ">= 0",
       [](auto& j) { j["networks"]["J4"]["residual_rms_after_nm"] = -0.1; }},
      {"crosstalk_r_above_one", "crosstalk", "r_test", "[-1, 1]",
       [](auto& j) { j["r_test"] = 1.5; }},
      {"crosstalk_unit_missing", "crosstalk", "unit", "missing", [](auto& j) { j.erase("unit"); }},
  };
  for (const auto& e : edits) {
    const std::vector<std::string> run =
        e.kind == "friction" ? std::vector<std::string>{"clock"}
        : e.kind == "exo"    ? std::vector<std::string>{"active", "--device", "tti-exo"}
                             : std::vector<std::string>{"wall"};
    std::vector<std::string> args = run;
    for (const char* a : {"--calibration", "{IN}/cal.json", "--out", "{OUT}"}) args.push_back(a);
    c.push_back(
        {"i34_record_" + e.name, args, {"{IN}/cal.json", e.key, e.reason}, [e](const Dirs& d) {
           write_record(d, e.kind, e.edit);
         }});
  }
  // The same validation for a record read back from the session database, named by its id.
  c.push_back(
      {"i34_stored_record_coulomb_pos_negative",
       {"clock", "--db", "{IN}/sessions.db", "--calibration", "latest", "--out", "{OUT}"},
       {"friction calibration 1 stored in {IN}/sessions.db", "friction.coulomb_pos_n", ">= 0"},
       [](const Dirs& d) {
         auto j = made_record("friction");
         j["friction"]["coulomb_pos_n"] = {-1.0, -1.0};
         auto store = rehab::io::SessionStore::open((d.in / "sessions.db").string());
         store->add_calibration({"cbm-motus", "friction", j});
       },
       true,
       {"rehab-session-"}});  // not the private copy's path
  return c;
}

class BadInputTable : public ::testing::TestWithParam<Case> {};

TEST_P(BadInputTable, Refused) {
  const Case& c = GetParam();
  if (c.non_root && ::geteuid() == 0)
    GTEST_SKIP() << "root ignores file permissions, so this case cannot be made as root";
  const Dirs d = make_dirs(c.name);
  if (c.setup) c.setup(d);
  ASSERT_FALSE(HasFailure()) << "setup failed";
  const auto before = snapshot(d.work);

  std::vector<std::string> args = c.args;
  if (c.json) args.push_back("--json");
  std::vector<std::string> argv;
  const auto r = run_cli(d, args, &argv, {}, c.prefix);
  const std::string what = describe(argv, r);
  RecordProperty("exit_code", r.exit_code);
  RecordProperty("stderr", shorten(r.err, 400));

  ASSERT_TRUE(r.started) << what;
  EXPECT_FALSE(r.timed_out) << what;
  EXPECT_EQ(r.signal, 0) << what;
  EXPECT_EQ(r.exit_code, c.exit_code) << what;
  EXPECT_LT(r.wall_s, kMaxWallS) << what;
  EXPECT_FALSE(r.err.empty()) << what;
  for (const auto& s : c.err_has)
    EXPECT_NE(r.err.find(substitute(s, d)), std::string::npos)
        << "stderr does not name '" << shorten(substitute(s, d), 200) << "'\n"
        << what;
  for (const auto& s : kRawTexts)
    EXPECT_EQ(r.err.find(s), std::string::npos) << "raw library text '" << s << "'\n" << what;
  for (const auto& s : c.err_lacks)
    EXPECT_EQ(r.err.find(s), std::string::npos) << "stderr holds '" << s << "'\n" << what;
  if (c.max_err_bytes > 0) {
    EXPECT_LE(r.err.size(), c.max_err_bytes) << what;
  }
  if (c.json) {
    EXPECT_EQ(r.out, "") << "stdout must be empty on failure with --json\n" << what;
  }

  const auto after = snapshot(d.work);
  EXPECT_EQ(after, before) << "the working folder changed\nbefore:\n"
                           << join(before) << "after:\n"
                           << join(after) << what;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << "files left in TMPDIR\n" << what;
}

INSTANTIATE_TEST_SUITE_P(BadInput, BadInputTable, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

// --- 1. odd --out names work (positive: exit 0), and no shell ever sees them -------------------

struct OutName {
  std::string id, name;
};
void PrintTo(const OutName& o, std::ostream* os) {
  *os << o.id;
}

class BadInputOutName : public ::testing::TestWithParam<OutName> {};

TEST_P(BadInputOutName, Works) {
  const OutName& p = GetParam();
  const Dirs d = make_dirs("out_name_" + p.id);
  std::vector<std::string> argv;
  const auto r =
      run_cli(d, {"ellipses", "--device", "cbm-motus", "--out", p.name, "--json"}, &argv);
  const std::string what = describe(argv, r);
  ASSERT_TRUE(r.started) << what;
  EXPECT_EQ(r.exit_code, 0) << what;
  EXPECT_LT(r.wall_s, kMaxWallS) << what;
  EXPECT_TRUE(nlohmann::json::accept(r.out)) << "stdout is not one JSON object\n" << what;
  // Nothing named pwned anywhere under the case folder (the injection would create it here).
  EXPECT_EQ(find_named(d.root, "pwned"), std::vector<std::string>{}) << what;
  // The working folder holds exactly the output folder, with that exact name.
  std::set<std::string> top;
  for (const auto& e : fs::directory_iterator(d.work)) top.insert(e.path().filename().string());
  EXPECT_EQ(top, std::set<std::string>{p.name}) << what;
  EXPECT_TRUE(fs::is_regular_file(d.work / p.name / "metadata.json")) << what;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << "files left in TMPDIR\n" << what;
}

INSTANTIATE_TEST_SUITE_P(BadInput, BadInputOutName,
                         ::testing::Values(OutName{"injection", "x'$(touch pwned)'y"},
                                           OutName{"spaces", "my results here"},
                                           OutName{"double_quote", "a\"b\"c"},
                                           OutName{"dollar", "cost$HOME$(id)$1"},
                                           OutName{"backquote", "a`touch pwned2`b"},
                                           OutName{"semicolon", "a;touch pwned3;b"},
                                           OutName{"ampersand_pipe", "a&&touch pwned4|b>c"},
                                           OutName{"non_ascii", "résultats ü"}),
                         [](const ::testing::TestParamInfo<OutName>& i) { return i.param.id; });

// --- 8. half-written output ----------------------------------------------------------------------

std::vector<std::string> list_files(const fs::path& dir) {
  std::vector<std::string> r;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) r.push_back(e.path().lexically_relative(dir).string());
  return r;
}

bool has_ext(const std::string& f, const std::vector<std::string>& exts) {
  for (const auto& e : exts)
    if (f.size() >= e.size() && f.compare(f.size() - e.size(), e.size(), e) == 0) return true;
  return false;
}

TEST(BadInput, AnOutFolderInTheWayIsRefusedOrWithOverwriteReplacedWhole) {
  // Learn the plot file names from one successful run.
  const Dirs probe = make_dirs("plot_dir_probe");
  std::vector<std::string> argv;
  auto r = run_cli(probe, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}"}, &argv);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  std::string png;
  for (const auto& f : list_files(probe.out()))
    if (has_ext(f, {".png"})) png = f;
  ASSERT_FALSE(png.empty()) << "ellipses --out wrote no .png";

  // An existing --out folder that holds a directory where that plot goes and a stale file of
  // another run: refused before the run (exit 2), as it was.
  const Dirs d = make_dirs("plot_dir");
  fs::create_directories(d.out() / png);
  write_text(d.out() / "passive.csv", "stale\n");
  const auto before = snapshot(d.work);
  r = run_cli(d, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}", "--json"}, &argv);
  std::string what = describe(argv, r);
  ASSERT_TRUE(r.started) << what;
  EXPECT_FALSE(r.timed_out) << what;
  EXPECT_EQ(r.exit_code, 2) << what;
  EXPECT_LT(r.wall_s, kMaxWallS) << what;
  EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << what;
  EXPECT_EQ(r.out, "") << what;
  for (const auto& s : kRawTexts) EXPECT_EQ(r.err.find(s), std::string::npos) << what;
  EXPECT_EQ(snapshot(d.work), before) << "before:\n"
                                      << join(before) << "after:\n"
                                      << join(snapshot(d.work)) << what;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << what;

  // --overwrite replaces it whole: exactly the files of a fresh run, nothing of the old folder.
  r = run_cli(d, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}", "--overwrite"}, &argv);
  what = describe(argv, r);
  ASSERT_EQ(r.exit_code, 0) << what;
  EXPECT_EQ(snapshot(d.out()), snapshot(probe.out())) << what;
  EXPECT_TRUE(fs::is_regular_file(d.out() / png)) << what;
  EXPECT_FALSE(fs::exists(d.out() / "passive.csv")) << what;
  std::set<std::string> top;
  for (const auto& e : fs::directory_iterator(d.work)) top.insert(e.path().filename().string());
  EXPECT_EQ(top, std::set<std::string>{"out"}) << "no staging or old folder beside it\n" << what;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << what;
}

TEST(BadInput, NoGnuplotOnPathFailsBeforeWriting) {
  const Dirs d = make_dirs("no_gnuplot");
  fs::create_directory(d.root / "emptybin");
  std::vector<std::string> argv;
  const auto r = run_cli(d, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}", "--json"},
                         &argv, {"PATH=" + (d.root / "emptybin").string() + ":/nonexistent"});
  const std::string what = describe(argv, r);
  ASSERT_TRUE(r.started) << what;
  EXPECT_EQ(r.exit_code, 2) << what;
  EXPECT_LT(r.wall_s, kMaxWallS) << what;
  EXPECT_NE(r.err.find("gnuplot"), std::string::npos) << what;
  EXPECT_EQ(r.out, "") << what;
  EXPECT_FALSE(fs::exists(d.out())) << what;
  EXPECT_EQ(snapshot(d.work), std::set<std::string>{}) << what;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << what;
}

TEST(BadInput, OutFolderHoldsNoPlotIntermediatesUnlessAsked) {
  const Dirs d = make_dirs("plot_intermediates");
  std::vector<std::string> argv;
  auto r = run_cli(d, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}"}, &argv);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  EXPECT_TRUE(fs::is_regular_file(d.out() / "metadata.json"));
  for (const auto& f : list_files(d.out()))
    EXPECT_FALSE(has_ext(f, {".gp", ".dat", ".log", ".tmp"})) << "left in --out: " << f;
  EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{});

  const Dirs k = make_dirs("plot_intermediates_kept");
  r = run_cli(k, {"ellipses", "--device", "cbm-motus", "--out", "{OUT}", "--keep-plot-data"},
              &argv);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  bool gp = false;
  for (const auto& f : list_files(k.out())) gp = gp || has_ext(f, {".gp"});
  EXPECT_TRUE(gp) << "--keep-plot-data kept no .gp file";
}

// --- 9. smaller ----------------------------------------------------------------------------------

/// Runs argv with stdout on /dev/full and stderr into `err_file` (run_process has no redirection
/// of stdout to a file, and no shell may be used). Returns the exit code, -1 on a signal/timeout.
int run_with_full_stdout(const std::vector<std::string>& args, const fs::path& work,
                         const fs::path& err_file, double* wall_s) {
  std::vector<std::string> argv = {kCli};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  const std::string err_path = err_file.string(), work_path = work.string();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) return -2;
  if (pid == 0) {  // child: async-signal-safe calls only
    const int full = ::open("/dev/full", O_WRONLY);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (full < 0 || err < 0 || ::dup2(full, 1) < 0 || ::dup2(err, 2) < 0 ||
        ::chdir(work_path.c_str()) != 0)
      ::_exit(126);
    ::execv(cargv[0], cargv.data());
    ::_exit(127);
  }
  int status = 0;
  for (;;) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > kTimeoutS) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  *wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(BadInput, FullStdoutExitsOne) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"devices", "--json"}, std::vector<std::string>{"devices"},
        std::vector<std::string>{"params", "--device", "cbm-motus", "--json"}}) {
    const Dirs d = make_dirs("full_stdout");
    double wall = 0.0;
    const int code = run_with_full_stdout(args, d.work, d.in / "stderr.txt", &wall);
    const std::string err = read_text(d.in / "stderr.txt");
    EXPECT_EQ(code, 1) << args[0] << (args.size() > 1 ? " " + args.back() : "")
                       << " > /dev/full; stderr: " << shorten(err);
    EXPECT_FALSE(err.empty()) << "no message for a failed write to stdout";
    EXPECT_LT(wall, kMaxWallS);
    EXPECT_EQ(snapshot(d.work), std::set<std::string>{});
  }
}

TEST(BadInput, CheckAcceptsTheBuiltInDevices) {
  for (const std::string dev : {"cbm-motus", "tti-exo"}) {
    const Dirs d = make_dirs("check_" + dev);
    std::vector<std::string> argv;
    const auto r = run_cli(d, {"check", "--device", dev}, &argv);
    EXPECT_EQ(r.exit_code, 0) << describe(argv, r);
    EXPECT_LT(r.wall_s, kMaxWallS) << describe(argv, r);
    EXPECT_EQ(snapshot(d.work), std::set<std::string>{});
  }
}

TEST(BadInput, CalibrationRecordWithBadValues) {
  // A valid record from the power-on calibration, then one bad value at a time.
  const Dirs src = make_dirs("calibration_source");
  std::vector<std::string> argv;
  auto r = run_cli(src, {"identify", "friction", "--device", "cbm-motus", "--out", "{OUT}"}, &argv,
                   {}, {}, 120.0);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  const auto good = nlohmann::ordered_json::parse(read_text(src.out() / "calibration.json"));
  ASSERT_TRUE(good.contains("friction")) << good.dump(2).substr(0, 400);
  struct Variant {
    std::string name, key;
    std::function<std::string(nlohmann::ordered_json)> make;
  };
  const std::vector<Variant> variants = {{"other_device", "device",
                                          [](nlohmann::ordered_json j) {
                                            j["device"] = "tti-exo";
                                            return j.dump();
                                          }},
                                         {"short_list", "friction.static_n",
                                          [](nlohmann::ordered_json j) {
                                            j["friction"]["static_n"] = {2.0};
                                            return j.dump();
                                          }},
                                         {"negative_viscous", "friction.viscous_ns_per_m",
                                          [](nlohmann::ordered_json j) {
                                            j["friction"]["viscous_ns_per_m"][0] = -1.0;
                                            return j.dump();
                                          }},
                                         {"string_for_number", "friction.coulomb_n",
                                          [](nlohmann::ordered_json j) {
                                            j["friction"]["coulomb_n"][0] = "2.0";
                                            return j.dump();
                                          }},
                                         {"overflow", "", [](nlohmann::ordered_json j) {
                                            j["friction"]["coulomb_n"][0] = 123456.5;
                                            std::string t = j.dump();
                                            t.replace(t.find("123456.5"), 8, "1e999");
                                            return t;
                                          }}};
  for (const auto& v : variants) {
    const Dirs d = make_dirs("calibration_" + v.name);
    write_text(d.in / "cal.json", v.make(good));
    const auto before = snapshot(d.work);
    r = run_cli(d, {"clock", "--calibration", "{IN}/cal.json", "--out", "{OUT}", "--json"}, &argv);
    const std::string what = v.name + "\n" + describe(argv, r);
    EXPECT_EQ(r.exit_code, 2) << what;
    EXPECT_LT(r.wall_s, kMaxWallS) << what;
    EXPECT_NE(r.err.find((d.in / "cal.json").string()), std::string::npos) << what;
    if (!v.key.empty()) {
      EXPECT_NE(r.err.find(v.key), std::string::npos) << what;
    }
    EXPECT_EQ(r.out, "") << what;
    EXPECT_EQ(snapshot(d.work), before) << what;
    EXPECT_EQ(snapshot(d.tmp), std::set<std::string>{}) << what;
  }
}

TEST(BadInput, IdentifyFrictionTtiExoWritesCalibration) {
  // A positive case: the TTI-Exo ramp identification takes several seconds (no 2 s limit).
  const Dirs d = make_dirs("identify_tti");
  std::vector<std::string> argv;
  const auto r = run_cli(d, {"identify", "friction", "--device", "tti-exo", "--out", "{OUT}"},
                         &argv, {}, {}, 300.0);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  ASSERT_TRUE(fs::is_regular_file(d.out() / "calibration.json")) << describe(argv, r);
  EXPECT_TRUE(nlohmann::json::accept(read_text(d.out() / "calibration.json")));
  EXPECT_TRUE(fs::is_regular_file(d.out() / "metadata.json"));

  // The record's drive gains are checked like its friction: the file, the key, exit 2.
  const auto good = nlohmann::ordered_json::parse(read_text(d.out() / "calibration.json"));
  ASSERT_EQ(good["drive"]["torque_gain"].size(), 2u) << good.dump(2).substr(0, 400);
  struct Variant {
    std::string name, key;
    std::function<void(nlohmann::ordered_json&)> edit;
  };
  const std::vector<Variant> variants = {
      {"gain_too_small", "drive.torque_gain",
       [](nlohmann::ordered_json& j) { j["drive"]["torque_gain"][1] = 0.2; }},
      {"gain_missing", "drive.torque_gain",
       [](nlohmann::ordered_json& j) { j["drive"].erase("torque_gain"); }},
      {"old_format", "format",
       [](nlohmann::ordered_json& j) { j["format"] = "rehab-exo-friction/1"; }}};
  for (const auto& v : variants) {
    const Dirs b = make_dirs("exo_calibration_" + v.name);
    auto j = good;
    v.edit(j);
    write_text(b.in / "cal.json", j.dump());
    const auto before = snapshot(b.work);
    const auto rb = run_cli(b,
                            {"active", "--device", "tti-exo", "--calibration", "{IN}/cal.json",
                             "--out", "{OUT}", "--json"},
                            &argv);
    const std::string what = v.name + "\n" + describe(argv, rb);
    EXPECT_EQ(rb.exit_code, 2) << what;
    EXPECT_NE(rb.err.find((b.in / "cal.json").string()), std::string::npos) << what;
    EXPECT_NE(rb.err.find(v.key), std::string::npos) << what;
    EXPECT_EQ(rb.out, "") << what;
    EXPECT_EQ(snapshot(b.work), before) << what;
  }
}

// Issue 34, --out: a safety stop leaves a complete folder marked "completed": false even when
// a plot cannot be drawn: the stop's cause is the error (exit 1), the plot a warning. gnuplot is
// /bin/false here, so every plot fails.
TEST(BadInput, ASafetyStopWhosePlotCannotBeDrawnStillLeavesTheFolder) {
  const Dirs d = make_dirs("stop_plot_fails");
  fs::create_directories(d.in / "bin");
  fs::create_symlink("/bin/false", d.in / "bin" / "gnuplot");
  std::vector<std::string> argv;
  // A clock wider than the workspace: the calibration passes, the exercise stops at 1.4 s.
  const auto r = run_cli(d,
                         {"clock", "--no-db", "--device", "cbm-motus", "--set",
                          "exercise.clock.radius_m=0.3", "--out", "{OUT}", "--json"},
                         &argv, {"PATH=" + (d.in / "bin").string() + ":/usr/bin:/bin"}, {}, 120.0);
  const std::string what = describe(argv, r);
  ASSERT_TRUE(r.started) << what;
  EXPECT_EQ(r.exit_code, 1) << what;
  EXPECT_NE(r.err.find("safety stop"), std::string::npos) << what;
  EXPECT_NE(r.err.find("outside the workspace limit"), std::string::npos) << what;
  EXPECT_NE(r.err.find("clock exercise aborted"), std::string::npos) << what;
  EXPECT_NE(r.err.find("warning: clock.png not drawn"), std::string::npos) << what;
  // The last line is the stop's cause, not the plot's failure.
  const std::string last = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
  EXPECT_NE(last.find("clock exercise aborted"), std::string::npos) << what;
  EXPECT_EQ(r.out, "") << what;
  for (const auto& s : kRawTexts) EXPECT_EQ(r.err.find(s), std::string::npos) << what;
  ASSERT_TRUE(fs::is_regular_file(d.out() / "metadata.json")) << what;
  const auto meta = nlohmann::json::parse(read_text(d.out() / "metadata.json"));
  EXPECT_FALSE(meta["completed"].get<bool>()) << meta.dump(2).substr(0, 400);
  EXPECT_TRUE(fs::is_regular_file(d.out() / "clock.csv")) << what;
  EXPECT_TRUE(fs::is_regular_file(d.out() / "calibration.json")) << what;
  EXPECT_FALSE(fs::exists(d.out() / "clock.png")) << what;
  EXPECT_FALSE(fs::exists(d.out() / "clock_plot.csv")) << what;  // the failed plot's data
  for (const auto& f : list_files(d.out()))
    EXPECT_FALSE(has_ext(f, {".gp", ".dat", ".log", ".tmp"})) << "left in --out: " << f;
  std::set<std::string> top;
  for (const auto& e : fs::directory_iterator(d.work)) top.insert(e.path().filename().string());
  EXPECT_EQ(top, std::set<std::string>{"out"}) << what;
}

// --- Issue 34: a calibration of another unit, and `rehab devices` with a broken folder ---------

/// Runs `args` (exit 0 expected) and returns its JSON result's calibration_unit_matches.
nlohmann::json unit_verdict(const Dirs& d, const std::vector<std::string>& args, std::string& err) {
  std::vector<std::string> argv;
  const auto r = run_cli(d, args, &argv, {}, {}, 300.0);
  err = r.err;
  EXPECT_EQ(r.exit_code, 0) << describe(argv, r);
  if (r.exit_code != 0 || !nlohmann::json::accept(r.out)) return "no result";
  const auto j = nlohmann::json::parse(r.out);
  return j.contains("calibration_unit_matches") ? j["calibration_unit_matches"]
                                                : nlohmann::json("absent");
}

TEST(BadInput, CalibrationOfAnotherUnitWarnsAndSaysSo) {
  struct Run {
    std::string kind;
    std::vector<std::string> args;
  };
  // The records are made on seed 1; each experiment runs on seed 2 (another unit), then on
  // seed 1 (the same unit).
  const std::vector<Run> runs = {
      {"friction", {"clock"}},
      {"exo", {"passive", "--device", "tti-exo"}},
      {"crosstalk", {"wall"}},
  };
  for (const auto& run : runs) {
    const Dirs d = make_dirs("unit_" + run.kind);
    write_record(d, run.kind, [](nlohmann::ordered_json&) {});
    ASSERT_FALSE(HasFailure());
    std::string err;
    auto args = run.args;
    for (const char* a : {"--calibration", "{IN}/cal.json", "--no-db", "--json", "--seed"})
      args.push_back(a);
    auto other = args;
    other.push_back("2");
    const std::string device = made_record(run.kind)["device"].get<std::string>();
    EXPECT_EQ(unit_verdict(d, other, err), nlohmann::json(false)) << run.kind << "\n" << err;
    EXPECT_NE(
        err.find("warning: the calibration record " + (d.in / "cal.json").string() +
                 " was made on " + device + " seed 1, but this run drives " + device + " seed 2"),
        std::string::npos)
        << run.kind << "\n"
        << err;
    auto same = args;
    same.push_back("1");
    EXPECT_EQ(unit_verdict(d, same, err), nlohmann::json(true)) << run.kind << "\n" << err;
    EXPECT_EQ(err.find("warning"), std::string::npos) << run.kind << "\n" << err;
  }
}

TEST(UdpTransportCli, ACalibrationOfAnotherUnitWarnsAndSaysSo) {
  // Across the UDP transport the unit is the one the sim-server reports when the episode is
  // accepted (its --seed): the record of seed 1 on a server of seed 2 is another unit's, on a
  // server of seed 1 the same unit's.
  const Dirs d = make_dirs("unit_transport");
  write_record(d, "friction", [](nlohmann::ordered_json&) {});
  ASSERT_FALSE(HasFailure());
  const auto dev = rehab::model::load_device("cbm-motus");
  for (const uint64_t server_seed : {2, 1}) {
    rehab::task::SimServerOptions so;
    so.seed = server_seed;
    so.episodes = 1;
    rehab::task::SimServer server(dev, so);
    std::atomic<bool> stop{false};
    std::thread serving([&] { server.serve(stop); });
    std::string err;
    const auto verdict =
        unit_verdict(d,
                     {"clock", "--robot", "udp://127.0.0.1:" + std::to_string(server.port()),
                      "--calibration", "{IN}/cal.json", "--no-db", "--json"},
                     err);
    stop = true;
    serving.join();
    EXPECT_EQ(verdict, nlohmann::json(server_seed == 1)) << err;
    const bool warned = err.find("was made on cbm-motus seed 1, but this run drives cbm-motus "
                                 "seed 2") != std::string::npos;
    EXPECT_EQ(warned, server_seed != 1) << err;
  }
}

TEST(BadInput, CalibrationOfAnotherUnitInMetadataAndOldRecordsStayReadable) {
  const Dirs d = make_dirs("unit_metadata");
  write_record(d, "friction", [](nlohmann::ordered_json&) {});
  ASSERT_FALSE(HasFailure());
  std::string err;
  // --out: metadata.json's result says it too.
  EXPECT_EQ(unit_verdict(d,
                         {"clock", "--calibration", "{IN}/cal.json", "--seed", "3", "--no-db",
                          "--json", "--out", "{OUT}"},
                         err),
            nlohmann::json(false))
      << err;
  const auto meta = nlohmann::json::parse(read_text(d.out() / "metadata.json"));
  EXPECT_EQ(meta["result"]["calibration_unit_matches"], nlohmann::json(false)) << meta.dump();
  // A record of the format before the unit field (rehab-calibration/1): read, with a warning
  // that the unit is unknown, and null in the JSON.
  write_record(d, "friction", [](nlohmann::ordered_json& j) {
    j.erase("unit");
    j["format"] = "rehab-calibration/1";
  });
  EXPECT_EQ(unit_verdict(d, {"clock", "--calibration", "{IN}/cal.json", "--no-db", "--json"}, err),
            nlohmann::json(nullptr))
      << err;
  EXPECT_NE(err.find("warning: the calibration record " + (d.in / "cal.json").string() +
                     " names no unit"),
            std::string::npos)
      << err;
  // Without --calibration (calibrated in this run) the result has no such key.
  EXPECT_EQ(unit_verdict(d, {"backdrive", "--no-db", "--json"}, err), nlohmann::json("absent"))
      << err;
}

TEST(BadInput, DevicesListsGoodAndBrokenFolders) {
  const Dirs d = make_dirs("devices_broken");
  const fs::path devs = d.in / "devs";
  fs::create_directories(devs);
  fs::copy(fs::path(kDevices) / "cbm-motus", devs / "mine", fs::copy_options::recursive);
  fs::copy(fs::path(kDevices) / "cbm-motus", devs / "bent", fs::copy_options::recursive);
  replace(devs / "bent" / "device.yaml", "task_axes: xy", "task_axes: xx");
  const std::vector<std::string> env = {"REHAB_DEVICE_PATH=" + devs.string()};
  std::vector<std::string> argv;
  auto r = run_cli(d, {"devices", "--json"}, &argv, env);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  const auto j = nlohmann::json::parse(r.out);
  std::set<std::string> good, broken;
  for (const auto& e : j["devices"]) good.insert(e["name"].get<std::string>());
  for (const auto& e : j["broken"]) {
    broken.insert(e["name"].get<std::string>());
    EXPECT_EQ(e["folder"], devs.string()) << e.dump();
    EXPECT_NE(e["problem"].get<std::string>().find("kinematics.task_axes"), std::string::npos)
        << e.dump();
  }
  EXPECT_TRUE(good.count("mine")) << r.out;
  EXPECT_TRUE(good.count("cbm-motus")) << r.out;  // the built-in ones are still listed
  EXPECT_FALSE(good.count("bent")) << r.out;
  EXPECT_EQ(broken, std::set<std::string>{"bent"}) << r.out;
  r = run_cli(d, {"devices"}, &argv, env);
  ASSERT_EQ(r.exit_code, 0) << describe(argv, r);
  EXPECT_NE(r.out.find("  mine  (2 DoF)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  bent  BROKEN: " + (devs / "bent" / "device.yaml").string()),
            std::string::npos)
      << r.out;
  // `rehab check` is where the broken one fails.
  r = run_cli(d, {"check", "--device", "bent"}, &argv, env);
  EXPECT_EQ(r.exit_code, 2) << describe(argv, r);
  EXPECT_NE(r.err.find("kinematics.task_axes"), std::string::npos) << describe(argv, r);
  EXPECT_EQ(snapshot(d.work), std::set<std::string>{});
}

}  // namespace
