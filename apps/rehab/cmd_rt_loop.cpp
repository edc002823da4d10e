// `rehab rt-loop`: the real-time loop (runtime/rt_loop.hpp) running a simulated device's control
// tick in-process at a fixed wall-clock rate, and how well it kept time (docs/RUNTIME.md).
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "common.hpp"
#include "rehab/core/error.hpp"
#include "rehab/runtime/rt_loop.hpp"
#include "rehab/task/hold_tick.hpp"

namespace rehab::cli {
namespace {

nlohmann::ordered_json stats_json(const runtime::TimingStats& s) {
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}};
}

}  // namespace

void register_rt_loop(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "rt-loop",
      "Runs the device's control tick (plant read, velocity estimate, a posture hold, the safety "
      "supervisor, plant write, the physics substeps) in-process at a fixed wall-clock rate with "
      "absolute deadlines (clock_nanosleep), SCHED_FIFO and mlockall when permitted (one warning "
      "otherwise), and reports the tick period and compute time (p50/p99/max, us) and missed "
      "deadlines; safety.max_deadline_misses consecutive misses are a safety stop (exit 1). The "
      "wall-clock rate (--rate) may differ from the device's control rate: each tick still "
      "advances the plant by its own control period of simulated time. JSON: period_us, "
      "compute_us, deadline_misses, ticks, ... (docs/RUNTIME.md)");
  auto o = std::make_shared<CommonOptions>();
  add_common(sub, *o);
  auto rate = std::make_shared<std::optional<double>>();
  auto duration = std::make_shared<std::optional<double>>();
  auto priority = std::make_shared<std::optional<uint64_t>>();
  auto overrun_from = std::make_shared<std::optional<uint64_t>>();
  auto no_realtime = std::make_shared<bool>(false);
  add_number(sub, "--rate", *rate,
             "loop rate [Hz] (default: the device's control rate, 1 / sensing.control_period_s)",
             1.0, 10000.0);
  add_number(sub, "--duration", *duration, "run length [s], > 0 (default 10)", 0.0, 600.0);
  add_whole(sub, "--priority", *priority, "SCHED_FIFO priority, 1..99 (default 80)", 1, 99);
  sub->add_flag("--no-realtime", *no_realtime,
                "do not ask for SCHED_FIFO and mlockall (normal scheduling)");
  add_whole(sub, "--overrun-from", *overrun_from,
            "fault injection: from this tick on, every tick busy-waits 3 periods after its work "
            "(the deadline-miss policy's test; the run then ends in a safety stop)",
            0, static_cast<uint64_t>(runtime::kMaxRtLoopSlots));
  sub->callback([o, rate, duration, priority, overrun_from, no_realtime] {
    if (duration->has_value() && !(**duration > 0.0))
      throw ConfigError("", "--duration", "the run length must lie in (0, 600] s, got 0");
    const auto dev = load(*o);
    const auto& cfg = dev.config;
    const double hz = rate->value_or(1.0 / cfg.control_period_s);
    if (!(hz >= 1.0 && hz <= 10000.0))
      throw ConfigError(cfg.yaml_path, "sensing.control_period_s",
                        "the device's control rate " + std::to_string(hz) +
                            " Hz is outside 1..10000 Hz; give --rate");
    const double seconds = duration->value_or(10.0);
    runtime::RtLoopOptions opt;
    opt.period_s = 1.0 / hz;
    opt.slots = std::max(1L, std::lround(seconds * hz));
    opt.max_consecutive_misses = cfg.safety.max_deadline_misses;
    opt.realtime = !*no_realtime;
    opt.priority = static_cast<int>(priority->value_or(80));
    const long inject = overrun_from->has_value() ? static_cast<long>(**overrun_from) : -1;
    runtime::validate(opt);
    const auto out = open_output(*o);

    task::SimulatedHoldTick tick(dev, o->seed);
    const double overrun_s = 3.0 * opt.period_s;
    const auto res = record_stop(out.get(), *o, dev, "rt-loop", [&] {
      auto r = runtime::run_rt_loop(opt, [&](long k) {
        const bool ok = tick();
        if (inject >= 0 && k >= inject) runtime::spin_for(overrun_s);
        return ok;
      });
      if (!r.realtime.warning.empty())
        std::cerr << "rehab: warning: " << r.realtime.warning << "\n";
      if (r.stopped_by_deadline_policy) {
        tick.deadline_stop(r.max_consecutive_misses, opt.max_consecutive_misses);
        std::ostringstream s;
        s << "safety stop: " << r.max_consecutive_misses
          << " consecutive missed deadlines (safety.max_deadline_misses = "
          << opt.max_consecutive_misses << ") at tick " << r.stop_tick << ", " << std::fixed
          << std::setprecision(3) << r.stop_time_s
          << " s into the run; the device was put in its safe state (rt-loop aborted)";
        throw RunFailure(s.str());
      }
      if (tick.tripped())
        throw RunFailure(tick.trip().describe(cfg) + " at tick " + std::to_string(r.stop_tick) +
                         " (rt-loop aborted)");
      return r;
    });

    nlohmann::ordered_json j;
    j["period_us"] = stats_json(res.period_us);
    j["compute_us"] = stats_json(res.compute_us);
    j["deadline_misses"] = res.deadline_misses;
    j["device"] = cfg.name;
    j["rate_hz"] = hz;
    j["duration_s"] = seconds;
    j["ticks"] = res.ticks_run;
    j["slots"] = res.slots;
    j["skipped_slots"] = res.skipped_slots;
    j["max_consecutive_misses"] = res.max_consecutive_misses;
    j["max_deadline_misses"] = opt.max_consecutive_misses;
    j["stopped_by_deadline_policy"] = res.stopped_by_deadline_policy;
    j["supervisor_tripped"] = tick.tripped();
    j["sched_fifo"] = res.realtime.sched_fifo;
    j["priority"] = res.realtime.priority;
    j["mlockall"] = res.realtime.mlockall;
    j["simulated_s"] = tick.simulated_time();
    j["control_period_s"] = cfg.control_period_s;
    j["substeps"] = tick.substeps();
    j["max_posture_deviation"] = tick.max_deviation();
    note_result(j);
    if (out) {
      write_metadata(out.get(), *o, dev, "rt-loop", j);
      out->commit();
    }
    if (o->json) {
      print_json(j);
      return;
    }
    std::cout << "rt-loop on " << cfg.name << ": " << hz << " Hz for " << seconds << " s, "
              << res.ticks_run << " ticks (" << res.skipped_slots << " slots skipped), "
              << (res.realtime.sched_fifo
                      ? "SCHED_FIFO priority " + std::to_string(res.realtime.priority)
                      : std::string("normal scheduling"))
              << ", memory " << (res.realtime.mlockall ? "locked" : "not locked") << "\n"
              << std::fixed << std::setprecision(1) << std::left << std::setw(10) << ""
              << std::right << std::setw(12) << "p50 [us]" << std::setw(12) << "p99 [us]"
              << std::setw(12) << "max [us]"
              << "\n";
    const auto row = [](const char* name, const runtime::TimingStats& s) {
      std::cout << std::left << std::setw(10) << name << std::right << std::setw(12) << s.p50
                << std::setw(12) << s.p99 << std::setw(12) << s.max << "\n";
    };
    row("period", res.period_us);
    row("compute", res.compute_us);
    std::cout << "deadline misses: " << res.deadline_misses << " (longest run "
              << res.max_consecutive_misses << "; " << opt.max_consecutive_misses
              << " in a row stop the loop)\n"
              << "each tick advanced the plant by " << std::setprecision(2)
              << cfg.control_period_s * 1e3 << " ms of simulated time (" << tick.substeps()
              << " physics steps): " << std::setprecision(3) << tick.simulated_time()
              << " s simulated\n";
  });
}

}  // namespace rehab::cli
