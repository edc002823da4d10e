// The real-time loop: runs a tick at a fixed rate against the monotonic clock and measures how
// well it kept time (docs/RUNTIME.md, "The real-time loop").
//  - Schedule: absolute release times t0 + s P (slot s, period P), slept to with
//    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME): a late wake-up or a long tick never shifts
//    the later releases (a relative sleep would drift by every tick's work and wake-up latency).
//  - Deadline: a tick released at slot s must finish its work by the next release, t0 + (s+1) P.
//    It misses when its work ends after that instant.
//  - After a miss the schedule re-synchronises: the next tick is released at the first slot
//    still in the future; the slots that went by are skipped (counted), never run late in a
//    burst to catch up (a burst of back-to-back ticks would hand the plant commands at the wrong
//    times and overrun again).
//  - Policy: max_consecutive_misses missed deadlines in a row stop the loop (a safety stop: the
//    caller puts the device in its safe state); one tick that meets its deadline resets the
//    count.
//  - Real-time setup (optional): mlockall(MCL_CURRENT | MCL_FUTURE) and SCHED_FIFO for the
//    calling thread. When the process may not (EPERM, or a memlock limit), the loop runs anyway
//    with one warning in the result; the thread's scheduling is restored and memory unlocked
//    after the run.
//  - No allocation inside the loop: the per-tick time stamps live in arrays sized before the
//    first tick (and locked with them); the statistics are computed after the last tick.
// The tick is any callable, called as tick(k) with the index k of the tick among those run
// (long) or as tick(); it returns void, or bool (false stops the loop: e.g. the supervisor
// tripped). It must be real-time safe itself; the loop adds no allocation, lock or system call
// besides clock_gettime and clock_nanosleep.
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace rehab::runtime {

struct RtLoopOptions {
  double period_s = 0.001;  ///< tick period P [s], (0, 1]
  /// Scheduled ticks (slots): the run lasts slots x period_s of wall-clock time whatever is
  /// skipped; 1 .. kMaxRtLoopSlots.
  long slots = 1000;
  /// Consecutive missed deadlines that stop the loop (>= 1); a device's
  /// safety.max_deadline_misses.
  int max_consecutive_misses = 20;
  bool realtime = true;  ///< try mlockall and SCHED_FIFO (never fails if they are refused)
  int priority = 80;     ///< SCHED_FIFO priority, 1..99
};

/// 10 kHz for 600 s: the time stamps take 16 bytes per slot (96 MB at this limit).
inline constexpr long kMaxRtLoopSlots = 6'000'000;

/// ConfigError (key "rt_loop.<field>") unless every field is in range.
void validate(const RtLoopOptions& o);

/// What the real-time setup obtained.
struct RealtimeStatus {
  bool mlockall = false;    ///< memory locked (no page faults in the loop)
  bool sched_fifo = false;  ///< the loop's thread ran under SCHED_FIFO
  int priority = 0;         ///< its SCHED_FIFO priority (0 without)
  /// One warning when something was asked for and refused (what, why, how to grant it); empty
  /// otherwise. Printed once by the CLI.
  std::string warning;
};

/// Order statistics of one timing signal [us] (0 for no samples).
struct TimingStats {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};

struct RtLoopResult {
  long ticks_run = 0;        ///< ticks whose work ran
  long slots = 0;            ///< slots scheduled (RtLoopOptions::slots)
  long skipped_slots = 0;    ///< slots passed over after misses (re-synchronisation)
  long deadline_misses = 0;  ///< ticks whose work ended after their deadline
  long max_consecutive_misses = 0;
  bool stopped_by_deadline_policy = false;
  bool stopped_by_tick = false;  ///< the tick returned false
  long stop_tick = -1;           ///< index of the last tick run when stopped early, else -1
  double stop_time_s = 0.0;      ///< end of that tick's work after t0 [s] (0 when not stopped)
  double elapsed_s = 0.0;        ///< t0 to the end of the last tick's work [s]
  /// Interval between successive tick starts (ticks_run - 1 samples; a skip shows as a
  /// multiple of the period) [us].
  TimingStats period_us;
  /// Tick start to the end of its work (ticks_run samples) [us].
  TimingStats compute_us;
  RealtimeStatus realtime;
};

/// The nearest-rank percentile of `sorted` (ascending): the smallest sample with at least p % of
/// the samples at or below it, sorted[ceil(p/100 n) - 1] (p in [0, 100]; p = 0 gives the
/// minimum). 0 for no samples.
double percentile(const std::vector<double>& sorted, double p);
/// p50, p99 and max of `samples` (any order).
TimingStats timing_stats(std::vector<double> samples);

/// Busy-waits (no sleep, no system call besides clock_gettime) for `seconds`: the fault
/// injection's overrun, and a stand-in for a tick's work in tests.
void spin_for(double seconds);

namespace detail {
int64_t now_ns();                   ///< CLOCK_MONOTONIC [ns]
void sleep_until_ns(int64_t t_ns);  ///< absolute CLOCK_MONOTONIC sleep, retried on EINTR

/// mlockall + SCHED_FIFO for the calling thread while alive (asked for only if `enable`);
/// restores the thread's scheduling and unlocks memory when destroyed.
class RealtimeScope {
 public:
  RealtimeScope(bool enable, int priority);
  ~RealtimeScope();
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;
  const RealtimeStatus& status() const { return status_; }

 private:
  RealtimeStatus status_;
  bool restore_sched_ = false;
  int old_policy_ = 0;
  int old_priority_ = 0;
};

/// The loop's preallocated record: start and end of each tick's work [ns].
struct LoopRecord {
  explicit LoopRecord(long slots) : start(slots, 0), end(slots, 0) {}
  std::vector<int64_t> start, end;
};

/// Fills the statistics of `res` from the first res.ticks_run entries of `rec` (allocates).
void summarize(const LoopRecord& rec, RtLoopResult& res);
}  // namespace detail

/// Runs `tick` at options.period_s for options.slots slots (see the top of this file). Throws
/// ConfigError for bad options (before anything runs); never because of the real-time setup.
template <typename Tick>
RtLoopResult run_rt_loop(const RtLoopOptions& options, Tick&& tick) {
  validate(options);
  RtLoopResult res;
  res.slots = options.slots;
  detail::LoopRecord rec(options.slots);  // before mlockall: locked with the rest
  {
    detail::RealtimeScope rt(options.realtime, options.priority);
    res.realtime = rt.status();
    const auto P = static_cast<int64_t>(options.period_s * 1e9 + 0.5);
    // First release one period ahead: the setup's own page faults and the first sleep do not
    // eat into tick 0.
    const int64_t t0 = detail::now_ns() + P;
    long slot = 0, k = 0, streak = 0;
    int64_t t_end = t0;
    while (slot < options.slots) {
      const int64_t release = t0 + slot * P;
      detail::sleep_until_ns(release);
      const int64_t t_start = detail::now_ns();
      bool go = true;
      if constexpr (std::is_invocable_v<Tick&, long>) {
        if constexpr (std::is_void_v<std::invoke_result_t<Tick&, long>>)
          tick(k);
        else
          go = static_cast<bool>(tick(k));
      } else {
        if constexpr (std::is_void_v<std::invoke_result_t<Tick&>>)
          tick();
        else
          go = static_cast<bool>(tick());
      }
      t_end = detail::now_ns();
      rec.start[k] = t_start;
      rec.end[k] = t_end;
      ++k;
      if (t_end > release + P) {
        ++res.deadline_misses;
        ++streak;
        if (streak > res.max_consecutive_misses) res.max_consecutive_misses = streak;
        if (streak >= options.max_consecutive_misses) {
          res.stopped_by_deadline_policy = true;
          break;
        }
        // Re-synchronise: the first slot whose release is still ahead (t_end > release + P,
        // so at least one slot is skipped).
        const long next = static_cast<long>((t_end - t0) / P) + 1;
        res.skipped_slots += (next < options.slots ? next : options.slots) - (slot + 1);
        slot = next;
      } else {
        streak = 0;
        ++slot;
      }
      if (!go) {
        res.stopped_by_tick = true;
        break;
      }
    }
    res.ticks_run = k;
    res.elapsed_s = static_cast<double>(t_end - t0) * 1e-9;
    if (res.stopped_by_deadline_policy || res.stopped_by_tick) {
      res.stop_tick = k - 1;
      res.stop_time_s = res.elapsed_s;
    }
  }
  detail::summarize(rec, res);
  return res;
}

}  // namespace rehab::runtime
