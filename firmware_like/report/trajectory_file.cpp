#include "firmware_like/report/trajectory_file.hpp"

#include <Eigen/LU>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace swba::report {

namespace {

constexpr int kMaxFields = 20;  // more than any format has (EuRoC: 17)

Status ParseError(const char* message, const char* role, int line, int field = Status::kNone) {
  return Status(StatusCode::kParseError, message, role, field, line);
}

// Splits `line` in place at the separators (spaces and tabs; commas too when `csv`).
// Returns the number of fields, or -1 when there are more than kMaxFields.
int Split(char* line, bool csv, char** fields) noexcept {
  int n = 0;
  char* p = line;
  while (true) {
    while (*p == ' ' || *p == '\t') ++p;
    if (*p == '\0') break;
    if (n == kMaxFields) return -1;
    fields[n++] = p;
    while (*p != '\0' && *p != ' ' && *p != '\t' && !(csv && *p == ',')) ++p;
    char* end = p;
    while (*p == ' ' || *p == '\t') ++p;
    if (csv && *p == ',') {
      ++p;
      if (*p == '\0' || *p == ',') {  // a trailing or doubled comma: an empty field
        *end = '\0';
        return -2;
      }
    } else if (csv && *p != '\0') {
      *end = '\0';
      return -3;  // two values without a comma between them
    }
    *end = '\0';
  }
  return n;
}

bool ParseDouble(const char* s, double* out) noexcept {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool ParseInt64(const char* s, std::int64_t* out) noexcept {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE) return false;
  *out = static_cast<std::int64_t>(v);
  return true;
}

// "1403715273.26214" -> ns, exact in the digits given (a double holds an epoch in seconds
// only to ~0.2 us); other forms (exponents) through strtod.
bool ParseSecondsNs(const char* s, std::int64_t* out) noexcept {
  const char* p = s;
  const bool negative = *p == '-';
  if (*p == '-' || *p == '+') ++p;
  std::int64_t sec = 0, frac = 0;
  int frac_digits = 0;
  bool digits = false, round_up = false;
  for (; *p >= '0' && *p <= '9'; ++p, digits = true) {
    if (sec > (INT64_MAX / 1000000000 - 9) / 10) return false;
    sec = 10 * sec + (*p - '0');
  }
  if (*p == '.') {
    for (++p; *p >= '0' && *p <= '9'; ++p, digits = true) {
      if (frac_digits < 9) {
        frac = 10 * frac + (*p - '0');
        ++frac_digits;
      } else if (frac_digits == 9) {
        round_up = *p >= '5';
        ++frac_digits;
      }
    }
  }
  if (digits && *p == '\0') {
    for (int k = std::min(frac_digits, 9); k < 9; ++k) frac *= 10;
    const std::int64_t ns = sec * 1000000000 + frac + (round_up ? 1 : 0);
    *out = negative ? -ns : ns;
    return true;
  }
  double v = 0.0;
  if (!ParseDouble(s, &v) || std::fabs(v) > 9.2e9) return false;
  *out = static_cast<std::int64_t>(std::llround(v * 1e9));
  return true;
}

struct Pose {
  Mat34 T;
  std::int64_t t_ns = 0;
  bool has_index = false;
  std::size_t index = 0;
};

TrajectoryFormat Detect(bool has_comma, int fields) noexcept {
  if (has_comma) return TrajectoryFormat::kEuroc;
  if (fields == 12 || fields == 13) return TrajectoryFormat::kKitti;
  if (fields == 8) return TrajectoryFormat::kTum;
  return TrajectoryFormat::kAuto;
}

// Parses the numbers of fields[first..first+count) into v; the failing field's index.
int ParseFields(char** fields, int first, int count, double* v) noexcept {
  for (int i = 0; i < count; ++i) {
    if (!ParseDouble(fields[first + i], &v[i])) return first + i;
  }
  return -1;
}

Status PoseFromQuaternion(const double* p, double qw, double qx, double qy, double qz,
                          const char* role, int line, Pose* out) noexcept {
  const Quat q(qw, qx, qy, qz);
  if (std::fabs(q.norm() - 1.0) > 1e-3) return ParseError("quaternion is not of unit length", role, line);
  out->T.leftCols<3>() = q.normalized().toRotationMatrix();
  out->T.col(3) = Vec3(p[0], p[1], p[2]);
  return Status::Ok();
}

Status ParsePose(char** f, int n, TrajectoryFormat format, const char* role, int line,
                 Pose* out) noexcept {
  double v[16];
  int bad = -1;
  switch (format) {
    case TrajectoryFormat::kKitti: {
      if (n != 12 && n != 13) return ParseError("expected 12 or 13 numbers (KITTI)", role, line);
      out->has_index = n == 13;
      if (out->has_index) {
        double idx = 0.0;
        // Below half of SIZE_MAX (kUnmatched is SIZE_MAX), also where size_t has 32 bits.
        constexpr double kMaxIndex = static_cast<double>(static_cast<std::size_t>(-1) / 2);
        if (!ParseDouble(f[0], &idx) || idx < 0.0 || idx != std::floor(idx) || idx > kMaxIndex) {
          return ParseError("frame index must be a whole number >= 0", role, line, 0);
        }
        out->index = static_cast<std::size_t>(idx);
      }
      const int first = out->has_index ? 1 : 0;
      if ((bad = ParseFields(f, first, 12, v)) >= 0) return ParseError("not a finite number", role, line, bad);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) out->T(r, c) = v[4 * r + c];
      }
      if (std::fabs(out->T.leftCols<3>().determinant() - 1.0) > 0.01) {
        return ParseError("the 3x3 block is not a rotation (det differs from 1)", role, line);
      }
      return Status::Ok();
    }
    case TrajectoryFormat::kTum: {
      if (n != 8) return ParseError("expected 8 numbers (TUM: t tx ty tz qx qy qz qw)", role, line);
      if (!ParseSecondsNs(f[0], &out->t_ns)) return ParseError("not a timestamp [s]", role, line, 0);
      if ((bad = ParseFields(f, 1, 7, v)) >= 0) return ParseError("not a finite number", role, line, bad);
      return PoseFromQuaternion(v, v[6], v[3], v[4], v[5], role, line, out);
    }
    case TrajectoryFormat::kEuroc: {
      if (n != 8 && n != 17) {
        return ParseError("expected 8 or 17 comma-separated fields (EuRoC: t[ns], p, q_wxyz, ...)",
                          role, line);
      }
      if (!ParseInt64(f[0], &out->t_ns)) return ParseError("not a timestamp [ns]", role, line, 0);
      if ((bad = ParseFields(f, 1, n - 1, v)) >= 0) return ParseError("not a finite number", role, line, bad);
      return PoseFromQuaternion(v, v[3], v[4], v[5], v[6], role, line, out);
    }
    case TrajectoryFormat::kAuto: break;
  }
  return ParseError("unknown format", role, line);
}

// One pose line after the previous one: the frame index and stamps must increase.
Status CheckOrder(const Pose& p, const Pose& prev, bool first, const TrajectoryFileInfo& info,
                  const char* role, int line) noexcept {
  if (first) return Status::Ok();
  if (info.format == TrajectoryFormat::kKitti) {
    if (p.has_index != info.has_frame_index) {
      return ParseError("every line needs the frame index, or none does", role, line);
    }
    if (p.has_index && p.index <= prev.index) return ParseError("frame index must increase", role, line, 0);
  } else if (p.t_ns <= prev.t_ns) {
    return ParseError("timestamps must increase", role, line, 0);
  }
  return Status::Ok();
}

// Reads the next line into buf; false at the end. *too_long when it did not fit.
bool NextLine(std::FILE* f, char* buf, std::size_t size, bool* too_long) noexcept {
  *too_long = false;
  if (std::fgets(buf, static_cast<int>(size), f) == nullptr) return false;
  std::size_t n = std::strlen(buf);
  if (n > 0 && buf[n - 1] == '\n') {
    buf[--n] = '\0';
  } else if (!std::feof(f)) {
    *too_long = true;
  }
  while (n > 0 && (buf[n - 1] == '\r' || buf[n - 1] == ' ' || buf[n - 1] == '\t')) buf[--n] = '\0';
  return true;
}

bool SkipLine(const char* s) noexcept {
  while (*s == ' ' || *s == '\t') ++s;
  return *s == '\0' || *s == '#';
}

}  // namespace

const char* TrajectoryFormatName(TrajectoryFormat f) noexcept {
  switch (f) {
    case TrajectoryFormat::kAuto: return "auto";
    case TrajectoryFormat::kKitti: return "kitti";
    case TrajectoryFormat::kTum: return "tum";
    case TrajectoryFormat::kEuroc: return "euroc";
  }
  return "auto";
}

bool ParseTrajectoryFormat(const char* name, TrajectoryFormat* out) noexcept {
  if (name == nullptr || out == nullptr) return false;
  for (TrajectoryFormat f : {TrajectoryFormat::kAuto, TrajectoryFormat::kKitti, TrajectoryFormat::kTum,
                             TrajectoryFormat::kEuroc}) {
    if (std::strcmp(name, TrajectoryFormatName(f)) == 0) {
      *out = f;
      return true;
    }
  }
  return false;
}

Status CountTrajectoryLines(const char* path, const char* role, std::size_t* count) noexcept {
  if (count == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "count");
  *count = 0;
  std::FILE* f = path != nullptr ? std::fopen(path, "r") : nullptr;
  if (f == nullptr) return Status(StatusCode::kNotFound, "cannot open the file", role);
  char buf[kMaxTrajectoryLineLength + 2];
  bool too_long = false;
  int line = 0;
  Status st;
  while (NextLine(f, buf, sizeof(buf), &too_long)) {
    ++line;
    if (too_long) {
      st = ParseError("line too long (more than 1023 characters)", role, line);
      break;
    }
    if (!SkipLine(buf)) ++*count;
  }
  std::fclose(f);
  return st;
}

Status ReadTrajectory(std::FILE* f, TrajectoryFormat format, const char* role,
                      const TrajectoryBuffers& buf, TrajectoryFileInfo* info) noexcept {
  if (info == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "info");
  *info = TrajectoryFileInfo{};
  if (f == nullptr) return Status(StatusCode::kInvalidArgument, "no file", role);
  if (buf.capacity > 0 && buf.poses == nullptr) {
    return Status(StatusCode::kInvalidArgument, "no pose buffer", "poses");
  }
  char text[kMaxTrajectoryLineLength + 2];
  char* fields[kMaxFields];
  bool too_long = false;
  int line = 0;
  Pose prev;
  while (NextLine(f, text, sizeof(text), &too_long)) {
    ++line;
    info->last_line = line;
    if (too_long) return ParseError("line too long (more than 1023 characters)", role, line);
    if (SkipLine(text)) continue;
    const bool has_comma = std::strchr(text, ',') != nullptr;
    if (info->format == TrajectoryFormat::kAuto) {
      info->format = format;
      if (format == TrajectoryFormat::kAuto) {
        char copy[kMaxTrajectoryLineLength + 2];
        std::memcpy(copy, text, sizeof(copy));
        info->format = Detect(has_comma, Split(copy, has_comma, fields));
        if (info->format == TrajectoryFormat::kAuto) {
          return ParseError("cannot tell the format (KITTI: 12 or 13 numbers, TUM: 8, EuRoC: CSV)",
                            role, line);
        }
      }
    }
    const bool csv = info->format == TrajectoryFormat::kEuroc;
    const int n = Split(text, csv, fields);
    if (n < 0) {
      return ParseError(n == -1 ? "too many fields" : n == -2 ? "empty field" : "fields must be separated by commas",
                        role, line);
    }
    if (!csv && has_comma) return ParseError("unexpected comma (not a CSV format)", role, line);
    Pose p;
    SWBA_RETURN_IF_ERROR(ParsePose(fields, n, info->format, role, line, &p));
    const bool first = info->poses == 0;
    if (first) info->has_frame_index = p.has_index;
    SWBA_RETURN_IF_ERROR(CheckOrder(p, prev, first, *info, role, line));
    if (info->poses >= buf.capacity) {
      return Status(StatusCode::kCapacityExceeded, "more poses than the buffers hold", role,
                    Status::kNone, line);
    }
    const std::size_t i = info->poses++;
    buf.poses[i] = p.T;
    if (buf.t_ns != nullptr) buf.t_ns[i] = p.t_ns;
    if (buf.frame != nullptr) buf.frame[i] = p.has_index ? p.index : i;
    prev = p;
  }
  if (std::ferror(f)) return Status(StatusCode::kIoError, "reading the file failed", role);
  info->has_stamps = info->format == TrajectoryFormat::kTum || info->format == TrajectoryFormat::kEuroc;
  if (info->format == TrajectoryFormat::kAuto) info->format = format;
  return Status::Ok();
}

Status ReadTrajectory(const char* path, TrajectoryFormat format, const char* role,
                      const TrajectoryBuffers& buf, TrajectoryFileInfo* info) noexcept {
  if (info != nullptr) *info = TrajectoryFileInfo{};
  std::FILE* f = path != nullptr ? std::fopen(path, "r") : nullptr;
  if (f == nullptr) return Status(StatusCode::kNotFound, "cannot open the file", role);
  const Status st = ReadTrajectory(f, format, role, buf, info);
  std::fclose(f);
  return st;
}

// ---- Association ----

Status AssociateByFrame(const std::size_t* est_frame, std::size_t n_est, std::size_t n_gt,
                        std::size_t* gt_frame_of_est, AssociationResult* out) noexcept {
  if (out == nullptr || (n_est > 0 && (est_frame == nullptr || gt_frame_of_est == nullptr))) {
    return Status(StatusCode::kInvalidArgument, "no frames", "frame");
  }
  AssociationResult r;
  std::size_t prev = 0;  // est_frame may be gt_frame_of_est itself (in place)
  for (std::size_t k = 0; k < n_est; ++k) {
    const std::size_t f = est_frame[k];
    if (k > 0 && f <= prev) {
      return Status(StatusCode::kInvalidArgument, "frames must increase strictly", "frame",
                    k > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(k));
    }
    prev = f;
    const bool ok = f < n_gt;
    gt_frame_of_est[k] = ok ? f : kUnmatched;
    r.matched += ok ? 1 : 0;
  }
  r.est_unmatched = n_est - r.matched;
  r.gt_unmatched = n_gt - r.matched;
  *out = r;
  return Status::Ok();
}

Status AssociateByTime(const std::int64_t* gt_t_ns, std::size_t n_gt, const std::int64_t* est_t_ns,
                       std::size_t n_est, std::int64_t max_dt_ns, std::size_t* gt_frame_of_est,
                       AssociationResult* out) noexcept {
  if (out == nullptr || (n_est > 0 && (est_t_ns == nullptr || gt_frame_of_est == nullptr)) ||
      (n_gt > 0 && gt_t_ns == nullptr)) {
    return Status(StatusCode::kInvalidArgument, "no timestamps", "timestamps");
  }
  if (max_dt_ns < 0) return Status(StatusCode::kInvalidArgument, "must be >= 0", "max_dt");
  for (std::size_t g = 1; g < n_gt; ++g) {
    if (gt_t_ns[g] <= gt_t_ns[g - 1]) {
      return Status(StatusCode::kInvalidArgument, "timestamps must increase", "ground_truth",
                    g > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(g));
    }
  }
  AssociationResult r;
  std::size_t g = 0;          // the ground truth's pointer only moves forward
  std::size_t next_free = 0;  // first ground-truth pose not taken yet
  for (std::size_t k = 0; k < n_est; ++k) {
    gt_frame_of_est[k] = kUnmatched;
    if (k > 0 && est_t_ns[k] <= est_t_ns[k - 1]) {
      return Status(StatusCode::kInvalidArgument, "timestamps must increase", "estimate",
                    k > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(k));
    }
    if (n_gt == 0) continue;
    const std::int64_t t = est_t_ns[k];
    while (g + 1 < n_gt && gt_t_ns[g + 1] <= t) ++g;
    // gt[g] <= t < gt[g + 1], except before the first stamp (g = 0, t < gt[0]).
    auto dist = [&](std::size_t i) { return gt_t_ns[i] > t ? gt_t_ns[i] - t : t - gt_t_ns[i]; };
    std::size_t best = g;
    if (g + 1 < n_gt && dist(g + 1) < dist(g)) best = g + 1;
    const std::int64_t dt = dist(best);
    if (dt > max_dt_ns || best < next_free) continue;
    gt_frame_of_est[k] = best;
    next_free = best + 1;
    ++r.matched;
    r.max_dt_ns = std::max(r.max_dt_ns, dt);
  }
  r.est_unmatched = n_est - r.matched;
  r.gt_unmatched = n_gt - r.matched;
  *out = r;
  return Status::Ok();
}

const char* MatchModeName(MatchMode m) noexcept {
  switch (m) {
    case MatchMode::kAuto: return "auto";
    case MatchMode::kFrame: return "frame";
    case MatchMode::kTime: return "time";
  }
  return "auto";
}

Status AssociateTrajectories(LoadedTrajectory* gt, LoadedTrajectory* est, MatchMode mode,
                             std::int64_t max_dt_ns, AssociationResult* result,
                             AssociatedPoses* out, MatchMode* used) noexcept {
  if (gt == nullptr || est == nullptr || result == nullptr || out == nullptr) {
    return Status(StatusCode::kInvalidArgument, "no trajectories", "association");
  }
  if ((gt->n > 0 && gt->poses == nullptr) || (est->n > 0 && (est->poses == nullptr || est->frame == nullptr))) {
    return Status(StatusCode::kInvalidArgument, "no poses", "association");
  }
  if (mode == MatchMode::kAuto) mode = gt->has_stamps && est->has_stamps ? MatchMode::kTime : MatchMode::kFrame;
  if (used != nullptr) *used = mode;
  if (mode == MatchMode::kTime) {
    if (!gt->has_stamps || !est->has_stamps || gt->t_ns == nullptr || est->t_ns == nullptr) {
      return Status(StatusCode::kInvalidArgument, "matching by time needs stamps in both files", "match");
    }
    SWBA_RETURN_IF_ERROR(AssociateByTime(gt->t_ns, gt->n, est->t_ns, est->n, max_dt_ns, est->frame, result));
  } else {
    SWBA_RETURN_IF_ERROR(AssociateByFrame(est->frame, est->n, gt->n, est->frame, result));
  }
  if (result->matched == 0) {
    return Status(StatusCode::kFailedPrecondition, "no estimated pose has a ground-truth pose", "match");
  }
  // Keep the matched estimated poses, in order (k >= m: moving down never overwrites).
  std::size_t m = 0;
  for (std::size_t k = 0; k < est->n; ++k) {
    if (est->frame[k] == kUnmatched) continue;
    est->poses[m] = est->poses[k];
    if (est->t_ns != nullptr) est->t_ns[m] = est->t_ns[k];
    est->frame[m] = est->frame[k];
    ++m;
  }
  est->n = m;
  if (mode == MatchMode::kTime) {  // the ground truth becomes the matched poses
    for (std::size_t k = 0; k < m; ++k) {
      gt->poses[k] = gt->poses[est->frame[k]];
      if (gt->t_ns != nullptr) gt->t_ns[k] = gt->t_ns[est->frame[k]];
      est->frame[k] = k;
    }
    gt->n = m;
  }
  AssociatedPoses p;
  p.gt = PoseArray(gt->poses, gt->n);
  p.est = PoseArray(est->poses, est->n);
  p.frame = est->frame;
  p.t_ns = est->has_stamps ? est->t_ns : nullptr;
  *out = p;
  return Status::Ok();
}

}  // namespace swba::report
