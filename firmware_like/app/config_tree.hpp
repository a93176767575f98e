// ConfigTree: a YAML file flattened into a fixed table of `dotted.key -> value` entries.
//
// cv::FileStorage reads the file (config_tree_yaml.cpp is the exception boundary: OpenCV
// throws on malformed YAML, nothing else in firmware_like is built with exceptions). The
// rest of the application reads the table without OpenCV and without exceptions, and
// `FirstUnused` reports keys nobody asked for: a typo in a config key is an error, not a
// silently ignored setting.
//
//   window:              ->  "window.mode"          text   "marginalize"
//     mode: marginalize      "window.max_keyframes" number 10
//     max_keyframes: 10      "calibration.T_right_left" numbers [16] (nested lists flattened)
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"

namespace swba::app {

struct ConfigEntry {
  static constexpr std::size_t kMaxKey = 96;
  static constexpr std::size_t kMaxText = 256;
  static constexpr std::size_t kMaxNumbers = 16;
  enum class Kind : std::uint8_t { kNumbers, kText };

  char key[kMaxKey] = {};
  Kind kind = Kind::kNumbers;
  double numbers[kMaxNumbers] = {};
  std::uint32_t count = 0;  // numbers held (a scalar is 1)
  bool is_sequence = false; // written as a YAML sequence
  char text[kMaxText] = {};
  mutable bool used = false;
};

class ConfigTree {
 public:
  static constexpr std::size_t kMaxEntries = 192;

  // Reads and flattens `path`. Errors: kNotFound (no file), kParseError (not YAML, or a
  // value that is neither numbers nor text), kCapacityExceeded (too many keys, a key
  // longer than ConfigEntry::kMaxKey, a sequence longer than kMaxNumbers, text longer than
  // kMaxText); the Status key names the entry.
  Status Load(const char* path) noexcept;
  // Builds a tree from YAML text (tests).
  Status LoadFromString(const char* yaml) noexcept;
  void Clear() noexcept { count_ = 0; }

  // The entry for `key`, or null; marks it used.
  const ConfigEntry* Find(const char* key) const noexcept;
  // True when any key starts with `prefix.` (a section is present).
  bool HasSection(const char* prefix) const noexcept;
  // The first entry nobody looked up (after parsing: an unknown key), or null.
  const ConfigEntry* FirstUnused() const noexcept;
  std::size_t size() const noexcept { return count_; }
  const ConfigEntry& entry(std::size_t i) const noexcept { return entries_[i]; }

  // Used by the YAML reader.
  ConfigEntry* Add(const char* key) noexcept;
  const char* path() const noexcept { return path_; }

 private:
  ConfigEntry entries_[kMaxEntries];
  std::size_t count_ = 0;
  char path_[256] = {};
};

}  // namespace swba::app
