#pragma once
// Counts heap allocations made by this test executable: replaces global
// operator new/delete. Include in exactly one translation unit (the test's).
//
//   cotrack_test::AllocationCounter count;   // starts counting
//   solver.solve(...);
//   CHECK(count.allocations() == 0);

#include <cstddef>
#include <cstdlib>
#include <new>

// These replacements pair malloc with free by design; with sanitizers GCC inlines
// them and would flag the (correct) pairing as mismatched.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace cotrack_test {
inline long g_allocations = 0;

/// Number of operator-new calls since construction.
class AllocationCounter {
 public:
  AllocationCounter() : start_(g_allocations) {}
  long allocations() const { return g_allocations - start_; }

 private:
  long start_;
};
}  // namespace cotrack_test

void* operator new(std::size_t size) {
  ++cotrack_test::g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++cotrack_test::g_allocations;
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
