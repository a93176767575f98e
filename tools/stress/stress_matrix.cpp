#include "stress_matrix.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>

namespace swba::stress {

std::vector<Clip> Clips() { return {{"kitti_seq1", "--kitti"}, {"euroc_v101_micro", "--euroc"}}; }

std::vector<Variant> Variants() {
  return {
      {"stride1", {}},
      {"stride2", {"--stride", "2"}},
      {"stride3", {"--stride", "3"}},
      {"reverse", {"--reverse"}},
      {"palindrome", {"--palindrome"}},
      {"start5", {"--start", "5"}},
      {"start10", {"--start", "10"}},
      {"start20", {"--start", "20"}},
      {"gain0.5", {"--gain", "0.5"}},
      {"gain1.5", {"--gain", "1.5"}},
  };
}

std::vector<std::string> Modes() { return {"marginalize", "fixed"}; }

std::string JsonToken(const std::string& line, const char* key) {
  const std::string needle = std::string("\"") + key + "\": ";
  const std::size_t at = line.find(needle);
  if (at == std::string::npos) return "";
  std::size_t begin = at + needle.size();
  std::size_t end = begin;
  if (end < line.size() && line[end] == '"') {
    end = line.find('"', end + 1);
    return end == std::string::npos ? "" : line.substr(begin, end + 1 - begin);
  }
  while (end < line.size() && line[end] != ',' && line[end] != '}') ++end;
  return line.substr(begin, end - begin);
}

void ParseReport(const std::string& text, RunResult* r) {
  std::string last;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    if (nl > pos && text[pos] == '{') last = text.substr(pos, nl - pos);
    pos = nl + 1;
  }
  if (last.empty()) return;
  r->frames = JsonToken(last, "frames");
  r->keyframes = JsonToken(last, "keyframes");
  r->path_length_m = JsonToken(last, "path_length_m");
  r->drift_pct = JsonToken(last, "drift_pct");
  r->ate_rmse_m = JsonToken(last, "ate_rmse_m");
  r->closure_pct = JsonToken(last, "closure_pct");
  r->step_ratio_mean = JsonToken(last, "step_ratio_mean");
  r->step_ratio_median = JsonToken(last, "step_ratio_median");
  r->step_rot_err_mean_deg = JsonToken(last, "step_rot_err_mean_deg");
  r->degraded = JsonToken(last, "degraded");
  r->reinitialisations = JsonToken(last, "reinitialisations");
  char* end = nullptr;
  const double d = std::strtod(r->drift_pct.c_str(), &end);
  r->has_drift = !r->drift_pct.empty() && end != r->drift_pct.c_str() && std::isfinite(d);
  char* path_end = nullptr;
  const double path = std::strtod(r->path_length_m.c_str(), &path_end);
  r->drift_path_too_short = r->has_drift && path_end != r->path_length_m.c_str() && path < kMinDriftPathM;
  if (r->drift_path_too_short) r->has_drift = false;
  r->drift = r->has_drift ? d : std::nan("");
}

}  // namespace swba::stress
