// Global operator new/delete that count heap allocations, so tests can assert that a real-time
// function allocates nothing. Linked into the test binary only.
#include "alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace rehab::test {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  rehab::test::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  rehab::test::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
