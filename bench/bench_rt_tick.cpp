// Speed of one real-time tick of each built-in device (task::SimulatedHoldTick: plant read,
// velocity estimate, posture hold, supervisor, plant write, the physics substeps): the work that
// `rehab rt-loop` times as compute_us, without the loop's sleeps. Compare it with the device's
// control period (and with --rate) to see how much of each period the tick leaves free.
#include <benchmark/benchmark.h>

#include "rehab/task/hold_tick.hpp"

namespace {

void BM_RtTick(benchmark::State& st, const char* device) {
  const auto dev = rehab::model::load_device(device);
  rehab::task::SimulatedHoldTick tick(dev, 1);
  for (auto _ : st) benchmark::DoNotOptimize(tick());
  if (tick.tripped()) st.SkipWithError("the supervisor tripped");
  st.counters["substeps"] = tick.substeps();
  st.counters["control_period_us"] = dev.config.control_period_s * 1e6;
}
BENCHMARK_CAPTURE(BM_RtTick, cbm_motus, "cbm-motus");
BENCHMARK_CAPTURE(BM_RtTick, tti_exo, "tti-exo");
BENCHMARK_CAPTURE(BM_RtTick, youbot_planar, "youbot-planar");
BENCHMARK_CAPTURE(BM_RtTick, rehab_exos, "rehab-exos");

}  // namespace
