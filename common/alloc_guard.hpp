// The allocation guard: counts every heap allocation of the process.
//
// Linking the `swba_alloc_guard` object library into an executable replaces every
// global operator new/delete overload (plain, array, sized, aligned, nothrow) and
// interposes malloc/calloc/realloc/free/aligned_alloc/posix_memalign/memalign
// (glibc's documented malloc replacement: libc's own internal calls, e.g. strdup or
// fopen, come through these too). Under AddressSanitizer, which owns the allocator,
// the counts come from the sanitizer's malloc hooks instead.
//
// While a NoAllocScope is open (or Forbid() is in force) each allocation is also
// recorded as a violation with its caller's address, so a test can fail with the
// number of offending calls and where they came from. Set SWBA_ALLOC_GUARD_ABORT=1
// in the environment to abort at the first violation (for a debugger backtrace).
#pragma once

#include <cstddef>
#include <cstdint>

namespace swba::alloc_guard {

// True when the interposer is linked into this executable.
bool Installed() noexcept;

// Allocations (of any kind) since process start; never decreases.
std::uint64_t AllocationCount() noexcept;
std::uint64_t DeallocationCount() noexcept;

// Forbidden mode: nesting counter. While > 0 every allocation is a violation.
void Forbid() noexcept;
void Allow() noexcept;
std::uint64_t ViolationCount() noexcept;

constexpr std::size_t kMaxRecordedCallers = 8;
// Up to kMaxRecordedCallers return addresses of the first violations since the last Reset.
std::size_t RecordedCallers(const void** out, std::size_t max) noexcept;
void ResetViolations() noexcept;

// RAII: forbids allocation for its lifetime and reports what happened inside it.
class NoAllocScope {
 public:
  NoAllocScope() noexcept
      : allocations_at_start_(AllocationCount()), violations_at_start_(ViolationCount()) {
    Forbid();
  }
  ~NoAllocScope() {
    if (open_) Allow();
  }
  NoAllocScope(const NoAllocScope&) = delete;
  NoAllocScope& operator=(const NoAllocScope&) = delete;

  // Ends the forbidden period early (e.g. before the test framework allocates).
  void Close() noexcept {
    if (open_) {
      Allow();
      open_ = false;
      allocations_in_scope_ = AllocationCount() - allocations_at_start_;
    }
  }
  // Allocations made inside the scope so far (or up to Close()).
  std::uint64_t Allocations() const noexcept {
    return open_ ? AllocationCount() - allocations_at_start_ : allocations_in_scope_;
  }
  std::uint64_t Violations() const noexcept { return ViolationCount() - violations_at_start_; }

 private:
  std::uint64_t allocations_at_start_;
  std::uint64_t violations_at_start_;
  std::uint64_t allocations_in_scope_ = 0;
  bool open_ = true;
};

}  // namespace swba::alloc_guard
