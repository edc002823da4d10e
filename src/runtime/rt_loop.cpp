#include "rehab/runtime/rt_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>

#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/estimation/filters.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::runtime {

void validate(const RtLoopOptions& o) {
  // Written so that NaN fails each check.
  if (!(o.period_s > 0.0 && o.period_s <= 1.0))
    throw ConfigError("", "rt_loop.period_s",
                      "the period must be in (0, 1] s, not " + std::to_string(o.period_s));
  if (!(o.slots >= 1 && o.slots <= kMaxRtLoopSlots))
    throw ConfigError("", "rt_loop.slots",
                      "the number of ticks must be in 1.." + std::to_string(kMaxRtLoopSlots) +
                          ", not " + std::to_string(o.slots));
  if (!(o.max_consecutive_misses >= 1))
    throw ConfigError("", "rt_loop.max_consecutive_misses",
                      "must be at least 1, not " + std::to_string(o.max_consecutive_misses));
  if (!(o.priority >= 1 && o.priority <= 99))
    throw ConfigError(
        "", "rt_loop.priority",
        "the SCHED_FIFO priority must be in 1..99, not " + std::to_string(o.priority));
}

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const auto n = static_cast<double>(sorted.size());
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * n);
  const auto i = static_cast<size_t>(std::max(rank, 1.0)) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

TimingStats timing_stats(std::vector<double> samples) {
  std::sort(samples.begin(), samples.end());
  TimingStats s;
  s.p50 = percentile(samples, 50.0);
  s.p99 = percentile(samples, 99.0);
  s.max = samples.empty() ? 0.0 : samples.back();
  return s;
}

void spin_for(double seconds) {
  const int64_t until = detail::now_ns() + static_cast<int64_t>(seconds * 1e9);
  while (detail::now_ns() < until) {
  }
}

namespace detail {

int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_ns(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  // An absolute sleep interrupted by a signal is simply resumed to the same instant.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

namespace {

std::string errno_text(int e) {
  // std::generic_category's message is thread-safe (strerror is not).
  return std::error_code(e, std::generic_category()).message();
}

// Touches a stack area so that the loop's deeper calls do not page-fault on it (mlockall
// MCL_FUTURE locks new pages, but faulting them in still costs microseconds in the loop).
void prefault_stack() {
  constexpr size_t kBytes = 64 * 1024;
  volatile unsigned char buf[kBytes];
  for (size_t i = 0; i < kBytes; i += 4096) buf[i] = 0;
  static_cast<void>(buf[0]);  // a volatile read: the writes above are kept
}

}  // namespace

RealtimeScope::RealtimeScope(bool enable, int priority) {
  if (!enable) return;
  std::string refused;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    status_.mlockall = true;
  } else {
    const int e = errno;
    refused += "mlockall: " + errno_text(e) +
               (e == ENOMEM || e == EPERM ? " (memlock limit or no CAP_IPC_LOCK)" : "");
  }
  sched_param old{};
  if (pthread_getschedparam(pthread_self(), &old_policy_, &old) == 0) {
    old_priority_ = old.sched_priority;
    sched_param sp{};
    sp.sched_priority = priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // returns the errno
    if (e == 0) {
      status_.sched_fifo = true;
      status_.priority = priority;
      restore_sched_ = true;
    } else {
      refused += std::string(refused.empty() ? "" : "; ") + "SCHED_FIFO priority " +
                 std::to_string(priority) + ": " + errno_text(e) +
                 (e == EPERM ? " (rtprio limit or no CAP_SYS_NICE)" : "");
    }
  }
  if (!refused.empty())
    status_.warning = "real-time setup refused (" + refused + "); running with normal scheduling" +
                      (status_.mlockall ? "" : " and pageable memory") +
                      ", so timing is less regular. To grant it: sudo setcap "
                      "cap_sys_nice,cap_ipc_lock+ep on the binary, or rtprio and memlock in "
                      "/etc/security/limits.conf (docs/RUNTIME.md)";
  prefault_stack();
}

RealtimeScope::~RealtimeScope() {
  if (restore_sched_) {
    sched_param sp{};
    sp.sched_priority = old_priority_;
    pthread_setschedparam(pthread_self(), old_policy_, &sp);
  }
  if (status_.mlockall) munlockall();
}

void summarize(const LoopRecord& rec, RtLoopResult& res) {
  const auto n = static_cast<size_t>(res.ticks_run);
  std::vector<double> period, compute;
  period.reserve(n);
  compute.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    compute.push_back(static_cast<double>(rec.end[i] - rec.start[i]) * 1e-3);
    if (i > 0) period.push_back(static_cast<double>(rec.start[i] - rec.start[i - 1]) * 1e-3);
  }
  res.period_us = timing_stats(std::move(period));
  res.compute_us = timing_stats(std::move(compute));
}

}  // namespace detail

// --- the simulated device's tick -----------------------------------------------------------------

namespace {

// The posture hold of current and torque drives (see SimulatedHoldTick). Real-time safe.
class PostureHold final : public control::Controller {
 public:
  PostureHold(const model::DeviceConfig& cfg, model::RobotModel& model, const VecJ& q0)
      : model_(model), map_(cfg), q0_(q0) {
    const int n = cfg.dofs;
    const VecJ zero = VecJ::Zero(n);
    model_.update(q0_, zero);
    const double w = 2.0 * kPi * SimulatedHoldTick::kHoldHz;
    kp_.resize(n);
    kd_.resize(n);
    step_.resize(n);
    for (int j = 0; j < n; ++j) {
      const double m = model_.mass_matrix()(j, j);
      kp_[j] = m * w * w;
      kd_[j] = 2.0 * m * w;
      // Half the supervisor's rate limit, so that the hold never trips it by itself.
      step_[j] = cfg.safety.max_effort_rate.size() == n
                     ? 0.5 * cfg.safety.max_effort_rate[j] * cfg.control_period_s
                     : std::numeric_limits<double>::infinity();
    }
    zero_ = zero;
    reset();
  }
  void reset() override {
    tau_.setZero(q0_.size());
    applied_.setZero(q0_.size());
    cmd_.value.setZero(q0_.size());
  }
  const Command& update(const control::RobotState& s, const control::Reference&) override {
    model_.update(s.q, zero_);  // gravity only
    tau_ = model_.gravity() + kp_.cwiseProduct(q0_ - s.q) - kd_.cwiseProduct(s.qd);
    for (int j = 0; j < tau_.size(); ++j)
      tau_[j] = std::clamp(tau_[j], applied_[j] - step_[j], applied_[j] + step_[j]);
    map_.to_command(tau_, cmd_);
    map_.applied_effort(tau_, applied_);  // the saturated effort: the next step's base
    return cmd_;
  }
  const VecJ& effort() const override { return tau_; }

 private:
  model::RobotModel& model_;
  control::ActuatorMap map_;
  VecJ q0_, kp_, kd_, step_, zero_, tau_, applied_;
  Command cmd_;
};

VecJ mid_range(const model::DeviceConfig& cfg) {
  return 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
}

}  // namespace

struct SimulatedHoldTick::Impl {
  Impl(const model::Device& dev, uint64_t seed)
      : cfg(dev.config),
        plant(cfg, sim::draw_unit(dev, seed), seed),
        model(cfg),
        safety(cfg),
        q0(mid_range(cfg)) {
    const int n = cfg.dofs;
    plant.reset(q0);
    velocity.reset(n, dev.params.positive("controller.velocity_filter_hz"), cfg.control_period_s);
    if (cfg.native_command_mode() == Command::Mode::kJointVelocity) {
      hold_velocity.mode = Command::Mode::kJointVelocity;
      hold_velocity.value.setZero(n);
    } else {
      hold = std::make_unique<PostureHold>(cfg, model, q0);
    }
    state.q.setZero(n);
    state.qd.setZero(n);
    ref.joint_space = true;
    ref.q = q0;
    ref.qd.setZero(n);
    ref.qdd.setZero(n);
    safety.reset();
  }

  bool tick() {
    const Measurements& meas = plant.read();
    const VecJ& qd = velocity.update(meas.q);
    state.t = meas.t;
    state.q = meas.q;
    state.qd = qd;
    state.meas = &meas;
    const Command& cmd = hold ? hold->update(state, ref) : hold_velocity;
    plant.write(safety.filter(meas, qd, cmd));
    for (int j = 0; j < q0.size(); ++j) max_dev = std::max(max_dev, std::abs(meas.q[j] - q0[j]));
    for (int s = 0; s < plant.substeps(); ++s) plant.step();
    return !safety.tripped();
  }

  void deadline_stop(long misses, long limit) {
    const Measurements& meas = plant.read();
    safety.trip_external(TripCause::kDeadlineMiss, static_cast<double>(misses),
                         static_cast<double>(limit), meas.t);
    // A tripped supervisor returns the safe state's command whatever it is given.
    plant.write(safety.filter(meas, velocity.value(), hold_velocity));
  }

  model::DeviceConfig cfg;
  sim::SimulatedRobot plant;
  model::RobotModel model;
  SafetySupervisor safety;
  VecJ q0;
  estimation::VelocityEstimator velocity;
  std::unique_ptr<PostureHold> hold;
  Command hold_velocity;
  control::RobotState state;
  control::Reference ref;
  double max_dev = 0.0;
};

SimulatedHoldTick::SimulatedHoldTick(const model::Device& dev, uint64_t seed)
    : impl_(std::make_unique<Impl>(dev, seed)) {}
SimulatedHoldTick::~SimulatedHoldTick() = default;
bool SimulatedHoldTick::operator()() {
  return impl_->tick();
}
void SimulatedHoldTick::deadline_stop(long misses, long limit) {
  impl_->deadline_stop(misses, limit);
}
bool SimulatedHoldTick::tripped() const {
  return impl_->safety.tripped();
}
const TripRecord& SimulatedHoldTick::trip() const {
  return impl_->safety.record();
}
const VecJ& SimulatedHoldTick::start_configuration() const {
  return impl_->q0;
}
double SimulatedHoldTick::simulated_time() const {
  return impl_->plant.time();
}
double SimulatedHoldTick::max_deviation() const {
  return impl_->max_dev;
}
int SimulatedHoldTick::substeps() const {
  return impl_->plant.substeps();
}

}  // namespace rehab::runtime
