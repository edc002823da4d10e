// The lock-free hand-offs between the console's control tick and its HTTP threads
// (docs/CONSOLE.md, "Real-time design"). The tick never waits for an HTTP thread:
//  - SeqLock<T>: one writer (the tick publishes its state snapshot every tick), any number of
//    readers (state requests, the event stream); a reader retries while a write is in flight and
//    never blocks the writer. The value is copied as 64-bit words through relaxed atomics between
//    the sequence counter's fences (Boehm, "Can seqlocks get along with programming language
//    memory models?", 2012), so there is no data race.
//  - SpscRing<T, N>: a fixed ring from one producer to one consumer (the tick). The HTTP threads
//    serialise among themselves with a mutex on their side before they push; the tick only pops,
//    without a lock.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace rehab::console {

template <typename T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>, "a SeqLock value is copied word by word");
  static constexpr size_t kWords = (sizeof(T) + 7) / 8;

 public:
  SeqLock() {
    for (auto& w : words_) w.store(0, std::memory_order_relaxed);
  }
  /// The single writer. Real-time safe: no allocation, no lock, no system call.
  void store(const T& value) {
    uint64_t buf[kWords] = {};
    std::memcpy(buf, &value, sizeof(T));
    const uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: a write is in flight
    std::atomic_thread_fence(std::memory_order_release);
    for (size_t i = 0; i < kWords; ++i) words_[i].store(buf[i], std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }
  /// Any reader: a consistent copy of the last value stored.
  T load() const {
    uint64_t buf[kWords];
    for (;;) {
      const uint64_t s0 = seq_.load(std::memory_order_acquire);
      if (s0 & 1U) continue;
      for (size_t i = 0; i < kWords; ++i) buf[i] = words_[i].load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s0) break;
    }
    T value;
    std::memcpy(&value, buf, sizeof(T));
    return value;
  }

 private:
  std::atomic<uint64_t> seq_{0};
  std::array<std::atomic<uint64_t>, kWords> words_;
  static_assert(std::atomic<uint64_t>::is_always_lock_free);
};

template <typename T, size_t N>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>);
  static_assert(N >= 2 && (N & (N - 1)) == 0, "N must be a power of two");

 public:
  /// The producer: false when the ring is full (nothing is written).
  bool push(const T& v) {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == N) return false;
    slots_[head & (N - 1)] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// The consumer: false when empty. Real-time safe.
  bool pop(T& out) {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail & (N - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

 private:
  std::array<T, N> slots_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
};

}  // namespace rehab::console
