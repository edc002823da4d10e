// Heap-allocation counter for real-time tests (see alloc_counter.cpp).
#pragma once

#include <atomic>

namespace rehab::test {
extern std::atomic<long> g_allocations;

/// Counts the heap allocations made while `f` runs.
template <typename F>
long count_allocations(F&& f) {
  const long before = g_allocations.load();
  f();
  return g_allocations.load() - before;
}
}  // namespace rehab::test
