// The guard in front of cv::FileStorage's YAML reader (config_tree_yaml.cpp, calibration_yaml.cpp).
//
// tests/fuzz found that OpenCV 4.6's YAML parser never returns on some malformed text, e.g.
// " d: n\n0x\n- 1" (an indented first line, then a line indented less) and "----/kitt]\n \n,"
// (a line that is neither a key nor an item). Both readers run at start-up, so a hang there
// is a program that never starts. OpenCV cannot be interrupted, so the text is checked first
// against the small YAML subset swba's configs, Kalibr camchains and EuRoC sensor.yaml files
// use (every shipped and real file passes), and anything else is refused with its line:
//   - at most kMaxYamlBytes (real files are 0.5-3 KB);
//   - blank lines, comment lines (any bytes), a leading "%YAML" directive, "---";
//   - every other line printable ASCII, indented by spaces only, the first one in column 0;
//   - outside a [...] / {...} spanning lines, a line is "key:" / "key: value" (key of
//     letters, digits, '_', '-', '.', '/') or a sequence item "- ..."; brackets balance.
#pragma once

#include <cstddef>

#include "common/status.hpp"

namespace swba {

inline constexpr std::size_t kMaxYamlBytes = 64 * 1024;

inline Status CheckYamlForOpenCv(const char* text, std::size_t size) noexcept {
  if (size > kMaxYamlBytes) return Status(StatusCode::kCapacityExceeded, "YAML file larger than 64 KiB");
  const auto refuse = [](const char* why, int line) {
    return Status(StatusCode::kParseError, why, nullptr, Status::kNone, line);
  };
  int depth = 0;  // open [ and { carried over from earlier lines
  bool seen_content = false;
  int line = 0;
  for (std::size_t pos = 0; pos < size;) {
    ++line;
    std::size_t end = pos;
    while (end < size && text[end] != '\n') ++end;
    std::size_t last = end;  // one past the last non-blank character
    while (last > pos && (text[last - 1] == '\r' || text[last - 1] == ' ' || text[last - 1] == '\t')) --last;
    std::size_t first = pos;
    while (first < last && text[first] == ' ') ++first;
    const std::size_t next = end + 1;
    if (first == last || text[first] == '#') {
      pos = next;
      continue;  // blank or a comment
    }
    if (text[first] == '\t') return refuse("a tab in the indentation (YAML indents with spaces)", line);
    if (!seen_content && first == pos && text[first] == '%') {
      pos = next;
      continue;  // a directive (%YAML:1.0)
    }
    if (last - first == 3 && text[first] == '-' && text[first + 1] == '-' && text[first + 2] == '-') {
      pos = next;
      continue;  // a document start
    }
    for (std::size_t i = first; i < last; ++i) {
      const unsigned char c = static_cast<unsigned char>(text[i]);
      if ((c < 0x20 && c != '\t') || c > 0x7e) return refuse("only printable ASCII outside comments", line);
    }
    if (!seen_content && first != pos) return refuse("the first key must start in column 0", line);
    seen_content = true;
    if (depth == 0) {
      const bool item = text[first] == '-' && (first + 1 == last || text[first + 1] == ' ');
      if (!item) {
        std::size_t k = first;
        while (k < last && ((text[k] >= 'a' && text[k] <= 'z') || (text[k] >= 'A' && text[k] <= 'Z') ||
                            (text[k] >= '0' && text[k] <= '9') || text[k] == '_' || text[k] == '-' ||
                            text[k] == '.' || text[k] == '/')) {
          ++k;
        }
        while (k < last && text[k] == ' ') ++k;
        if (k == first || k == last || text[k] != ':' || !(k + 1 == last || text[k + 1] == ' ')) {
          return refuse("expected 'key: value', 'key:' or '- item'", line);
        }
      }
    }
    char quote = 0;
    for (std::size_t i = first; i < last; ++i) {
      const char c = text[i];
      if (quote != 0) {
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '#' && i > first && (text[i - 1] == ' ' || text[i - 1] == '\t')) break;  // a trailing comment
      if (c == '"' || c == '\'') quote = c;
      if (c == '[' || c == '{') ++depth;
      if (c == ']' || c == '}') --depth;
      if (depth < 0) return refuse("a closing bracket without its opening one", line);
      if (depth > 8) return refuse("brackets nested deeper than 8", line);
    }
    pos = next;
  }
  if (depth != 0) return refuse("an opening bracket is never closed", line);
  return Status::Ok();
}

}  // namespace swba
