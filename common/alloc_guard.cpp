// Implementation of common/alloc_guard.hpp; see there for what is counted and why.
//
// This file must be linked as an object into an executable (not through a static
// archive), so that its definitions win over libstdc++'s and glibc's.
#include "common/alloc_guard.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

namespace swba::alloc_guard {
namespace {

std::atomic<std::uint64_t> g_allocations{0};
std::atomic<std::uint64_t> g_deallocations{0};
std::atomic<int> g_forbid_depth{0};
std::atomic<std::uint64_t> g_violations{0};
std::atomic<std::uint64_t> g_recorded{0};
const void* g_callers[kMaxRecordedCallers];
int g_abort_on_violation = -1;  // -1: not read yet

inline void OnAllocation(const void* caller) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (g_forbid_depth.load(std::memory_order_relaxed) > 0) {
    g_violations.fetch_add(1, std::memory_order_relaxed);
    const std::uint64_t slot = g_recorded.fetch_add(1, std::memory_order_relaxed);
    if (slot < kMaxRecordedCallers) g_callers[slot] = caller;
    if (g_abort_on_violation < 0) {
      // getenv does not allocate.
      const char* v = std::getenv("SWBA_ALLOC_GUARD_ABORT");
      g_abort_on_violation = (v != nullptr && v[0] == '1') ? 1 : 0;
    }
    if (g_abort_on_violation == 1) {
      static const char kMsg[] = "swba alloc_guard: allocation in a forbidden scope\n";
      (void)!std::fwrite(kMsg, 1, sizeof(kMsg) - 1, stderr);
      std::abort();
    }
  }
}
inline void OnDeallocation(const void* p) noexcept {
  if (p != nullptr) g_deallocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

bool Installed() noexcept { return true; }
std::uint64_t AllocationCount() noexcept { return g_allocations.load(std::memory_order_relaxed); }
std::uint64_t DeallocationCount() noexcept {
  return g_deallocations.load(std::memory_order_relaxed);
}
void Forbid() noexcept { g_forbid_depth.fetch_add(1, std::memory_order_relaxed); }
void Allow() noexcept { g_forbid_depth.fetch_sub(1, std::memory_order_relaxed); }
std::uint64_t ViolationCount() noexcept { return g_violations.load(std::memory_order_relaxed); }
std::size_t RecordedCallers(const void** out, std::size_t max) noexcept {
  std::uint64_t n = g_recorded.load(std::memory_order_relaxed);
  if (n > kMaxRecordedCallers) n = kMaxRecordedCallers;
  std::size_t k = 0;
  for (; k < n && k < max; ++k) out[k] = g_callers[k];
  return k;
}
void ResetViolations() noexcept { g_recorded.store(0, std::memory_order_relaxed); }

}  // namespace swba::alloc_guard

using swba::alloc_guard::OnAllocation;
using swba::alloc_guard::OnDeallocation;

#if defined(SWBA_SANITIZER_BUILD)
// AddressSanitizer owns malloc and operator new; count through its hooks.
// Declared here rather than through <sanitizer/allocator_interface.h>, which gcc does
// not install; the symbol is in both gcc's and clang's ASan runtime.
extern "C" int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void*, std::size_t),
    void (*free_hook)(const volatile void*));
namespace {
void MallocHook(const volatile void*, std::size_t) { OnAllocation(__builtin_return_address(0)); }
void FreeHook(const volatile void* p) { OnDeallocation(const_cast<const void*>(p)); }
struct HookInstaller {
  HookInstaller() { __sanitizer_install_malloc_and_free_hooks(&MallocHook, &FreeHook); }
};
HookInstaller g_hook_installer;
}  // namespace
#else

// glibc's allocator entry points, which the interposed functions forward to.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
void* __libc_memalign(std::size_t, std::size_t);
}

namespace {
// The product is built without exceptions: a failed plain `new` (only possible at
// init, since nothing allocates afterwards) is fatal rather than a bad_alloc.
[[noreturn]] void OutOfMemory() noexcept {
  static const char kMsg[] = "swba: out of memory in operator new\n";
  (void)!std::fwrite(kMsg, 1, sizeof(kMsg) - 1, stderr);
  std::abort();
}
inline void* NewImpl(std::size_t n, const void* caller) noexcept {
  OnAllocation(caller);
  void* p = __libc_malloc(n == 0 ? 1 : n);
  return p;
}
inline void* NewAlignedImpl(std::size_t n, std::size_t align, const void* caller) noexcept {
  OnAllocation(caller);
  if (align < sizeof(void*)) align = sizeof(void*);
  return __libc_memalign(align, n == 0 ? 1 : n);
}
inline void DeleteImpl(void* p) noexcept {
  OnDeallocation(p);
  __libc_free(p);
}
}  // namespace

#define SWBA_CALLER __builtin_return_address(0)

void* operator new(std::size_t n) {
  void* p = NewImpl(n, SWBA_CALLER);
  if (p == nullptr) OutOfMemory();
  return p;
}
void* operator new[](std::size_t n) {
  void* p = NewImpl(n, SWBA_CALLER);
  if (p == nullptr) OutOfMemory();
  return p;
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return NewImpl(n, SWBA_CALLER); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return NewImpl(n, SWBA_CALLER);
}
void* operator new(std::size_t n, std::align_val_t a) {
  void* p = NewAlignedImpl(n, static_cast<std::size_t>(a), SWBA_CALLER);
  if (p == nullptr) OutOfMemory();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) {
  void* p = NewAlignedImpl(n, static_cast<std::size_t>(a), SWBA_CALLER);
  if (p == nullptr) OutOfMemory();
  return p;
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return NewAlignedImpl(n, static_cast<std::size_t>(a), SWBA_CALLER);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return NewAlignedImpl(n, static_cast<std::size_t>(a), SWBA_CALLER);
}
void operator delete(void* p) noexcept { DeleteImpl(p); }
void operator delete[](void* p) noexcept { DeleteImpl(p); }
void operator delete(void* p, std::size_t) noexcept { DeleteImpl(p); }
void operator delete[](void* p, std::size_t) noexcept { DeleteImpl(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { DeleteImpl(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { DeleteImpl(p); }
void operator delete(void* p, std::align_val_t) noexcept { DeleteImpl(p); }
void operator delete[](void* p, std::align_val_t) noexcept { DeleteImpl(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { DeleteImpl(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { DeleteImpl(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { DeleteImpl(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  DeleteImpl(p);
}

// C allocator interposition (glibc "Replacing malloc": malloc, free, calloc, realloc,
// plus the aligned variants, all forwarded to the __libc_ entry points).
extern "C" {
void* malloc(std::size_t n) {
  OnAllocation(SWBA_CALLER);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  OnAllocation(SWBA_CALLER);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  OnAllocation(SWBA_CALLER);
  return __libc_realloc(p, n);
}
void free(void* p) {
  OnDeallocation(p);
  __libc_free(p);
}
void* aligned_alloc(std::size_t align, std::size_t n) {
  OnAllocation(SWBA_CALLER);
  return __libc_memalign(align, n);
}
void* memalign(std::size_t align, std::size_t n) {
  OnAllocation(SWBA_CALLER);
  return __libc_memalign(align, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  OnAllocation(SWBA_CALLER);
  if (align < sizeof(void*) || (align & (align - 1)) != 0) return 22;  // EINVAL
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif
