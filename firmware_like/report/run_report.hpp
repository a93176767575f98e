// The run report: one JSON line with the figures of a run, latency percentiles over a
// caller's buffer, and TUM trajectory lines.
//
// None of these allocate: the JSON and TUM lines are formatted into caller buffers (or
// written to a caller's FILE*), the percentiles reorder a caller's scratch copy. So the
// TUM line can be written inside the loop, pose by pose, and the report right after it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "common/status.hpp"
#include "estimator/geometry/se3.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::report {

// A figure that was not measured (no ground truth, no segment long enough, no frames):
// NaN, printed as null.
inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

// Exactly the fields of the report line, in this order.
struct RunReport {
  std::uint64_t frames = 0;             // frames processed
  std::uint64_t keyframes = 0;          // keyframes created
  double path_length_m = kNotMeasured;  // ground-truth path length [m]
  double ate_rmse_m = kNotMeasured;     // ATE RMSE after SE(3) alignment [m]
  double rpe_trans_pct = kNotMeasured;  // translational RPE [% of segment length]
  double drift_pct = kNotMeasured;      // KITTI-style translational drift [%]
  // The KITTI benchmark's sub-sequence errors (100..800 m, every 10th frame); null until
  // the ground truth's path exceeds 100 m past a start frame.
  double t_err_pct = kNotMeasured;           // translation [%]
  double r_err_deg_per_100m = kNotMeasured;  // rotation [deg/100 m]
  double frame_ms_p50 = kNotMeasured;   // per-frame latency percentiles [ms]
  double frame_ms_p99 = kNotMeasured;
  double frame_ms_max = kNotMeasured;
  std::uint64_t deadline_misses = 0;    // frames over the latency budget
  std::uint64_t allocs_after_init = 0;  // heap allocations in the run loop
  const char* mode = "";                // e.g. "marginalize" / "fixed" (JSON-escaped on output)
};

// Formats the report as one line of JSON (no trailing newline) into buf, always
// NUL-terminated. `extra_fields` (may be null or empty) is appended verbatim inside the
// object after the fixed fields, e.g. "\"dropped_frames\": 3, \"stages\": {...}"; leading
// commas/spaces are ignored, line breaks become spaces (the report stays one line).
// JsonFields below builds such a string without allocating.
// *length (optional) receives the length of the full line; kCapacityExceeded when it did
// not fit (buf then holds a truncated prefix).
Status FormatRunReportJson(const RunReport& r, const char* extra_fields, char* buf,
                           std::size_t size, std::size_t* length = nullptr) noexcept;
// The same line followed by '\n', written to f.
Status WriteRunReportJson(std::FILE* f, const RunReport& r, const char* extra_fields) noexcept;

struct LatencyStats;

// Builds `"key": value, ...` (a JSON object's inside, for `extra_fields`) in a caller
// buffer. Numbers use the shortest round-trip form; NaN/inf become null.
class JsonFields {
 public:
  JsonFields(char* buf, std::size_t size) noexcept;
  JsonFields& Number(const char* key, double v) noexcept;
  JsonFields& Integer(const char* key, std::int64_t v) noexcept;
  JsonFields& Unsigned(const char* key, std::uint64_t v) noexcept;
  JsonFields& Bool(const char* key, bool v) noexcept;
  JsonFields& String(const char* key, const char* v) noexcept;
  // "key": { ... } — fields added until EndObject go inside.
  JsonFields& BeginObject(const char* key) noexcept;
  JsonFields& EndObject() noexcept;
  // "key": {"count": n, "p50": .., "p99": .., "p999": .., "max": .., "mean": ..} (for a
  // "stages" object: one per pipeline stage); without samples the figures are null.
  JsonFields& Latency(const char* key, const LatencyStats& s) noexcept;
  const char* c_str() const noexcept { return buf_; }
  std::size_t length() const noexcept { return len_; }
  // False when the buffer was too small or objects are unbalanced.
  bool ok() const noexcept { return !overflow_ && depth_ == 0; }

 private:
  void Key(const char* key) noexcept;
  void Put(const char* s, std::size_t n) noexcept;
  void PutString(const char* s) noexcept;
  char* buf_;
  std::size_t size_;
  std::size_t len_ = 0;
  int depth_ = 0;
  bool first_ = true;
  bool overflow_ = false;
};

// Shortest round-trip decimal form of v (std::to_chars), "null" for NaN/inf. Returns the
// length written (buf is NUL-terminated; 32 bytes always suffice).
std::size_t FormatJsonNumber(double v, char* buf, std::size_t size) noexcept;

// ---- Latency percentiles ----

struct LatencyStats {
  std::size_t count = 0;       // finite samples used
  std::size_t non_finite = 0;  // samples ignored
  double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0, mean = 0.0;  // same unit as the samples
};

// Nearest-rank percentiles: the k-th smallest sample, k = ceil(p / 100 * count), k >= 1.
// Copies the finite samples to scratch (>= n doubles) and partially orders them there
// (std::nth_element); samples are not modified. n = 0 gives count = 0 and zeros.
Status ComputeLatencyStats(const double* samples, std::size_t n, double* scratch,
                           std::size_t scratch_size, LatencyStats* out) noexcept;
// One nearest-rank percentile p in [0, 100] of v[0..n) (reorders v; finite values only).
double PercentileInPlace(double* v, std::size_t n, double p) noexcept;

// Fills the trajectory / latency fields of a report (not-measured figures become NaN:
// no RPE segment long enough, no drift or KITTI segment, no latency sample).
void SetTrajectoryFields(const TrajectoryMetrics& m, RunReport* r) noexcept;
void SetLatencyFields(const LatencyStats& s, RunReport* r) noexcept;

// ---- TUM trajectory format ----

// "t tx ty tz qx qy qz qw\n": t in seconds with 9 decimals from integer nanoseconds
// (exact), the rest with 9 decimals; the format evo and the TUM tools read.
constexpr std::size_t kMaxTumLineLength = 256;
// Formats one line of T_wc into buf (NUL-terminated). kInvalidArgument for a non-finite
// pose (buf becomes ""), kCapacityExceeded if buf is too small (kMaxTumLineLength always
// suffices for |t| < 1e9 m). *length (optional): characters written, newline included.
Status FormatTumLine(std::int64_t t_ns, const SE3& T_wc, char* buf, std::size_t size,
                     std::size_t* length = nullptr) noexcept;
// A whole trajectory to a file, with a "# timestamp tx ty tz qx qy qz qw" header
// (after the loop: opens the file). Non-finite poses are skipped and counted.
Status WriteTumFile(const char* path, const std::int64_t* t_ns, const SE3* T_wc, std::size_t n,
                    std::size_t* skipped = nullptr) noexcept;

}  // namespace swba::report
