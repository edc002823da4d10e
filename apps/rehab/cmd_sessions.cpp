// `rehab sessions list|show|export`: the session records every experiment leaves in the session
// database (docs/SESSIONS.md). Reads only, through a read-only view of the file that creates
// nothing beside it (SessionStore::Mode::kReadOnly); never records a trial itself. A missing,
// damaged or foreign database, an unknown id and an export target of the wrong kind are
// configuration errors (exit 2).
#include <cerrno>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/io/output.hpp"
#include "rehab/io/session_store.hpp"

namespace rehab::cli {
namespace {

struct SessionsOptions {
  std::string db;
  bool json = false;
  std::string id;
  bool session = false;
  std::string out, csv;
};

void add_db(CLI::App* app, SessionsOptions& o) {
  app->add_option("--db", o.db,
                  "session database (default $XDG_DATA_HOME/rehab/sessions.db, else "
                  "~/.local/share/rehab/sessions.db)")
      ->type_name("PATH");
}

std::string db_path(const SessionsOptions& o) {
  return o.db.empty() ? io::default_session_db_path() : o.db;
}

/// Runs a read of the store on a read-only view of the file (it creates no -wal or -shm file and
/// works in a read-only folder); a damaged file shows up as an SQLite failure here (exit 2).
template <typename Read>
auto read(const SessionsOptions& o, Read&& f) {
  return io::SessionStore::read_only(db_path(o), std::forward<Read>(f));
}

/// The export's target, checked before anything is read: --csv FILE must be a file or nothing
/// (in an existing folder), --out DIR a folder or nothing. Exit 2 naming the option otherwise.
void check_export_target(const SessionsOptions& o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!o.csv.empty()) {
    const auto st = fs::status(o.csv, ec);
    if (fs::is_directory(st))
      throw ConfigError("--csv", "", o.csv + " is a folder; --csv names the file to write");
    if (fs::exists(st) && !fs::is_regular_file(st))
      throw ConfigError("--csv", "", o.csv + " is not a regular file");
    fs::path parent = fs::path(o.csv).parent_path();
    if (parent.empty()) parent = ".";
    if (!fs::is_directory(parent, ec))
      throw ConfigError("--csv", "", "no folder " + parent.string() + " to write " + o.csv + " in");
  }
  if (!o.out.empty()) {
    const auto st = fs::status(o.out, ec);
    if (fs::exists(st) && !fs::is_directory(st))
      throw ConfigError("--out", "", o.out + " exists and is not a folder");
  }
}

int64_t parse_id(const std::string& s, const std::string& what) {
  if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
    throw ConfigError("", what, "expected a whole number >= 1, got '" + s.substr(0, 40) + "'");
  const long long v = std::strtoll(s.c_str(), nullptr, 10);
  if (v < 1) throw ConfigError("", what, "expected a whole number >= 1, got '" + s + "'");
  return v;
}

/// Seconds between two of the store's UTC times; NaN when either is missing.
double seconds_between(const nlohmann::ordered_json& a, const nlohmann::ordered_json& b) {
  auto parse = [](const nlohmann::ordered_json& j, double& t) {
    if (!j.is_string()) return false;
    const std::string s = j.get<std::string>();
    std::tm tm{};
    int ms = 0;
    if (std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                    &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &ms) != 7)
      return false;
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    t = static_cast<double>(timegm(&tm)) + ms / 1000.0;
    return true;
  };
  double ta = 0, tb = 0;
  if (!parse(a, ta) || !parse(b, tb)) return std::nan("");
  return tb - ta;
}

/// `j` as indented JSON, every line after `indent`.
std::string indented(const nlohmann::ordered_json& j, const std::string& indent) {
  std::string out = indent;
  for (char c : j.dump(2)) {
    out += c;
    if (c == '\n') out += indent;
  }
  return out;
}

std::string text_of(const nlohmann::ordered_json& j) {
  if (j.is_null()) return "-";
  if (j.is_string()) return j.get<std::string>();
  return j.dump();
}

void print_list(const nlohmann::ordered_json& j) {
  if (j["sessions"].empty()) {
    std::cout << "no sessions recorded\n";
    return;
  }
  for (const auto& s : j["sessions"]) {
    std::cout << "session " << s["id"] << "  subject " << s["subject"].get<std::string>()
              << "  started " << s["started_utc"].get<std::string>() << " (UTC)\n";
    std::cout << "  " << std::left << std::setw(7) << "trial" << std::setw(24) << "experiment"
              << std::setw(15) << "device" << std::setw(8) << "seed" << std::setw(13) << "status"
              << std::setw(26) << "started (UTC)"
              << "duration [s]\n";
    for (const auto& t : s["trials"]) {
      const double d = seconds_between(t["started_utc"], t["ended_utc"]);
      std::ostringstream dur;
      if (std::isnan(d))
        dur << "-";
      else
        dur << std::fixed << std::setprecision(1) << d;
      std::cout << "  " << std::setw(7) << t["id"].dump() << std::setw(24)
                << t["experiment"].get<std::string>() << std::setw(15)
                << t["device"].get<std::string>() << std::setw(8) << text_of(t["seed"])
                << std::setw(13) << t["status"].get<std::string>() << std::setw(26)
                << t["started_utc"].get<std::string>() << dur.str() << "\n";
    }
  }
}

void print_trial(const nlohmann::ordered_json& t, const std::string& indent) {
  const double d = seconds_between(t["started_utc"], t["ended_utc"]);
  std::cout << indent << "trial " << t["id"] << " (session " << t["session_id"] << ", subject "
            << t["subject"].get<std::string>() << ")\n";
  auto line = [&](const std::string& k, const std::string& v) {
    std::cout << indent << "  " << std::left << std::setw(18) << k << v << "\n";
  };
  line("experiment", t["experiment"].get<std::string>());
  line("device", t["device"].get<std::string>());
  line("controller",
       t["controller"].get<std::string>().empty() ? "-" : t["controller"].get<std::string>());
  line("seed", text_of(t["seed"]));
  line("status", t["status"].get<std::string>());
  line("started (UTC)", text_of(t["started_utc"]));
  line("ended (UTC)", text_of(t["ended_utc"]));
  if (!std::isnan(d)) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << d << " s";
    line("duration", s.str());
  }
  line("software version", t["software_version"].get<std::string>());
  std::string argv;
  for (const auto& a : t["command_line"]) argv += (argv.empty() ? "" : " ") + text_of(a);
  line("command line", argv.empty() ? "-" : argv);
  line("calibration used",
       t["calibration_id"].is_null() ? "-" : "stored calibration " + t["calibration_id"].dump());
  const auto& smp = t["samples"];
  line("time series", smp["rows"].dump() + " rows x " + std::to_string(smp["columns"].size()) +
                          " columns in " + smp["chunks"].dump() + " chunks");
  if (t["safety_events"].empty()) {
    line("safety events", "none");
  } else {
    std::cout << indent << "  safety events\n";
    for (const auto& e : t["safety_events"])
      std::cout << indent << "    " << e["time_utc"].get<std::string>() << " (UTC)  "
                << e["cause"].get<std::string>() << "\n";
  }
  std::cout << indent << "  metrics\n" << indented(t["metrics"], indent + "    ") << "\n";
  std::cout << indent << "  parameters\n" << indented(t["parameters"], indent + "    ") << "\n";
}

}  // namespace

void register_sessions(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "sessions",
      "the session records: every experiment is stored as a trial (status, parameters, seed, "
      "version, UTC times, metrics, safety events) in an SQLite file, grouped in one session per "
      "subject and UTC day (docs/SESSIONS.md)");
  sub->require_subcommand(1);

  auto lo = std::make_shared<SessionsOptions>();
  auto* list = sub->add_subcommand("list", "every session with its trials");
  add_db(list, *lo);
  list->add_flag("--json", lo->json, "print exactly one JSON object on stdout");
  list->callback([lo] {
    const auto j = read(*lo, [](const io::SessionStore& s) { return s.list_json(); });
    if (lo->json)
      print_json(j);
    else
      print_list(j);
  });

  auto so = std::make_shared<SessionsOptions>();
  auto* show = sub->add_subcommand(
      "show", "one trial in full (parameters, version, times, metrics, safety events)");
  add_db(show, *so);
  show->add_option("ID", so->id,
                   "trial id (from `rehab sessions list`), or session id with --session")
      ->required();
  show->add_flag("--session", so->session, "ID is a session: show it with each of its trials");
  show->add_flag("--json", so->json, "print exactly one JSON object on stdout");
  show->callback([so] {
    const int64_t id = parse_id(so->id, so->session ? "session id" : "trial id");
    const auto j = read(*so, [&](const io::SessionStore& s) {
      return so->session ? s.session_json(id) : s.trial_json(id);
    });
    if (so->json) {
      print_json(j);
      return;
    }
    if (!so->session) {
      print_trial(j, "");
      return;
    }
    std::cout << "session " << j["id"] << "  subject " << j["subject"].get<std::string>()
              << "  started " << j["started_utc"].get<std::string>() << " (UTC)\n";
    for (const auto& t : j["trials"]) print_trial(t, "  ");
  });

  auto eo = std::make_shared<SessionsOptions>();
  auto* exp = sub->add_subcommand(
      "export",
      "CSV files for MATLAB or pandas: DIR/sessions.csv, trials.csv (scalar metrics as columns, "
      "all metrics and parameters as JSON), safety_events.csv, calibrations.csv and "
      "samples/trial_ID.csv; or --csv FILE: trials.csv alone. Written to temporary names and "
      "renamed: an error leaves no partial file");
  add_db(exp, *eo);
  auto* out = exp->add_option("--out", eo->out, "folder of the CSV files (created if missing)")
                  ->type_name("DIR");
  auto* csv =
      exp->add_option("--csv", eo->csv, "write only the trials table to FILE")->type_name("FILE");
  out->excludes(csv);
  exp->add_flag("--json", eo->json, "print the files written as one JSON object");
  exp->callback([eo] {
    if (eo->out.empty() && eo->csv.empty())
      throw ConfigError("", "--out", "give --out DIR (all tables) or --csv FILE (trials)");
    check_export_target(*eo);
    std::vector<std::string> written;
    if (!eo->out.empty()) {
      // Everything is read (and checked consistent) first; export_csv then writes what was read.
      const auto tables = read(*eo, [](const io::SessionStore& s) { return s.export_tables(); });
      written = io::SessionStore::write_export(tables, eo->out);
      for (auto& w : written) w = eo->out + "/" + w;
    } else {
      const auto tables = read(*eo, [](const io::SessionStore& s) { return s.export_tables(); });
      for (const auto& [name, content] : tables)
        if (name == "trials.csv") io::write_file_atomic(eo->csv, content);
      written.push_back(eo->csv);
    }
    if (eo->json) {
      print_json({{"files", written}});
      return;
    }
    std::cout << "wrote " << written.size() << " file(s):\n";
    for (const auto& w : written) std::cout << "  " << w << "\n";
  });
}

}  // namespace rehab::cli
