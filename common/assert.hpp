// One assert macro for programmer errors (broken invariants), with a replaceable handler.
//
// Asserts stay on in every build: a broken invariant on a flying board must stop
// the estimator loudly rather than feed NaNs to a controller. Expected conditions
// (bad input, full pools, timeouts) are never asserted: they return a Status.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace swba {

// Called with the failed expression, the location and an optional message (may be null).
// The default prints to stderr and aborts. A handler that returns lets execution continue
// past the assert: only tests should install one.
using AssertHandler = void (*)(const char* expr, const char* file, int line, const char* msg);

namespace detail {
inline void DefaultAssertHandler(const char* expr, const char* file, int line,
                                 const char* msg) {
  std::fprintf(stderr, "swba: assertion failed: %s at %s:%d%s%s\n", expr, file, line,
               msg ? ": " : "", msg ? msg : "");
  std::abort();
}
inline AssertHandler g_assert_handler = &DefaultAssertHandler;
}  // namespace detail

// Installs `handler` (null restores the default) and returns the previous one.
inline AssertHandler SetAssertHandler(AssertHandler handler) noexcept {
  AssertHandler previous = detail::g_assert_handler;
  detail::g_assert_handler = handler ? handler : &detail::DefaultAssertHandler;
  return previous;
}

inline void AssertFailed(const char* expr, const char* file, int line, const char* msg) noexcept {
  detail::g_assert_handler(expr, file, line, msg);
}

}  // namespace swba

#define SWBA_ASSERT_MSG(cond, msg)                                              \
  do {                                                                          \
    if (__builtin_expect(!(cond), 0)) ::swba::AssertFailed(#cond, __FILE__, __LINE__, msg); \
  } while (0)
#define SWBA_ASSERT(cond) SWBA_ASSERT_MSG(cond, nullptr)
