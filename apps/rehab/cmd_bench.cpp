// `rehab bench`: the side-by-side speed ratios of experiments/performance.hpp in one process
// (docs/PERFORMANCE.md): RobotModel against Orocos KDL on the same chain, one plant step against
// a bare mj_step of the same model, for every built-in device.
#include <iomanip>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/experiments/controller_cases.hpp"
#include "rehab/experiments/performance.hpp"
#include "rehab/io/process.hpp"
#include "rehab/io/sweep.hpp"

namespace rehab::cli {

namespace {

struct SweepScaling {
  std::string command;
  int runs = 0;
  double serial_s = 0.0, parallel_s = 0.0, ratio = 0.0;
};

// `rehab sweep` of one short experiment over the same seeds with --jobs 1 and --jobs 2 (child
// processes of this binary, started from argument vectors): runs per second at 2 jobs over runs
// per second at 1.
SweepScaling sweep_scaling() {
  SweepScaling s;
  s.runs = 16;
  const std::vector<std::string> experiment = {"clock", "--device", "cbm-motus"};
  for (const auto& a : experiment) s.command += (s.command.empty() ? "" : " ") + a;
  auto run = [&](int jobs) {
    std::vector<std::string> argv = {
        core::rehab_executable(), "sweep",  "--seeds", std::to_string(s.runs), "--jobs",
        std::to_string(jobs),     "--json", "--"};
    argv.insert(argv.end(), experiment.begin(), experiment.end());
    const auto r = io::run_process(argv);
    if (!r.started || r.exit_code != 0)
      throw RunFailure("bench: the sweep with --jobs " + std::to_string(jobs) +
                       " failed: " + (r.started ? r.err.substr(0, 300) : r.error));
    return r.wall_s;
  };
  s.serial_s = run(1);
  s.parallel_s = run(2);
  s.ratio = s.serial_s / s.parallel_s;
  return s;
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "bench",
      "side-by-side speed, as ratios measured in one process (ours / theirs, the median of "
      "interleaved repetitions; docs/PERFORMANCE.md): model_vs_kdl, RobotModel's M, c + g, g, J "
      "against Orocos KDL's ChainDynParam and ChainJntToJacSolver on the same chain; "
      "plant_vs_mj_step, one simulated-plant step against a bare mj_step of the same MJCF; for "
      "every built-in device. JSON: model_vs_kdl and plant_vs_mj_step {device: ratio}, and "
      "details with the times [ns]");
  auto json = std::make_shared<bool>(false);
  auto reps = std::make_shared<int>(15);
  auto devices = std::make_shared<std::vector<std::string>>();
  auto updates = std::make_shared<long>(20000);
  auto quick = std::make_shared<bool>(false);
  sub->add_flag("--json", *json, "print exactly one JSON object on stdout");
  sub->add_option_function<std::string>(
         "--repetitions",
         [reps](const std::string& s) {
           *reps = static_cast<int>(parse_whole("--repetitions", s, 1, 1000));
         },
         "interleaved repetitions per pair, 1 to 1000 (default 15)")
      ->type_name("N");
  sub->add_option("--device", *devices, "only these built-in devices (repeatable); default all");
  sub->add_option_function<std::string>(
         "--updates",
         [updates](const std::string& s) {
           *updates = static_cast<long>(parse_whole("--updates", s, 100, 10000000));
         },
         "closed-loop control ticks per controller for update_us, 100 to 10^7 (default 20000)")
      ->type_name("N");
  sub->add_flag("--quick", *quick,
                "leave out realtime_factor (every experiment end to end) and sweep_scaling (two "
                "sweeps of 16 runs): the minutes of the run");
  sub->callback([json, reps, devices, updates, quick] {
    std::vector<std::string> names = *devices;
    if (names.empty()) names = model::builtin_device_names();
    experiments::BenchOptions o;
    o.repetitions = *reps;
    nlohmann::ordered_json kdl = nlohmann::ordered_json::object(),
                           step = nlohmann::ordered_json::object(),
                           details = nlohmann::ordered_json::object();
    auto detail = [](const experiments::SideBySide& r) {
      return nlohmann::ordered_json{{"ours_ns", r.ours_ns},
                                    {"theirs_ns", r.theirs_ns},
                                    {"ratio", r.ratio},
                                    {"repetitions", r.repetitions},
                                    {"calls_per_repetition", r.calls_per_repetition}};
    };
    nlohmann::ordered_json update_us = nlohmann::ordered_json::object(),
                           rtf = nlohmann::ordered_json::object();
    for (const auto& name : names) {
      const auto dev = model::load_device(name);
      const auto a = experiments::model_vs_kdl(dev, o);
      const auto b = experiments::plant_vs_mj_step(dev, o);
      kdl[name] = a.ratio;
      step[name] = b.ratio;
      details[name] = {{"model_vs_kdl", detail(a)}, {"plant_vs_mj_step", detail(b)}};
      for (const auto& c : experiments::controller_cases(dev)) {
        const auto u = experiments::update_time(dev, c.name, *updates);
        const std::string key = name + "/" + c.name;
        update_us[key] = u.median_us;
        details[key] = {{"median_us", u.median_us},    {"p99_us", u.p99_us},
                        {"clock_read_us", u.clock_us}, {"updates", u.updates},
                        {"tripped", u.tripped},        {"what", c.what}};
      }
    }
    if (!*quick)
      for (const auto& r : experiments::realtime_factors(names, [&](const auto& r) {
             if (!*json)
               std::cerr << "  " << r.name << ": " << std::lround(r.factor) << " x ("
                         << r.simulated_s << " s simulated in " << r.wall_s << " s)\n";
           })) {
        rtf[r.name] = r.factor;
        details[r.name] = {{"simulated_s", r.simulated_s},
                           {"wall_s", r.wall_s},
                           {"physics_hz", r.physics_hz},
                           {"target", r.physics_hz > 1500.0 ? 100.0 : 200.0}};
        if (!r.scale.empty()) details[r.name]["scale"] = r.scale;
      }
    nlohmann::ordered_json j = {
        {"model_vs_kdl", kdl}, {"plant_vs_mj_step", step}, {"update_us", update_us}};
    if (!*quick) j["realtime_factor"] = rtf;
    // The transport at 1 kHz: the TTI-Exo's control rate.
    const auto udp = experiments::udp_round_trip(model::load_device("tti-exo"), 5000);
    j["udp_round_trip_us"] = udp.median_us;
    details["udp_round_trip"] = {{"device", udp.device},       {"rate_hz", udp.rate_hz},
                                 {"median_us", udp.median_us}, {"p99_us", udp.p99_us},
                                 {"max_us", udp.max_us},       {"samples", udp.samples},
                                 {"ticks", udp.ticks},         {"frames_lost", udp.frames_lost}};
    if (!*quick) {
      const auto sw = sweep_scaling();
      j["sweep_scaling"] = sw.ratio;
      details["sweep_scaling"] = {{"command", sw.command},
                                  {"runs", sw.runs},
                                  {"jobs_1_s", sw.serial_s},
                                  {"jobs_2_s", sw.parallel_s},
                                  {"runs_per_s_jobs_1", sw.runs / sw.serial_s},
                                  {"runs_per_s_jobs_2", sw.runs / sw.parallel_s}};
    }
    j["details"] = details;
    j["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()}};
    j["units"] = {{"ratio", "ours / theirs (median)"},
                  {"ours_ns", "ns per call"},
                  {"update_us", "median us per controller update, closed loop"},
                  {"realtime_factor", "simulated s per wall-clock s, one thread"}};
    if (*json) {
      print_json(j);
      return;
    }
    std::cout << std::left << std::setw(16) << "device" << std::setw(28) << "model / KDL"
              << "plant step / mj_step\n";
    for (const auto& name : names) {
      const auto& d = details[name];
      std::cout << std::setw(16) << name << std::setw(28)
                << (std::to_string(d["model_vs_kdl"]["ratio"].get<double>()).substr(0, 5) + " (" +
                    std::to_string(std::lround(d["model_vs_kdl"]["ours_ns"].get<double>())) +
                    " / " +
                    std::to_string(std::lround(d["model_vs_kdl"]["theirs_ns"].get<double>())) +
                    " ns)")
                << std::to_string(d["plant_vs_mj_step"]["ratio"].get<double>()).substr(0, 5) << " ("
                << std::lround(d["plant_vs_mj_step"]["ours_ns"].get<double>()) << " / "
                << std::lround(d["plant_vs_mj_step"]["theirs_ns"].get<double>()) << " ns)\n";
    }
    std::cout << "\n"
              << std::setw(44) << "controller update (closed loop)"
              << "median / p99 [us]\n";
    for (const auto& [key, v] : update_us.items())
      std::cout << std::setw(44) << key << std::fixed << std::setprecision(2) << v.get<double>()
                << " / " << details[key]["p99_us"].get<double>() << "\n";
    if (!*quick) {
      std::cout << "\n"
                << std::setw(44) << "experiment end to end"
                << "real-time factor\n";
      for (const auto& [key, v] : rtf.items())
        std::cout << std::setw(44) << key << std::setprecision(0) << v.get<double>() << " x ("
                  << std::setprecision(1) << details[key]["simulated_s"].get<double>()
                  << " s simulated)\n";
    }
    std::cout << "\nUDP round trip on loopback (tti-exo, 1 kHz): median " << std::setprecision(1)
              << udp.median_us << " us, p99 " << udp.p99_us << " us\n";
    if (!*quick)
      std::cout << "sweep --jobs 2 / --jobs 1 runs per second: " << std::setprecision(2)
                << j["sweep_scaling"].get<double>() << "\n";
  });
}

}  // namespace rehab::cli
