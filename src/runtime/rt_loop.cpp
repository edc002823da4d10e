#include "rehab/runtime/rt_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <system_error>

#include "rehab/core/error.hpp"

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

}  // namespace rehab::runtime
