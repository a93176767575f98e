#include "firmware_like/report/run_report.hpp"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstring>

namespace swba::report {

namespace {

// Output to a caller buffer (truncating, counting the full length) or to a FILE*.
class Out {
 public:
  Out(char* buf, std::size_t size) noexcept : buf_(buf), size_(size) {
    if (buf_ != nullptr && size_ > 0) buf_[0] = '\0';
  }
  explicit Out(std::FILE* f) noexcept : f_(f) {}

  void Put(const char* s, std::size_t n) noexcept {
    if (f_ != nullptr) {
      if (n > 0 && std::fwrite(s, 1, n, f_) != n) io_error_ = true;
    } else if (buf_ != nullptr && size_ > 0) {
      if (len_ < size_ - 1) {
        const std::size_t room = size_ - 1 - len_;
        const std::size_t k = std::min(room, n);
        std::memcpy(buf_ + len_, s, k);
        buf_[len_ + k] = '\0';
      }
    }
    len_ += n;
  }
  void Put(const char* s) noexcept { Put(s, std::strlen(s)); }
  void Number(double v) noexcept {
    char tmp[40];
    const std::size_t n = FormatJsonNumber(v, tmp, sizeof(tmp));
    Put(tmp, n);
  }
  void Unsigned(std::uint64_t v) noexcept {
    char tmp[24];
    const auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
    Put(tmp, static_cast<std::size_t>(res.ptr - tmp));
  }
  // A JSON string literal with quotes (RFC 8259 escapes).
  void String(const char* s) noexcept {
    Put("\"", 1);
    if (s != nullptr) {
      for (const char* p = s; *p != '\0'; ++p) {
        const auto c = static_cast<unsigned char>(*p);
        if (c == '"') Put("\\\"", 2);
        else if (c == '\\') Put("\\\\", 2);
        else if (c == '\n') Put("\\n", 2);
        else if (c == '\t') Put("\\t", 2);
        else if (c == '\r') Put("\\r", 2);
        else if (c < 0x20) {
          char tmp[8];
          std::snprintf(tmp, sizeof(tmp), "\\u%04x", static_cast<unsigned>(c));
          Put(tmp, 6);
        } else {
          Put(p, 1);
        }
      }
    }
    Put("\"", 1);
  }
  std::size_t length() const noexcept { return len_; }
  bool truncated() const noexcept { return f_ == nullptr && (size_ == 0 || len_ >= size_); }
  bool io_error() const noexcept { return io_error_; }

 private:
  char* buf_ = nullptr;
  std::size_t size_ = 0;
  std::FILE* f_ = nullptr;
  std::size_t len_ = 0;
  bool io_error_ = false;
};

const char* SkipLeadingSeparators(const char* s) noexcept {
  if (s == nullptr) return "";
  while (*s == ',' || *s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') ++s;
  return s;
}

void EmitReport(Out* o, const RunReport& r, const char* extra) noexcept {
  o->Put("{\"frames\": ");
  o->Unsigned(r.frames);
  o->Put(", \"keyframes\": ");
  o->Unsigned(r.keyframes);
  o->Put(", \"path_length_m\": ");
  o->Number(r.path_length_m);
  o->Put(", \"ate_rmse_m\": ");
  o->Number(r.ate_rmse_m);
  o->Put(", \"rpe_trans_pct\": ");
  o->Number(r.rpe_trans_pct);
  o->Put(", \"drift_pct\": ");
  o->Number(r.drift_pct);
  o->Put(", \"t_err_pct\": ");
  o->Number(r.t_err_pct);
  o->Put(", \"r_err_deg_per_100m\": ");
  o->Number(r.r_err_deg_per_100m);
  o->Put(", \"frame_ms_p50\": ");
  o->Number(r.frame_ms_p50);
  o->Put(", \"frame_ms_p99\": ");
  o->Number(r.frame_ms_p99);
  o->Put(", \"frame_ms_max\": ");
  o->Number(r.frame_ms_max);
  o->Put(", \"deadline_misses\": ");
  o->Unsigned(r.deadline_misses);
  o->Put(", \"allocs_after_init\": ");
  o->Unsigned(r.allocs_after_init);
  o->Put(", \"mode\": ");
  o->String(r.mode);
  const char* e = SkipLeadingSeparators(extra);
  std::size_t n = std::strlen(e);
  while (n > 0 && (e[n - 1] == ' ' || e[n - 1] == '\n' || e[n - 1] == '\r' || e[n - 1] == '\t')) --n;
  if (n > 0) {
    o->Put(", ");
    // Line breaks become spaces so the report stays one line (outside strings they are
    // insignificant whitespace; inside strings JSON does not allow them raw anyway).
    std::size_t start = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (e[i] == '\n' || e[i] == '\r') {
        o->Put(e + start, i - start);
        o->Put(" ", 1);
        start = i + 1;
      }
    }
    o->Put(e + start, n - start);
  }
  o->Put("}");
}

}  // namespace

std::size_t FormatJsonNumber(double v, char* buf, std::size_t size) noexcept {
  if (buf == nullptr || size == 0) return 0;
  char tmp[40];
  std::size_t n;
  if (!std::isfinite(v)) {
    std::memcpy(tmp, "null", 4);
    n = 4;
  } else {
#if defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
    const auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);  // shortest round-trip
    n = static_cast<std::size_t>(res.ptr - tmp);
#else
    const int k = std::snprintf(tmp, sizeof(tmp), "%.17g", v);
    n = k > 0 ? static_cast<std::size_t>(k) : 0;
#endif
  }
  n = std::min(n, size - 1);
  std::memcpy(buf, tmp, n);
  buf[n] = '\0';
  return n;
}

Status FormatRunReportJson(const RunReport& r, const char* extra_fields, char* buf,
                           std::size_t size, std::size_t* length) noexcept {
  if (buf == nullptr || size == 0) {
    return Status(StatusCode::kInvalidArgument, "no buffer for the report", "buf");
  }
  Out o(buf, size);
  EmitReport(&o, r, extra_fields);
  if (length != nullptr) *length = o.length();
  if (o.truncated()) {
    return Status(StatusCode::kCapacityExceeded, "report line longer than the buffer", "buf");
  }
  return Status::Ok();
}

Status WriteRunReportJson(std::FILE* f, const RunReport& r, const char* extra_fields) noexcept {
  if (f == nullptr) return Status(StatusCode::kInvalidArgument, "no file for the report");
  Out o(f);
  EmitReport(&o, r, extra_fields);
  o.Put("\n", 1);
  if (o.io_error() || std::fflush(f) != 0) {
    return Status(StatusCode::kIoError, "writing the report failed");
  }
  return Status::Ok();
}

// ---- JsonFields ----

JsonFields::JsonFields(char* buf, std::size_t size) noexcept : buf_(buf), size_(size) {
  if (buf_ != nullptr && size_ > 0) {
    buf_[0] = '\0';
  } else {
    overflow_ = true;
  }
}

void JsonFields::Put(const char* s, std::size_t n) noexcept {
  if (overflow_) return;
  if (len_ + n >= size_) {
    overflow_ = true;
    return;
  }
  std::memcpy(buf_ + len_, s, n);
  len_ += n;
  buf_[len_] = '\0';
}

void JsonFields::Key(const char* key) noexcept {
  if (!first_) Put(", ", 2);
  first_ = false;
  PutString(key != nullptr ? key : "");
  Put(": ", 2);
}

JsonFields& JsonFields::Number(const char* key, double v) noexcept {
  Key(key);
  char tmp[40];
  Put(tmp, FormatJsonNumber(v, tmp, sizeof(tmp)));
  return *this;
}

JsonFields& JsonFields::Integer(const char* key, std::int64_t v) noexcept {
  Key(key);
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
  Put(tmp, static_cast<std::size_t>(res.ptr - tmp));
  return *this;
}

JsonFields& JsonFields::Unsigned(const char* key, std::uint64_t v) noexcept {
  Key(key);
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
  Put(tmp, static_cast<std::size_t>(res.ptr - tmp));
  return *this;
}

JsonFields& JsonFields::Bool(const char* key, bool v) noexcept {
  Key(key);
  if (v) Put("true", 4);
  else Put("false", 5);
  return *this;
}

void JsonFields::PutString(const char* s) noexcept {
  if (overflow_) return;
  // Escape straight into the remaining buffer.
  Out o(buf_ + len_, size_ - len_);
  o.String(s);
  if (o.truncated()) {
    overflow_ = true;
    buf_[len_] = '\0';
    return;
  }
  len_ += o.length();
}

JsonFields& JsonFields::String(const char* key, const char* v) noexcept {
  Key(key);
  PutString(v);
  return *this;
}

JsonFields& JsonFields::BeginObject(const char* key) noexcept {
  Key(key);
  Put("{", 1);
  ++depth_;
  first_ = true;
  return *this;
}

JsonFields& JsonFields::EndObject() noexcept {
  if (depth_ == 0) {
    overflow_ = true;  // unbalanced: reported by ok()
    return *this;
  }
  Put("}", 1);
  --depth_;
  first_ = false;
  return *this;
}

JsonFields& JsonFields::Latency(const char* key, const LatencyStats& s) noexcept {
  const bool any = s.count > 0;
  BeginObject(key);
  Unsigned("count", s.count);
  Number("p50", any ? s.p50 : kNotMeasured);
  Number("p99", any ? s.p99 : kNotMeasured);
  Number("p999", any ? s.p999 : kNotMeasured);
  Number("max", any ? s.max : kNotMeasured);
  Number("mean", any ? s.mean : kNotMeasured);
  return EndObject();
}

// ---- latency percentiles ----

namespace {
// 0-based index of the nearest-rank percentile p of n >= 1 sorted values:
// k = ceil(p / 100 * n) - 1, with a relative tolerance so that 99.9 % of 1000 is rank 999
// and not 1000 (0.999 * 1000 = 999.0000000000001 in binary floating point).
std::size_t NearestRankIndex(double p, std::size_t n) noexcept {
  if (!std::isfinite(p)) p = 100.0;
  p = std::clamp(p, 0.0, 100.0);
  const double x = p / 100.0 * static_cast<double>(n);
  const double rank = std::ceil(x - 1e-9 * std::max(1.0, x));
  const std::size_t k = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return std::min(k, n - 1);
}
}  // namespace

double PercentileInPlace(double* v, std::size_t n, double p) noexcept {
  if (v == nullptr || n == 0) return 0.0;
  const std::size_t k = NearestRankIndex(p, n);
  std::nth_element(v, v + k, v + n);
  return v[k];
}

Status ComputeLatencyStats(const double* samples, std::size_t n, double* scratch,
                           std::size_t scratch_size, LatencyStats* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "latency");
  if (n > 0 && samples == nullptr) {
    return Status(StatusCode::kInvalidArgument, "no samples", "samples");
  }
  if (n > 0 && (scratch == nullptr || scratch_size < n)) {
    return Status(StatusCode::kInvalidArgument, "scratch smaller than the samples", "scratch");
  }
  LatencyStats s;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(samples[i])) {
      ++s.non_finite;
      continue;
    }
    scratch[s.count++] = samples[i];
    sum += samples[i];
  }
  if (s.count > 0) {
    const std::size_t m = s.count;
    s.mean = sum / static_cast<double>(m);
    // Ascending ranks: each nth_element only needs the part above the previous one.
    const std::size_t k50 = NearestRankIndex(50.0, m), k99 = NearestRankIndex(99.0, m),
                      k999 = NearestRankIndex(99.9, m);
    std::nth_element(scratch, scratch + k50, scratch + m);
    s.p50 = scratch[k50];
    if (k99 > k50) std::nth_element(scratch + k50 + 1, scratch + k99, scratch + m);
    s.p99 = scratch[k99];
    if (k999 > k99) std::nth_element(scratch + k99 + 1, scratch + k999, scratch + m);
    s.p999 = scratch[k999];
    s.max = *std::max_element(scratch + k999, scratch + m);
  }
  *out = s;
  return Status::Ok();
}

void SetTrajectoryFields(const TrajectoryMetrics& m, RunReport* r) noexcept {
  if (r == nullptr) return;
  r->path_length_m = m.poses > 0 ? m.path_length_m : kNotMeasured;
  r->ate_rmse_m = m.poses > 0 ? m.ate.rmse_m : kNotMeasured;
  r->rpe_trans_pct = m.rpe.pct_pairs > 0 ? m.rpe.trans_pct : kNotMeasured;
  r->drift_pct = m.drift.segments > 0 ? m.drift.trans_pct : kNotMeasured;
  r->t_err_pct = m.kitti.segments > 0 ? m.kitti.trans_pct : kNotMeasured;
  r->r_err_deg_per_100m = m.kitti.segments > 0 ? 100.0 * m.kitti.rot_deg_per_m : kNotMeasured;
}

void SetLatencyFields(const LatencyStats& s, RunReport* r) noexcept {
  if (r == nullptr) return;
  r->frame_ms_p50 = s.count > 0 ? s.p50 : kNotMeasured;
  r->frame_ms_p99 = s.count > 0 ? s.p99 : kNotMeasured;
  r->frame_ms_max = s.count > 0 ? s.max : kNotMeasured;
}

// ---- TUM ----

Status FormatTumLine(std::int64_t t_ns, const SE3& T_wc, char* buf, std::size_t size,
                     std::size_t* length) noexcept {
  if (length != nullptr) *length = 0;
  if (buf == nullptr || size == 0) {
    return Status(StatusCode::kInvalidArgument, "no buffer for the TUM line", "buf");
  }
  buf[0] = '\0';
  const Vec3& t = T_wc.translation();
  const Quat& q = T_wc.rotation().quaternion();
  if (!t.allFinite() || !q.coeffs().allFinite()) {
    return Status(StatusCode::kInvalidArgument, "pose is not finite", "T_wc");
  }
  // Seconds from integer nanoseconds: exact, no rounding through a double.
  const bool negative = t_ns < 0;
  const std::uint64_t mag = negative ? std::uint64_t{0} - static_cast<std::uint64_t>(t_ns)
                                     : static_cast<std::uint64_t>(t_ns);
  const int n = std::snprintf(buf, size,
                              "%s%" PRIu64 ".%09" PRIu64 " %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                              negative ? "-" : "", mag / 1000000000u, mag % 1000000000u, t.x(),
                              t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  if (n < 0) {
    buf[0] = '\0';
    return Status(StatusCode::kInvalidArgument, "formatting the TUM line failed", "T_wc");
  }
  if (static_cast<std::size_t>(n) >= size) {
    buf[0] = '\0';
    return Status(StatusCode::kCapacityExceeded, "TUM line longer than the buffer", "buf");
  }
  if (length != nullptr) *length = static_cast<std::size_t>(n);
  return Status::Ok();
}

Status WriteTumFile(const char* path, const std::int64_t* t_ns, const SE3* T_wc, std::size_t n,
                    std::size_t* skipped) noexcept {
  if (skipped != nullptr) *skipped = 0;
  if (path == nullptr) return Status(StatusCode::kInvalidArgument, "no TUM path given");
  if (n > 0 && (t_ns == nullptr || T_wc == nullptr)) {
    return Status(StatusCode::kInvalidArgument, "no poses", "T_wc");
  }
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return Status(StatusCode::kIoError, "cannot open the TUM file for writing");
  bool io_error = std::fputs("# timestamp tx ty tz qx qy qz qw\n", f) < 0;
  char line[kMaxTumLineLength];
  for (std::size_t i = 0; i < n && !io_error; ++i) {
    std::size_t len = 0;
    if (!FormatTumLine(t_ns[i], T_wc[i], line, sizeof(line), &len).ok()) {
      if (skipped != nullptr) ++*skipped;
      continue;
    }
    io_error = std::fwrite(line, 1, len, f) != len;
  }
  if (std::fclose(f) != 0) io_error = true;
  return io_error ? Status(StatusCode::kIoError, "writing the TUM file failed") : Status::Ok();
}

}  // namespace swba::report
