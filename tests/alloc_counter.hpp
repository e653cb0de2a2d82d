#pragma once
// Counts the heap allocations made by this test executable at the malloc level,
// so that Eigen's allocations (std::malloc, or an aligned variant) are seen as
// well as operator new (which calls malloc). Include in exactly one translation
// unit (the test's).
//
//   cotrack_test::AllocationCounter count;   // starts counting
//   solver.solve(...);
//   CHECK(count.allocations() == 0);
//
// Without AddressSanitizer the executable replaces malloc, calloc, realloc and
// the aligned allocators, as glibc documents for replacing malloc, and forwards
// them to glibc's own (__libc_malloc, ...). AddressSanitizer owns malloc itself;
// there the count comes from its malloc hook, which sees every allocation too.

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>

namespace cotrack_test {
inline std::atomic<long> g_allocations{0};

/// Number of heap allocations (malloc-level calls) since construction.
class AllocationCounter {
 public:
  AllocationCounter() : start_(g_allocations.load()) {}
  long allocations() const { return g_allocations.load() - start_; }

 private:
  long start_;
};
}  // namespace cotrack_test

#if defined(__SANITIZE_ADDRESS__)

extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));

namespace cotrack_test::detail {
inline void count_allocation(const volatile void*, std::size_t) { ++g_allocations; }
inline void ignore_free(const volatile void*) {}
// Installed before main; 0 would mean the hook table is full, which fails the
// self-check of every test that uses the counter.
inline const int g_hook_installed = __sanitizer_install_malloc_and_free_hooks(&count_allocation, &ignore_free);
}  // namespace cotrack_test::detail

#else

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr && size != 0) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t size) noexcept {
  ++cotrack_test::g_allocations;
  return __libc_memalign(4096, size);
}
void free(void* p) noexcept { __libc_free(p); }
}

#endif

namespace cotrack_test {
/// True if the counter sees a plain malloc and an aligned allocation (the two
/// ways Eigen allocates): the check that "allocates nothing" is not blind.
/// Tests that use the counter CHECK it first.
inline bool allocation_counter_works() {
  AllocationCounter count;
  void* volatile p = std::malloc(64);  // volatile: the pair must not be elided
  std::free(p);
  const long after_malloc = count.allocations();
  void* volatile q = nullptr;
  {
    void* r = nullptr;
    if (posix_memalign(&r, 64, 256) == 0) q = r;
  }
  std::free(q);
  return after_malloc == 1 && count.allocations() == 2;
}
}  // namespace cotrack_test
