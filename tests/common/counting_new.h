#pragma once
// A counting global operator new for tests that check a real-time path does not allocate.
// Include this header in exactly one source file of a test executable: it replaces the global
// operator new/delete of that executable. Counting is off until a test switches it on.

#include <atomic>
#include <cstdlib>
#include <new>

namespace ferroclimb::test {

inline std::atomic<bool>& allocationCountingOn() {
  static std::atomic<bool> on{false};
  return on;
}
inline std::atomic<long>& allocationCount() {
  static std::atomic<long> count{0};
  return count;
}

}  // namespace ferroclimb::test

void* operator new(std::size_t size) {
  if (ferroclimb::test::allocationCountingOn().load(std::memory_order_relaxed)) {
    ferroclimb::test::allocationCount().fetch_add(1);
  }
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
