// Helpers shared by the unit tests.
#pragma once

#include <catch2/catch.hpp>

#include <cstdio>
#include <random>
#include <string>
#include <sys/stat.h>

#include "common/alloc_guard.hpp"
#include "common/status.hpp"

namespace swba::test {

// ../shared/data beside the checkout (set by CMake), or $SWBA_DATA_DIR.
inline std::string DataDir() {
  const char* env = std::getenv("SWBA_DATA_DIR");
  return env != nullptr ? std::string(env) : std::string(SWBA_SHARED_DATA_DIR);
}
inline bool PathExists(const std::string& p) {
  struct stat st{};
  return ::stat(p.c_str(), &st) == 0;
}

// The whole file as a string ("" when it cannot be read).
inline std::string ReadFile(const std::string& path) {
  std::string s;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) s.append(buf, n);
    std::fclose(f);
  }
  return s;
}

// Deterministic random source: every test run sees the same numbers.
inline std::mt19937_64& Rng() {
  static std::mt19937_64 rng(0x5eedba11u);
  return rng;
}
inline double Uniform(double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(Rng());
}

}  // namespace swba::test

// Skips the rest of a test case when real data is absent; ctest reports it as skipped
// (the tests are registered with SKIP_REGULAR_EXPRESSION "SWBA-SKIP").
#define SWBA_REQUIRE_DATA(path)                                                          \
  do {                                                                                   \
    if (!::swba::test::PathExists(path)) {                                               \
      std::printf("SWBA-SKIP: real data not found at %s (clone ../shared beside the "    \
                  "checkout or set SWBA_DATA_DIR)\n",                                    \
                  std::string(path).c_str());                                            \
      return;                                                                            \
    }                                                                                    \
  } while (0)

#define REQUIRE_OK(expr)                                        \
  do {                                                          \
    const ::swba::Status st_ = (expr);                          \
    INFO(st_.ToText().c_str);                                   \
    REQUIRE(st_.ok());                                          \
  } while (0)

// Asserts that the scope made no allocation, printing the offending call sites.
#define REQUIRE_NO_ALLOCATIONS(scope)                                                   \
  do {                                                                                  \
    const auto violations_ = (scope).Violations();                                      \
    (scope).Close();                                                                    \
    if (violations_ != 0) {                                                             \
      const void* callers_[::swba::alloc_guard::kMaxRecordedCallers];                   \
      const std::size_t n_ = ::swba::alloc_guard::RecordedCallers(                      \
          callers_, ::swba::alloc_guard::kMaxRecordedCallers);                          \
      for (std::size_t i_ = 0; i_ < n_; ++i_) std::printf("  allocation from %p\n", callers_[i_]); \
    }                                                                                   \
    ::swba::alloc_guard::ResetViolations();                                             \
    REQUIRE(violations_ == 0u);                                                         \
  } while (0)
