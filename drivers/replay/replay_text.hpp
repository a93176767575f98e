// The text side of the dataset replay: files read whole at Open, lines iterated in place,
// numbers, stamps and the few YAML values of EuRoC's sensor.yaml. Open-time only (ReadText
// allocates its buffer); nothing here is used per frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"

namespace swba::drivers::replay_text {

// A regular file (its size in *size when given).
bool Exists(const char* path, std::size_t* size = nullptr);
bool IsDir(const char* path);

// Reads a whole text file into buf (NUL-terminated). Init-time only: allocates.
Status ReadText(const char* path, InitBuffer<char>* buf);

// Iterates the lines of a NUL-terminated buffer in place (replaces '\n' by '\0').
struct Lines {
  char* p;
  int line = 0;
  char* Next() {
    if (p == nullptr || *p == '\0') return nullptr;
    char* start = p;
    char* nl = std::strchr(p, '\n');
    if (nl != nullptr) {
      *nl = '\0';
      p = nl + 1;
    } else {
      p = nullptr;
    }
    std::size_t n = std::strlen(start);
    while (n > 0 && (start[n - 1] == '\r' || start[n - 1] == ' ' || start[n - 1] == '\t')) start[--n] = '\0';
    ++line;
    return start;
  }
};

// Parses up to max numbers from text (separators: spaces, commas, brackets); returns count.
int ParseNumbers(const char* text, double* out, int max);

// "1403715273.26214" -> ns, exact in the digits given (no double rounding of the epoch).
// False beyond +-hal::kMaxTimestampNs (the seconds would overflow int64 nanoseconds).
bool ParseSecondsToNs(const char* text, std::int64_t* out, const char** end_out);

// Finds `key:` in a YAML-ish text and parses the numbers after it (through the closing ']').
int YamlNumbers(const char* text, const char* key, double* out, int max);

}  // namespace swba::drivers::replay_text
