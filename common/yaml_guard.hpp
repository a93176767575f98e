// The guard in front of cv::FileStorage's YAML reader (config_tree_yaml.cpp, calibration_yaml.cpp).
//
// tests/fuzz found that OpenCV 4.6's YAML parser never returns on some malformed text: the
// first content line indented and a later line indented less (" d: n\n0x\n- 1",
// " -]\n0  -"). Both readers run at start-up, so a hang there is a program that never starts.
// The guard refuses, before OpenCV sees it: a file larger than kMaxYamlBytes (real configs
// and calibrations are 0.5-3 KB), and a top level that does not start in column 0 (which
// makes a dedent below the root impossible). Valid swba, Kalibr and EuRoC files all pass.
#pragma once

#include <cstddef>

#include "common/status.hpp"

namespace swba {

inline constexpr std::size_t kMaxYamlBytes = 64 * 1024;

inline Status CheckYamlForOpenCv(const char* text, std::size_t size) noexcept {
  if (size > kMaxYamlBytes) {
    return Status(StatusCode::kCapacityExceeded, "YAML file larger than 64 KiB");
  }
  std::size_t pos = 0;
  int line = 0;
  while (pos < size) {
    ++line;
    std::size_t end = pos;
    while (end < size && text[end] != '\n') ++end;
    std::size_t first = pos;
    while (first < end && (text[first] == ' ' || text[first] == '\t' || text[first] == '\r')) ++first;
    const bool content = first < end && text[first] != '#' && text[first] != '%' &&
                         !(end - first >= 3 && text[first] == '-' && text[first + 1] == '-' && text[first + 2] == '-');
    if (content) {
      if (first != pos) {
        return Status(StatusCode::kParseError,
                      "the first key must start in column 0 (an indented top level can hang the YAML reader)",
                      nullptr, Status::kNone, line);
      }
      return Status::Ok();  // only the first content line needs checking
    }
    pos = end + 1;
  }
  return Status::Ok();
}

}  // namespace swba
