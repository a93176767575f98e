#include "drivers/replay/replay_text.hpp"

#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "hal/stereo_camera.hpp"

namespace swba::drivers::replay_text {

bool Exists(const char* path, std::size_t* size) {
  struct stat st {};
  if (::stat(path, &st) != 0 || !S_ISREG(st.st_mode)) return false;
  if (size != nullptr) *size = static_cast<std::size_t>(st.st_size);
  return true;
}
bool IsDir(const char* path) {
  struct stat st {};
  return ::stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

// Reads a whole text file into buf (NUL-terminated). Init-time only: allocates.
Status ReadText(const char* path, InitBuffer<char>* buf) {
  std::size_t size = 0;
  if (!Exists(path, &size)) return Status(StatusCode::kNotFound, "file does not exist");
  SWBA_RETURN_IF_ERROR(buf->Allocate(size + 1));
  int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status(StatusCode::kIoError, "cannot open file");
  std::size_t total = 0;
  while (total < size) {
    const ssize_t n = ::read(fd, buf->data() + total, size - total);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    total += static_cast<std::size_t>(n);
  }
  ::close(fd);
  (*buf)[total] = '\0';
  return Status::Ok();
}

// Parses up to max numbers from text (separators: spaces, commas, brackets); returns count.
int ParseNumbers(const char* text, double* out, int max) {
  int n = 0;
  const char* p = text;
  while (*p != '\0' && n < max) {
    if ((*p >= '0' && *p <= '9') || *p == '-' || *p == '+' || *p == '.') {
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p) {
        ++p;
        continue;
      }
      out[n++] = v;
      p = end;
    } else if (*p == '#') {
      break;  // comment
    } else {
      ++p;
    }
  }
  return n;
}

// "1403715273.26214" -> ns, exact in the digits given (no double rounding of the epoch).
// False beyond +-hal::kMaxTimestampNs (the seconds would overflow int64 nanoseconds).
bool ParseSecondsToNs(const char* text, std::int64_t* out, const char** end_out) {
  char* end = nullptr;
  const long long whole = std::strtoll(text, &end, 10);
  if (end == text) return false;
  constexpr long long kMaxWholeSeconds = hal::kMaxTimestampNs / 1000000000LL - 1;
  if (whole > kMaxWholeSeconds || whole < -kMaxWholeSeconds) return false;
  std::int64_t ns = static_cast<std::int64_t>(whole) * 1000000000LL;
  const char* p = end;
  if (*p == '.') {
    ++p;
    std::int64_t scale = 100000000LL;
    while (*p >= '0' && *p <= '9') {
      ns += (*p - '0') * scale;
      scale /= 10;
      ++p;
    }
  }
  *out = ns;
  if (end_out != nullptr) *end_out = p;
  return true;
}

// Finds `key:` in a YAML-ish text and parses the numbers after it (through the closing ']').
int YamlNumbers(const char* text, const char* key, double* out, int max) {
  const char* k = std::strstr(text, key);
  if (k == nullptr) return 0;
  const char* p = k + std::strlen(key);
  const char* bracket = std::strchr(p, '[');
  const char* eol = std::strchr(p, '\n');
  if (std::strcmp(key, "T_BS:") == 0) {
    const char* data = std::strstr(p, "data:");
    if (data == nullptr) return 0;
    bracket = std::strchr(data, '[');
    eol = nullptr;
  }
  if (bracket == nullptr) return ParseNumbers(p, out, max);
  if (eol != nullptr && bracket > eol) return ParseNumbers(p, out, max);  // scalar on its line
  const char* close = std::strchr(bracket, ']');
  if (close == nullptr) return 0;
  char tmp[2048];
  std::size_t len = static_cast<std::size_t>(close - bracket);
  if (len >= sizeof(tmp)) len = sizeof(tmp) - 1;
  std::memcpy(tmp, bracket + 1, len);
  tmp[len > 0 ? len - 1 : 0] = '\0';
  return ParseNumbers(tmp, out, max);
}
}  // namespace swba::drivers::replay_text
