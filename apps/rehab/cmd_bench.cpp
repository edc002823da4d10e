// `rehab bench`: the side-by-side speed ratios of experiments/performance.hpp in one process
// (docs/PERFORMANCE.md): RobotModel against Orocos KDL on the same chain, one plant step against
// a bare mj_step of the same model, for every built-in device.
#include <iomanip>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/performance.hpp"

namespace rehab::cli {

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
  sub->add_flag("--json", *json, "print exactly one JSON object on stdout");
  sub->add_option("--repetitions", *reps, "interleaved repetitions per pair (default 15)")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--device", *devices, "only these built-in devices (repeatable); default all");
  sub->callback([json, reps, devices] {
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
    for (const auto& name : names) {
      const auto dev = model::load_device(name);
      const auto a = experiments::model_vs_kdl(dev, o);
      const auto b = experiments::plant_vs_mj_step(dev, o);
      kdl[name] = a.ratio;
      step[name] = b.ratio;
      details[name] = {{"model_vs_kdl", detail(a)}, {"plant_vs_mj_step", detail(b)}};
    }
    const nlohmann::ordered_json j = {
        {"model_vs_kdl", kdl},
        {"plant_vs_mj_step", step},
        {"details", details},
        {"machine", {{"hardware_threads", std::thread::hardware_concurrency()}}},
        {"units", {{"ratio", "ours / theirs (median)"}, {"ours_ns", "ns per call"}}}};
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
  });
}

}  // namespace rehab::cli
