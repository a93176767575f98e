// Status and Result<T>: the error vocabulary of every layer.
//
// A Status is small (24 bytes), trivially copyable and never allocates: its
// message and key are pointers to static strings. Numbers that make a message
// precise (a file's line, an element's index) travel as integers beside them.
// Expected conditions (timeouts, bad input, full pools, solver failures) are
// returned as Status; broken invariants go to SWBA_ASSERT (common/assert.hpp).
#pragma once

#include <cstdint>
#include <cstdio>
#include <new>
#include <type_traits>
#include <utility>

#include "common/assert.hpp"

namespace swba {

enum class StatusCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument,    // an input value is malformed or out of its documented range
  kOutOfRange,         // an index or a time outside what is held
  kNotFound,           // a file, key, device or handle that does not exist (or is stale)
  kParseError,         // a file or text that is not in the expected format
  kIoError,            // the OS refused a read/write/ioctl
  kTimeout,            // nothing arrived within the deadline
  kCapacityExceeded,   // a fixed capacity was hit; the documented drop/evict policy applied
  kNumericalFailure,   // a factorisation or iteration failed; state kept at its last good value
  kDeviceLost,         // a device vanished (ENODEV); recovery may follow
  kNotSupported,       // an optional operation this implementation does not offer
  kFailedPrecondition, // called in the wrong state (e.g. Start before Configure)
  kDataLoss,           // input was dropped or is incomplete (missing frame, truncated file)
};

const char* StatusCodeName(StatusCode code) noexcept;

class [[nodiscard]] Status {
 public:
  static constexpr int kNone = -1;

  constexpr Status() noexcept = default;
  constexpr Status(StatusCode code, const char* message, const char* key = nullptr,
                   int index = kNone, int line = kNone) noexcept
      : code_(code), index_(index), line_(line), message_(message), key_(key) {}

  static constexpr Status Ok() noexcept { return Status(); }

  constexpr bool ok() const noexcept { return code_ == StatusCode::kOk; }
  constexpr StatusCode code() const noexcept { return code_; }
  // Static text; never null.
  constexpr const char* message() const noexcept { return message_ ? message_ : ""; }
  // The config key / field / device the status is about, or null.
  constexpr const char* key() const noexcept { return key_; }
  // Element index inside `key` (e.g. intrinsics[2]), or kNone.
  constexpr int index() const noexcept { return index_; }
  // Line number in the input file (1-based), or kNone.
  constexpr int line() const noexcept { return line_; }

  constexpr Status WithLine(int line) const noexcept {
    return Status(code_, message_, key_, index_, line);
  }
  constexpr Status WithKey(const char* key, int index = kNone) const noexcept {
    return Status(code_, message_, key, index, line_);
  }

  // Writes "code: key[index]: message (line N)" into buf (always NUL-terminated).
  // Returns the number of characters written, excluding the NUL.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-truncation"  // truncation is the documented behaviour
#endif
  int Format(char* buf, std::size_t size) const noexcept {
    if (size == 0) return 0;
    char where[96] = "";
    if (key_ != nullptr) {
      if (index_ != kNone) {
        std::snprintf(where, sizeof(where), "%s[%d]: ", key_, index_);
      } else {
        std::snprintf(where, sizeof(where), "%s: ", key_);
      }
    }
    int n;
    if (line_ != kNone) {
      n = std::snprintf(buf, size, "%s: %s%s (line %d)", StatusCodeName(code_), where, message(),
                        line_);
    } else {
      n = std::snprintf(buf, size, "%s: %s%s", StatusCodeName(code_), where, message());
    }
    if (n < 0) n = 0;
    return static_cast<std::size_t>(n) < size ? n : static_cast<int>(size - 1);
  }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

  // For logs and test failure messages: a formatted copy in a fixed buffer.
  struct Text {
    char c_str[192];
  };
  Text ToText() const noexcept {
    Text t;
    Format(t.c_str, sizeof(t.c_str));
    return t;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  int index_ = kNone;
  int line_ = kNone;
  const char* message_ = nullptr;
  const char* key_ = nullptr;
};

inline const char* StatusCodeName(StatusCode code) noexcept {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kOutOfRange: return "out of range";
    case StatusCode::kNotFound: return "not found";
    case StatusCode::kParseError: return "parse error";
    case StatusCode::kIoError: return "I/O error";
    case StatusCode::kTimeout: return "timeout";
    case StatusCode::kCapacityExceeded: return "capacity exceeded";
    case StatusCode::kNumericalFailure: return "numerical failure";
    case StatusCode::kDeviceLost: return "device lost";
    case StatusCode::kNotSupported: return "not supported";
    case StatusCode::kFailedPrecondition: return "failed precondition";
    case StatusCode::kDataLoss: return "data loss";
  }
  return "unknown";
}

// Result<T>: a T or a non-ok Status. The value is stored inline (no heap).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(const T& value) noexcept(std::is_nothrow_copy_constructible_v<T>)  // NOLINT
      : has_value_(true) {
    new (&storage_) T(value);
  }
  Result(T&& value) noexcept(std::is_nothrow_move_constructible_v<T>)  // NOLINT
      : has_value_(true) {
    new (&storage_) T(std::move(value));
  }
  Result(Status status) noexcept : status_(status) {  // NOLINT
    SWBA_ASSERT_MSG(!status.ok(), "Result built from an ok Status carries no value");
  }
  Result(const Result& other) : status_(other.status_), has_value_(other.has_value_) {
    if (has_value_) new (&storage_) T(other.value());
  }
  Result& operator=(const Result& other) {
    if (this != &other) {
      Reset();
      status_ = other.status_;
      has_value_ = other.has_value_;
      if (has_value_) new (&storage_) T(other.value());
    }
    return *this;
  }
  ~Result() { Reset(); }

  bool ok() const noexcept { return has_value_; }
  const Status& status() const noexcept { return status_; }

  T& value() noexcept {
    SWBA_ASSERT_MSG(has_value_, "Result::value() on an error");
    return *std::launder(reinterpret_cast<T*>(&storage_));
  }
  const T& value() const noexcept {
    SWBA_ASSERT_MSG(has_value_, "Result::value() on an error");
    return *std::launder(reinterpret_cast<const T*>(&storage_));
  }
  T* operator->() noexcept { return &value(); }
  const T* operator->() const noexcept { return &value(); }
  T& operator*() noexcept { return value(); }
  const T& operator*() const noexcept { return value(); }

 private:
  void Reset() noexcept {
    if (has_value_) {
      value().~T();
      has_value_ = false;
    }
  }
  Status status_;
  bool has_value_ = false;
  alignas(T) unsigned char storage_[sizeof(T)];
};

}  // namespace swba

// Propagates a non-ok Status to the caller.
#define SWBA_RETURN_IF_ERROR(expr)          \
  do {                                      \
    const ::swba::Status swba_status_ = (expr); \
    if (!swba_status_.ok()) return swba_status_; \
  } while (0)
