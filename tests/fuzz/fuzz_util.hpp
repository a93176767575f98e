// Shared by the fuzz targets of tests/fuzz/ (see docs/fuzzing.md).
//
// Each fuzz_<target>.cpp defines LLVMFuzzerTestOneInput. It is linked two ways: with
// libFuzzer (clang, SWBA_FUZZ=ON, build-fuzz/) to search for crashes, and with
// replay_main.cpp into an ordinary ctest executable that runs it over every committed corpus
// and regression input (tests/fuzz.cmake), so a crash once found stays fixed.
//
// A target checks invariants, not only "no crash": a broken one prints what and where and
// aborts, which libFuzzer reports as a crash and ctest as a failure.
#pragma once

#include <unistd.h>

#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#define FUZZ_CHECK(cond, ...)                                                        \
  do {                                                                               \
    if (!(cond)) {                                                                   \
      std::fprintf(stderr, "fuzz invariant broken at %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      std::fprintf(stderr, __VA_ARGS__);                                             \
      std::fprintf(stderr, "\n");                                                    \
      std::abort();                                                                  \
    }                                                                                \
  } while (0)

namespace swba::fuzz {

// A fixed path per process for readers that take a file name: /tmp/swba_fuzz_<pid>_<name>.
inline std::string TempPath(const char* name) {
  return "/tmp/swba_fuzz_" + std::to_string(static_cast<long>(::getpid())) + "_" + name;
}

inline void WriteFile(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  FUZZ_CHECK(f != nullptr, "cannot create %s", path.c_str());
  if (!text.empty()) FUZZ_CHECK(std::fwrite(text.data(), 1, text.size(), f) == text.size(), "short write");
  std::fclose(f);
}

// Inputs that hold several files separate them by a line "@@@" (see docs/fuzzing.md):
// "a\n@@@\nb" -> {"a", "b"}. Missing sections are empty.
inline std::vector<std::string> SplitSections(const std::uint8_t* data, std::size_t size, std::size_t count) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (out.size() + 1 < count) {
    const std::size_t at = all.find("\n@@@\n", pos);
    if (at == std::string::npos) break;
    out.push_back(all.substr(pos, at + 1 - pos));
    pos = at + 5;
  }
  out.push_back(pos <= all.size() ? all.substr(pos) : std::string());
  while (out.size() < count) out.emplace_back();
  return out;
}

// |a - b| <= tol without the signed overflow of a - b (stamps may be anything).
inline bool Within(std::int64_t a, std::int64_t b, std::int64_t tol) {
  const std::uint64_t d = a >= b ? static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b)
                                 : static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
  return tol >= 0 && d <= static_cast<std::uint64_t>(tol);
}

// What happened to an input, printed when SWBA_FUZZ_VERBOSE is set (the replay tests set it,
// so a corpus that stopped reaching the accepted path shows in the test log).
inline void Note(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
inline void Note(const char* fmt, ...) {
  static const bool verbose = std::getenv("SWBA_FUZZ_VERBOSE") != nullptr;
  if (!verbose) return;
  va_list args;
  va_start(args, fmt);
  std::fprintf(stderr, "  ");
  std::vfprintf(stderr, fmt, args);
  std::fprintf(stderr, "\n");
  va_end(args);
}

// True when a fixed-size char field holds a NUL (a C string that fits).
template <std::size_t N>
bool Terminated(const char (&s)[N]) {
  return std::memchr(s, '\0', N) != nullptr;
}

}  // namespace swba::fuzz
