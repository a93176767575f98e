// Bounded text formatting for fixed buffers: truncates (always NUL-terminated) and says
// whether everything fit. Paths and descriptions longer than their buffer are cut, never
// overflowed.
#pragma once

#include <cstdarg>
#include <cstddef>
#include <cstdio>

namespace swba::app {

inline bool FormatTo(char* out, std::size_t n, const char* fmt, ...) noexcept __attribute__((format(printf, 3, 4)));
inline bool FormatTo(char* out, std::size_t n, const char* fmt, ...) noexcept {
  va_list args;
  va_start(args, fmt);
  const int w = std::vsnprintf(out, n, fmt, args);
  va_end(args);
  return w >= 0 && static_cast<std::size_t>(w) < n;
}

}  // namespace swba::app
