// The real-data stress matrix of swba_stress: clips, playback variants, window modes, and
// what one run of swba_replay reported. Host code (std::string, std::vector).
#pragma once

#include <string>
#include <vector>

namespace swba::stress {

struct Clip {
  std::string name;    // folder under the data directory, e.g. "kitti_seq1"
  std::string option;  // swba_replay's dataset option: "--kitti" or "--euroc"
};

struct Variant {
  std::string name;               // e.g. "stride2"
  std::vector<std::string> args;  // swba_replay's playback options for it
};

// kitti_seq1 and euroc_v101_micro.
std::vector<Clip> Clips();
// stride 1 (the recording as it is), 2, 3; reverse; palindrome; start 5, 10, 20; gain 0.5, 1.5.
std::vector<Variant> Variants();
// "marginalize", "fixed".
std::vector<std::string> Modes();

// The figures of one run, as JSON tokens of its report line (numbers or "null"; "" when the
// key is missing) plus the parsed values the table and the chart use.
struct RunResult {
  std::string clip, variant, mode, args;
  int exit_code = -1;
  std::string frames, drift_pct, ate_rmse_m, closure_pct, step_ratio_mean, step_ratio_median,
      step_rot_err_mean_deg, degraded, keyframes, reinitialisations, path_length_m;
  double drift = 0.0;  // NaN when not measured
  bool has_drift = false;
  // The ground-truth path is shorter than kMinDriftPathM: the drift is not shown (the table
  // prints "-", the chart "n/a"); stress.json keeps the report's figure and says so.
  bool drift_path_too_short = false;
};

// The drift's segments are 10..50 % of the ground-truth path (docs/evaluation.md); below
// 1 cm a segment is standing still for every other figure (RPE's trans_pct, the step
// ratio), so the drift is shown only when its shortest segment reaches that: a path of
// 10 x 1 cm. Over a shorter path it divides sub-millimetre errors by millimetres.
constexpr double kMinDriftPathM = 0.1;

// The raw token after "key": in a one-line JSON object (first match; keys of the report
// line are unique), "" when absent.
std::string JsonToken(const std::string& line, const char* key);
// Fills the figures from swba_replay's stdout (its last line that starts with '{').
void ParseReport(const std::string& stdout_text, RunResult* r);

}  // namespace swba::stress
