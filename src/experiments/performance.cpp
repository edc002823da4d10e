#include "rehab/experiments/performance.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "rehab/core/random.hpp"
#include "rehab/experiments/controller_cases.hpp"
#include "rehab/experiments/faults.hpp"
#include "rehab/experiments/fortineau/bounce.hpp"
#include "rehab/experiments/fortineau/stability_map.hpp"
#include "rehab/experiments/rehab_exos/crosstalk.hpp"
#include "rehab/experiments/rehab_exos/haptic_rendering.hpp"
#include "rehab/experiments/rehab_exos/natural_frequencies.hpp"
#include "rehab/experiments/rehab_exos/transparency.hpp"
#include "rehab/experiments/ugurlu/exo.hpp"
#include "rehab/experiments/zollo/apparent_mass.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/model/device_schema.hpp"
#include "rehab/model/kdl_chain.hpp"
#include "rehab/model/mujoco_util.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/udp_transport.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/sim_server.hpp"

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

// Times every probed update [ns] into storage sized when it is made (the steady clock; its own
// read, about 20 ns, is included). Real-time safe.
class TimingProbe final : public UpdateProbe {
 public:
  explicit TimingProbe(size_t capacity) { ns_.reserve(capacity); }
  void before() override { t0_ = Clock::now(); }
  void after() override {
    const auto t1 = Clock::now();
    if (ns_.size() < ns_.capacity())
      ns_.push_back(std::chrono::duration<double, std::nano>(t1 - t0_).count());
  }
  std::vector<double>& times() { return ns_; }

 private:
  Clock::time_point t0_;
  std::vector<double> ns_;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return v[k];
}

struct TimedExperiment {
  std::string device, command, scale;
  std::function<void()> run;
};

// Every experiment command of the devices, with the arguments its command uses by default
// (apps/rehab/cmd_*.cpp); the calibrations first, their records passed on as --calibration
// would pass them.
std::vector<TimedExperiment> timed_experiments(const std::vector<std::string>& devices) {
  std::vector<TimedExperiment> list;
  const uint64_t seed = 1;
  for (const auto& name : devices) {
    auto dev = std::make_shared<const model::Device>(model::load_device(name));
    auto add = [&](const std::string& command, std::function<void()> run,
                   const std::string& scale = "") {
      list.push_back({name, command, scale, std::move(run)});
    };
    const auto& p = dev->params;
    if (model::has_feature(*dev, "zollo_calibration")) {  // cbm-motus (Zollo 2011)
      auto rec = std::make_shared<CalibrationRecord>();
      add("identify", [=] { *rec = run_calibration(*dev, seed, true); });
      add("clock", [=] {
        const auto f = rec->friction_model();
        run_clock(*dev, seed, &f, "");
      });
      add("backdrive", [=] { run_backdrive(*dev, seed, rec->friction_model(), true); });
      add("constrained", [=] { run_constrained(*dev, seed, *rec, 1.0, 100.0, 10.0); });
      add("apparent-mass", [=] {
        run_apparent_mass(*dev, seed, *rec, p.non_negative("controller.desired_mass_kg"),
                          ForceSourceKind::kCurrent);
      });
    } else if (model::has_feature(*dev, "ramp_identification")) {  // tti-exo (Ugurlu 2015)
      auto cal = std::make_shared<ExoCalibration>();
      add("identify", [=] { *cal = identify_exo_friction(*dev, seed).calibration(); });
      add("passive", [=] { run_passive(*dev, seed, true, *cal); });
      add("active", [=] { run_active(*dev, seed, true, *cal); });
      add("assist", [=] {
        run_assist(*dev, seed, AssistMode::kFull, p.non_negative("exercise.assist.load_kg"), false,
                   *cal);
      });
    } else if (model::has_feature(*dev, "bounce")) {  // youbot-planar (Fortineau 2020)
      add("bounce", [=] { run_bounce(*dev, seed, 120.0, false); });
      add("stability-map", [=] { run_stability_map(*dev, seed); });
    } else if (model::has_feature(*dev, "crosstalk_identification")) {  // rehab-exos
      auto cal = std::make_shared<CrosstalkCalibration>();
      add("natural-frequencies", [=] { run_natural_frequencies(*dev, seed); });
      add("identify", [=] { *cal = identify_crosstalk(*dev, seed); });
      add("sine-test", [=] { run_sine_test(*dev, seed, p.number("controller.jtfc.alpha"), *cal); });
      add("wall", [=] { run_wall(*dev, seed, control::TorqueLaw::kJtfc1, 40000.0, 10.0, *cal); });
      add(
          "transparency",
          [=] {
            TransparencyOptions o;
            o.subjects = 2;
            o.repetitions = 2;
            run_transparency(*dev, seed, o, *cal);
          },
          "2 people x 2 circles (default 10 x 10)");
    }
    // The campaign's two wall-clock cases (the real-time loop's overrun, the sim-server's
    // blackout) run at 1 x by design; the factor is the in-process cases'.
    std::vector<std::string> in_process;
    for (const auto& c : fault_case_names())
      if (c != "deadline_overrun" && c != "communication_blackout") in_process.push_back(c);
    add(
        "faults", [=] { run_fault_campaign(*dev, seed, in_process); },
        "the in-process cases (deadline_overrun and communication_blackout run on the wall "
        "clock)");
  }
  return list;
}

}  // namespace

std::vector<std::string> realtime_experiments(const std::vector<std::string>& devices) {
  std::vector<std::string> names;
  for (const auto& e : timed_experiments(devices)) names.push_back(e.device + "/" + e.command);
  return names;
}

std::vector<RealtimeFactor> realtime_factors(
    const std::vector<std::string>& devices,
    const std::function<void(const RealtimeFactor&)>& done) {
  std::vector<RealtimeFactor> out;
  for (const auto& e : timed_experiments(devices)) {
    RealtimeFactor r;
    r.name = e.device + "/" + e.command;
    r.physics_hz = 1.0 / model::load_device(e.device).config.physics_timestep_s;
    r.scale = e.scale;
    const double s0 = sim::integrated_physics_seconds();
    const auto t0 = Clock::now();
    e.run();
    r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    r.simulated_s = sim::integrated_physics_seconds() - s0;
    r.factor = r.wall_s > 0.0 ? r.simulated_s / r.wall_s : 0.0;
    out.push_back(r);
    if (done) done(r);
  }
  return out;
}

UdpRoundTrip udp_round_trip(const model::Device& dev, long ticks) {
  const auto& cfg = dev.config;
  task::SimServerOptions so;
  so.port = 0;
  so.episodes = 1;
  so.round_trip_capacity = static_cast<size_t>(ticks) + 16;
  task::SimServer server(dev, so);
  std::atomic<bool> stop{false};
  std::thread th([&] { server.serve(stop); });
  UdpRoundTrip r;
  r.device = cfg.name;
  r.rate_hz = 1.0 / cfg.control_period_s;
  {
    runtime::UdpRobot robot(cfg, "udp://127.0.0.1:" + std::to_string(server.port()));
    const VecJ q0 = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
    robot.reset(q0);
    Command cmd;
    cmd.mode = cfg.native_command_mode();
    cmd.value = VecJ::Zero(cfg.dofs);
    for (long k = 0; k < ticks; ++k) {
      robot.read();
      robot.write(cmd);
    }
    robot.bye();
    r.frames_lost = static_cast<long>(robot.frames_lost());
  }
  th.join();
  const auto& rt = server.stats().round_trip_us;
  r.samples = static_cast<long>(rt.size());
  r.ticks = static_cast<long>(server.stats().ticks);
  r.median_us = median(rt);
  r.p99_us = percentile(rt, 0.99);
  r.max_us = rt.empty() ? 0.0 : *std::max_element(rt.begin(), rt.end());
  return r;
}

UpdateTime update_time(const model::Device& dev, const std::string& controller, long updates) {
  // Five runs of a fifth of the ticks each: the median of their medians, so that a burst of
  // other work on a shared machine during one run does not move the figure.
  constexpr int kBlocks = 5;
  const long per_block = std::max(updates / kBlocks, 100L);
  const double seconds = static_cast<double>(per_block) * dev.config.control_period_s;
  UpdateTime r;
  r.device = dev.config.name;
  r.controller = controller;
  std::vector<double> block_medians, all;
  for (int b = 0; b < kBlocks; ++b) {
    TimingProbe probe(static_cast<size_t>(per_block) + 1);
    const auto run = run_controller_case(dev, controller, 1, seconds, probe);
    r.updates += run.updates;
    r.tripped = r.tripped || run.tripped;
    auto& t = probe.times();
    // The first updates size what reset() left and warm the caches: not the steady state.
    const size_t skip = std::min(t.size(), static_cast<size_t>(10));
    t.erase(t.begin(), t.begin() + static_cast<long>(skip));
    block_medians.push_back(median(t));
    all.insert(all.end(), t.begin(), t.end());
  }
  r.median_us = median(block_medians) * 1e-3;
  r.p99_us = percentile(all, 0.99) * 1e-3;
  std::vector<double> clock(1000);
  for (auto& c : clock) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    c = std::chrono::duration<double, std::nano>(b - a).count();
  }
  r.clock_us = median(clock) * 1e-3;
  return r;
}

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
  // Both start each block at rest at mid-range and hold it against gravity, so that they do the
  // same kind of motion (none to speak of, and no joint limit reached): the bare model with the
  // gravity at q0 as a constant applied force, the plant with the command that asks its drives
  // for the nominal gravity at q0 (a velocity drive: zero velocity, which its loop holds). The
  // plant's extra work is its drives, friction, sensors, latency line and truth.
  const VecJ q0 = 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
  model::RobotModel nominal(cfg, 1.0);
  nominal.update(q0, VecJ::Zero(cfg.dofs));
  Command cmd;
  cmd.mode = cfg.native_command_mode();
  cmd.value = VecJ::Zero(cfg.dofs);
  if (cmd.mode != Command::Mode::kJointVelocity)
    cmd.value = nominal.gravity().cwiseQuotient(cfg.effort_per_command());
  auto prepare_plant = [&] {
    plant.reset(q0);
    plant.write(cmd);
  };
  auto prepare_bare = [&] {
    mj_resetData(bare.get(), data.get());
    for (int j = 0; j < cfg.dofs; ++j) data->qpos[bare->jnt_qposadr[j]] = q0[j];
    mj_forward(bare.get(), data.get());
    for (int j = 0; j < cfg.dofs; ++j)
      data->qfrc_applied[bare->jnt_dofadr[j]] = data->qfrc_bias[bare->jnt_dofadr[j]];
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
