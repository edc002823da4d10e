#include "rehab/experiments/performance.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "rehab/core/random.hpp"
#include "rehab/model/kdl_chain.hpp"
#include "rehab/model/mujoco_util.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::experiments {
namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

// Seconds for `calls` calls of f.
template <typename F>
double time_calls(F&& f, int calls) {
  const auto t0 = Clock::now();
  for (int i = 0; i < calls; ++i) f(i);
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Calls per repetition so that the slower side takes about min_time_s; then interleaved
// repetitions of ours and theirs, each block after its side's (untimed) preparation.
template <typename A, typename B, typename PA, typename PB>
SideBySide side_by_side(const std::string& device, A&& ours, B&& theirs, const BenchOptions& o,
                        PA&& prepare_ours, PB&& prepare_theirs) {
  int calls = 16;
  for (;;) {
    prepare_ours();
    const double ta = time_calls(ours, calls);
    prepare_theirs();
    const double tb = time_calls(theirs, calls);
    if (calls >= (1 << 24) || std::max(ta, tb) >= o.min_time_s) break;
    calls *= 2;
  }
  std::vector<double> a, b, r;
  for (int k = 0; k < o.repetitions; ++k) {
    prepare_ours();
    const double ta = time_calls(ours, calls) / calls;
    prepare_theirs();
    const double tb = time_calls(theirs, calls) / calls;
    a.push_back(ta * 1e9);
    b.push_back(tb * 1e9);
    r.push_back(ta / tb);
  }
  return {device, median(a), median(b), median(r), o.repetitions, calls};
}

// A set of states within the device's ranges (seeded), cycled through by both sides.
struct States {
  std::vector<VecJ> q, qd;
  States(const model::DeviceConfig& cfg, int count) {
    core::RandomStream rng(5, 13);
    for (int k = 0; k < count; ++k) {
      VecJ a(cfg.dofs), b(cfg.dofs);
      for (int j = 0; j < cfg.dofs; ++j) {
        const double lo = cfg.safety.joint_position_min[j], hi = cfg.safety.joint_position_max[j];
        a[j] = lo + (hi - lo) * rng.uniform();
        b[j] = cfg.safety.max_joint_velocity[j] * rng.symmetric();
      }
      q.push_back(a);
      qd.push_back(b);
    }
  }
};

}  // namespace

SideBySide model_vs_kdl(const model::Device& dev, const BenchOptions& o) {
  model::RobotModel ours(dev.config);
  model::KdlChain kdl(ours);
  const States s(dev.config, 64);
  double sink = 0.0;
  auto a = [&](int i) {
    ours.update(s.q[i & 63], s.qd[i & 63]);
    sink += ours.mass_matrix()(0, 0);
  };
  auto b = [&](int i) {
    kdl.update(s.q[i & 63], s.qd[i & 63]);
    sink += kdl.mass_matrix()(0, 0);
  };
  auto none = [] {};
  auto r = side_by_side(dev.config.name, a, b, o, none, none);
  if (!std::isfinite(sink)) r.ratio = std::nan("");  // keeps the work observable
  return r;
}

SideBySide plant_vs_mj_step(const model::Device& dev, const BenchOptions& o) {
  const auto& cfg = dev.config;
  sim::SimulatedRobot plant(cfg, sim::draw_unit(dev, 1), 1);
  const auto bare = model::build_device_model(cfg, 1.0);
  model::MjDataPtr data(mj_makeData(bare.get()));
  // Both start each block at rest at mid-range and integrate it under a zero command (the same
  // kind of motion: they fall under gravity); the plant's extra work is its drives, friction,
  // sensors, latency line and truth.
  const VecJ q0 = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
  Command cmd;
  cmd.mode = cfg.native_command_mode();
  cmd.value = VecJ::Zero(cfg.dofs);
  auto prepare_plant = [&] {
    plant.reset(q0);
    plant.write(cmd);
  };
  auto prepare_bare = [&] {
    mj_resetData(bare.get(), data.get());
    for (int j = 0; j < cfg.dofs; ++j) data->qpos[bare->jnt_qposadr[j]] = q0[j];
    mj_forward(bare.get(), data.get());
  };
  double sink = 0.0;
  auto a = [&](int) {
    plant.step();
    sink += plant.truth().q[0];
  };
  auto b = [&](int) {
    mj_step(bare.get(), data.get());
    sink += data->qpos[0];
  };
  auto r = side_by_side(cfg.name, a, b, o, prepare_plant, prepare_bare);
  if (!std::isfinite(sink)) r.ratio = std::nan("");
  return r;
}

}  // namespace rehab::experiments
