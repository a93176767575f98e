#include "drivers/replay/dataset_replay.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "drivers/replay/replay_text.hpp"
#include "drivers/replay/stamp_pairing.hpp"
#include "drivers/support/image_check.hpp"

namespace swba::drivers {
namespace {

using replay_text::Exists;
using replay_text::IsDir;
using replay_text::Lines;
using replay_text::ParseNumbers;
using replay_text::ParseSecondsToNs;
using replay_text::ReadText;
using replay_text::YamlNumbers;

struct Row {
  std::int64_t ns;
  char* name;
  int line;
  bool exists;
  std::size_t bytes;
};

// Brightness scaling in place through a 256-entry table (playback gain).
void ApplyGain(const MutableImageView& image, const std::uint8_t table[256]) noexcept {
  for (int y = 0; y < image.height; ++y) {
    std::uint8_t* row = image.Row(y);
    for (int x = 0; x < image.width; ++x) row[x] = table[row[x]];
  }
}

}  // namespace

std::uint32_t DatasetReplay::AddPath(const char* path) noexcept {
  const std::size_t n = std::strlen(path) + 1;
  if (paths_used_ + n > paths_.size()) return UINT32_MAX;
  std::memcpy(paths_.data() + paths_used_, path, n);
  const std::uint32_t at = static_cast<std::uint32_t>(paths_used_);
  paths_used_ += n;
  return at;
}

Status DatasetReplay::Open() noexcept {
  if (config_.root == nullptr || config_.root[0] == '\0') {
    return Status(StatusCode::kInvalidArgument, "dataset root not set", "root");
  }
  if (std::strlen(config_.root) > kMaxPath - 128) {
    return Status(StatusCode::kInvalidArgument, "dataset root path too long", "root");
  }
  if (config_.kind != DatasetKind::kSpool && !IsDir(config_.root)) {
    return Status(StatusCode::kNotFound, "dataset folder does not exist", "root");
  }
  warnings_.clear();
  replay_stats_ = ReplayStats{};
  entry_count_ = 0;
  played_count_ = 0;
  next_position_ = 0;
  paths_used_ = 0;
  ground_truth_count_ = 0;
  ground_truth_frame_ = GroundTruthFrame::kNone;
  const Status s = config_.kind == DatasetKind::kEuroc   ? OpenEuroc()
                   : config_.kind == DatasetKind::kKitti ? OpenKitti()
                                                         : OpenSpool();
  if (!s.ok()) return s;
  opened_ = true;
  return Status::Ok();
}

Status DatasetReplay::OpenEuroc() noexcept {
  char path[kMaxPath];
  InitBuffer<char> csv[2];
  InitBuffer<Row> rows[2];
  std::size_t row_count[2] = {0, 0};
  std::size_t path_bytes = 0, max_file = 0;
  static const char* const kCsvKey[2] = {"mav0/cam0/data.csv", "mav0/cam1/data.csv"};
  for (int c = 0; c < 2; ++c) {
    std::snprintf(path, sizeof(path), "%s/mav0/cam%d/data.csv", config_.root, c);
    Status s = ReadText(path, &csv[c]);
    if (!s.ok()) return s.WithKey(kCsvKey[c]);
    std::size_t lines = 1;
    for (const char* p = csv[c].data(); *p != '\0'; ++p) lines += *p == '\n' ? 1 : 0;
    if (lines > kMaxFrames) return Status(StatusCode::kCapacityExceeded, "too many rows", kCsvKey[c]);
    SWBA_RETURN_IF_ERROR(rows[c].Allocate(lines));
    Lines it{csv[c].data()};
    std::int64_t previous = INT64_MIN;
    for (char* line = it.Next(); line != nullptr; line = it.Next()) {
      if (line[0] == '#' || line[0] == '\0') continue;
      char* end = nullptr;
      const long long ns = std::strtoll(line, &end, 10);
      if (end == line || *end != ',') {
        return Status(StatusCode::kParseError, "expected 'timestamp,filename'", kCsvKey[c], Status::kNone, it.line);
      }
      if (ns > hal::kMaxTimestampNs || ns < -hal::kMaxTimestampNs) {
        return Status(StatusCode::kParseError, "timestamp beyond +-2^62 ns", kCsvKey[c], Status::kNone, it.line);
      }
      if (ns <= previous) {
        return Status(StatusCode::kParseError, "timestamps must increase", kCsvKey[c], Status::kNone, it.line);
      }
      previous = ns;
      char* name = end + 1;
      while (*name == ' ') ++name;
      Row& r = rows[c][row_count[c]++];
      r.ns = ns;
      r.name = name;
      r.line = it.line;
      std::snprintf(path, sizeof(path), "%s/mav0/cam%d/data/%s", config_.root, c, name);
      r.exists = Exists(path, &r.bytes);
      if (!r.exists) {
        Warn(Status(StatusCode::kDataLoss, "listed image file is missing; row skipped", kCsvKey[c],
                    Status::kNone, it.line));
        if (c == 0) {
          ++replay_stats_.missing_left;
        } else {
          ++replay_stats_.missing_right;
        }
      } else {
        path_bytes += std::strlen(path) + 1;
        if (r.bytes > max_file) max_file = r.bytes;
      }
    }
  }
  replay_stats_.rows_left = row_count[0];
  replay_stats_.rows_right = row_count[1];
  SWBA_RETURN_IF_ERROR(entries_.Allocate(row_count[0] < row_count[1] ? row_count[0] + 1 : row_count[1] + 1));
  SWBA_RETURN_IF_ERROR(paths_.Allocate(path_bytes + 1));
  // The two sorted lists of existing rows, paired by stamp (stamp_pairing.hpp).
  const auto stamp_of = [&](int c) {
    return [&rows, c](std::size_t k) { return rows[c][k].exists ? rows[c][k].ns : kNoStamp; };
  };
  const StampPairCounts counts =
      PairByStamp(row_count[0], row_count[1], config_.pair_tolerance_ns, stamp_of(0), stamp_of(1),
                  [&](std::size_t i, std::size_t j) {
                    Entry& e = entries_[entry_count_++];
                    e.left_ns = rows[0][i].ns;
                    e.right_ns = rows[1][j].ns;
                    e.left_sequence = i;
                    e.right_sequence = j;
                    std::snprintf(path, sizeof(path), "%s/mav0/cam0/data/%s", config_.root, rows[0][i].name);
                    e.left_path = AddPath(path);
                    std::snprintf(path, sizeof(path), "%s/mav0/cam1/data/%s", config_.root, rows[1][j].name);
                    e.right_path = AddPath(path);
                  });
  replay_stats_.unpaired_left = counts.unpaired_left;
  replay_stats_.unpaired_right = counts.unpaired_right;
  // sensor.yaml: intrinsics, distortion, resolution, rate, T_BS of both cameras.
  for (int c = 0; c < 2; ++c) {
    std::snprintf(path, sizeof(path), "%s/mav0/cam%d/sensor.yaml", config_.root, c);
    InitBuffer<char> yaml;
    if (!ReadText(path, &yaml).ok()) {
      Warn(Status(StatusCode::kNotFound, "sensor.yaml missing: no calibration", c == 0 ? "mav0/cam0/sensor.yaml" : "mav0/cam1/sensor.yaml"));
      continue;
    }
    double v[16];
    if (YamlNumbers(yaml.data(), "T_BS:", v, 16) == 16) {
      std::memcpy(c == 0 ? calibration_.t_bs_left : calibration_.t_bs_right, v, sizeof(v));
    }
    if (c != 0) continue;
    if (YamlNumbers(yaml.data(), "intrinsics:", v, 4) == 4) {
      calibration_.fx = v[0]; calibration_.fy = v[1]; calibration_.cx = v[2]; calibration_.cy = v[3];
    }
    if (YamlNumbers(yaml.data(), "distortion_coefficients:", v, 4) == 4) {
      std::memcpy(calibration_.distortion, v, 4 * sizeof(double));
    }
    if (YamlNumbers(yaml.data(), "rate_hz:", v, 1) == 1) calibration_.rate_hz = v[0];
  }
  calibration_.rectified = false;
  if (config_.ground_truth_path != nullptr) {
    const Status s = LoadTumGroundTruth(config_.ground_truth_path);
    if (!s.ok()) return s.WithKey("ground_truth_path");
    ground_truth_frame_ = GroundTruthFrame::kBody;
  }
  return Finish(max_file);
}

Status DatasetReplay::OpenKitti() noexcept {
  char path[kMaxPath], left_dir[kMaxPath - 64], right_dir[kMaxPath - 64];
  std::snprintf(left_dir, sizeof(left_dir), "%s/image_0", config_.root);
  if (!IsDir(left_dir)) std::snprintf(left_dir, sizeof(left_dir), "%s/image_l", config_.root);
  std::snprintf(right_dir, sizeof(right_dir), "%s/image_1", config_.root);
  if (!IsDir(right_dir)) std::snprintf(right_dir, sizeof(right_dir), "%s/image_r", config_.root);
  if (!IsDir(left_dir) || !IsDir(right_dir)) {
    return Status(StatusCode::kNotFound, "no image_0|image_l and image_1|image_r folders", "root");
  }
  // calib.txt: rows of 12 numbers (optionally prefixed "P0:"), P0 then P1.
  std::snprintf(path, sizeof(path), "%s/calib.txt", config_.root);
  InitBuffer<char> text;
  Status s = ReadText(path, &text);
  if (!s.ok()) return s.WithKey("calib.txt");
  {
    Lines it{text.data()};
    double p[2][12];
    int found = 0;
    for (char* line = it.Next(); line != nullptr && found < 2; line = it.Next()) {
      const char* body = line;
      if ((line[0] == 'P') && line[1] >= '0' && line[1] <= '9') {
        const char* colon = std::strchr(line, ':');
        body = colon != nullptr ? colon + 1 : line + 2;
      }
      if (ParseNumbers(body, p[found], 12) == 12) ++found;
    }
    if (found < 2) return Status(StatusCode::kParseError, "calib.txt needs two rows of 12 numbers (P0, P1)", "calib.txt");
    if (!(p[1][0] > 0.0)) return Status(StatusCode::kParseError, "P1[0] must be positive", "calib.txt");
    calibration_.fx = p[0][0];
    calibration_.fy = p[0][5];
    calibration_.cx = p[0][2];
    calibration_.cy = p[0][6];
    calibration_.baseline_m = -p[1][3] / p[1][0];
    calibration_.rectified = true;
    calibration_.rate_hz = config_.kitti_rate_hz;
  }
  // Optional times.txt [s].
  InitBuffer<char> times;
  std::snprintf(path, sizeof(path), "%s/times.txt", config_.root);
  const bool have_times = ReadText(path, &times).ok();
  Lines time_lines{have_times ? times.data() : nullptr};
  // Frames 000000.png ... until neither side exists.
  std::size_t count = 0;
  for (; count < kMaxFrames; ++count) {
    std::snprintf(path, sizeof(path), "%s/%06zu.png", left_dir, count);
    const bool l = Exists(path);
    std::snprintf(path, sizeof(path), "%s/%06zu.png", right_dir, count);
    const bool r = Exists(path);
    if (!l && !r) break;
  }
  SWBA_RETURN_IF_ERROR(entries_.Allocate(count + 1));
  SWBA_RETURN_IF_ERROR(paths_.Allocate(count * 2 * (std::strlen(left_dir) + 16) + 1));
  std::size_t max_file = 0;
  if (!(config_.kitti_rate_hz > 0.0)) return Status(StatusCode::kInvalidArgument, "rate must be positive", "kitti_rate_hz");
  const double period_ns = 1e9 / config_.kitti_rate_hz;
  std::int64_t previous_ns = 0;
  for (std::size_t k = 0; k < count; ++k) {
    std::int64_t t_ns = static_cast<std::int64_t>(static_cast<double>(k) * period_ns);
    if (have_times) {
      char* line = time_lines.Next();
      std::int64_t parsed = 0;
      if (line == nullptr || !ParseSecondsToNs(line, &parsed, nullptr)) {
        return Status(StatusCode::kParseError, "times.txt has fewer rows than images", "times.txt", Status::kNone,
                      time_lines.line);
      }
      // As for EuRoC: a stamp that does not increase would hand the estimator a frame
      // from the past (found by tests/fuzz: decreasing rows were streamed as they came).
      if (k > 0 && parsed <= previous_ns) {
        return Status(StatusCode::kParseError, "times.txt stamps must increase", "times.txt", Status::kNone,
                      time_lines.line);
      }
      t_ns = parsed;
    }
    previous_ns = t_ns;
    char lp[kMaxPath], rp[kMaxPath];
    std::snprintf(lp, sizeof(lp), "%s/%06zu.png", left_dir, k);
    std::snprintf(rp, sizeof(rp), "%s/%06zu.png", right_dir, k);
    std::size_t lb = 0, rb = 0;
    const bool l = Exists(lp, &lb), r = Exists(rp, &rb);
    ++replay_stats_.rows_left;
    ++replay_stats_.rows_right;
    if (!l || !r) {
      Warn(Status(StatusCode::kDataLoss, l ? "right image missing; frame skipped" : "left image missing; frame skipped",
                  "image index", static_cast<int>(k)));
      if (!l) ++replay_stats_.missing_left;
      if (!r) ++replay_stats_.missing_right;
      continue;
    }
    if (lb > max_file) max_file = lb;
    if (rb > max_file) max_file = rb;
    Entry& e = entries_[entry_count_++];
    e.left_ns = e.right_ns = t_ns;
    e.left_sequence = e.right_sequence = k;
    e.left_path = AddPath(lp);
    e.right_path = AddPath(rp);
  }
  const char* gt = config_.ground_truth_path;
  std::snprintf(path, sizeof(path), "%s/poses.txt", config_.root);
  if (gt == nullptr && Exists(path)) gt = path;
  if (gt != nullptr) {
    s = LoadKittiPoses(gt);
    if (!s.ok()) return s.WithKey("poses.txt");
    ground_truth_frame_ = GroundTruthFrame::kLeftCamera;
  }
  return Finish(max_file);
}

Status DatasetReplay::Finish(std::size_t max_file_bytes) noexcept {
  replay_stats_.pairs_available = entry_count_;
  if (entry_count_ == 0) return Status(StatusCode::kNotFound, "no stereo pair in the dataset", "root");
  SWBA_RETURN_IF_ERROR(decoder_.Init(max_file_bytes + 1));
  int w = 0, h = 0;
  const Status s = decoder_.ReadSize(paths_.data() + entries_[0].left_path, &w, &h);
  if (!s.ok()) return s.WithKey("first left image");
  calibration_.width = w;
  calibration_.height = h;
  return SetUpPlayback();
}

std::int64_t DatasetReplay::MedianInterval() const noexcept {
  const double rate = calibration_.rate_hz > 0.0 ? calibration_.rate_hz : 20.0;
  const std::int64_t nominal = static_cast<std::int64_t>(1e9 / rate);
  if (entry_count_ < 2) return nominal;
  InitBuffer<std::int64_t> gaps;  // Open-time scratch
  if (!gaps.Allocate(entry_count_ - 1).ok()) return nominal;
  for (std::size_t i = 1; i < entry_count_; ++i) gaps[i - 1] = entries_[i].left_ns - entries_[i - 1].left_ns;
  std::int64_t* mid = gaps.data() + (entry_count_ - 2) / 2;
  std::nth_element(gaps.data(), mid, gaps.data() + gaps.size());
  return *mid > 0 ? *mid : nominal;
}

Status DatasetReplay::SetUpPlayback() noexcept {
  const PlaybackConfig& p = config_.playback;
  SWBA_RETURN_IF_ERROR(ValidatePlayback(p));
  played_count_ = PlaybackLength(p, entry_count_);
  if (played_count_ == 0) return Status(StatusCode::kOutOfRange, "start is beyond the last pair", "playback.start");
  interval_ns_ = MedianInterval();
  if (PlaybackSynthesisesStamps(p) &&
      !PlaybackStampsFit(p, entries_[p.start].left_ns, interval_ns_, played_count_, hal::kMaxTimestampNs)) {
    return Status(StatusCode::kOutOfRange, "synthesised stamps would pass 2^62 ns", "playback");
  }
  BuildGainTable(p.gain, gain_table_);
  return Status::Ok();
}

std::int64_t DatasetReplay::RecordedStamp(const hal::StereoFrame& frame) const noexcept {
  if (frame.trigger_sequence >= played_count_) return frame.left_meta.timestamp_ns;
  // trigger_sequence < played_count_, a size_t: the cast keeps its value on 32-bit targets.
  return entries_[PlaybackSource(config_.playback, entry_count_, static_cast<std::size_t>(frame.trigger_sequence))].left_ns;
}

Status DatasetReplay::LoadTumGroundTruth(const char* path) noexcept {
  InitBuffer<char> text;
  SWBA_RETURN_IF_ERROR(ReadText(path, &text));
  std::size_t lines = 1;
  for (const char* p = text.data(); *p != '\0'; ++p) lines += *p == '\n' ? 1 : 0;
  if (lines > kMaxGroundTruth) return Status(StatusCode::kCapacityExceeded, "too many ground-truth rows");
  SWBA_RETURN_IF_ERROR(ground_truth_.Allocate(lines));
  Lines it{text.data()};
  for (char* line = it.Next(); line != nullptr; line = it.Next()) {
    if (line[0] == '#' || line[0] == '\0') continue;
    GroundTruthPose g;
    double v[7];
    if (std::strchr(line, ',') != nullptr) {
      // EuRoC's state_groundtruth_estimate0/data.csv: t [ns], p x y z, q w x y z (then
      // velocity and biases, not used).
      char* end = nullptr;
      const long long ns = std::strtoll(line, &end, 10);
      if (end == line || *end != ',' || ns > hal::kMaxTimestampNs || ns < -hal::kMaxTimestampNs ||
          ParseNumbers(end + 1, v, 7) != 7) {
        return Status(StatusCode::kParseError, "expected 't_ns,px,py,pz,qw,qx,qy,qz'", nullptr, Status::kNone, it.line);
      }
      g.timestamp_ns = ns;
      for (int k = 0; k < 3; ++k) g.position_m[k] = v[k];
      g.orientation_xyzw[3] = v[3];
      for (int k = 0; k < 3; ++k) g.orientation_xyzw[k] = v[4 + k];
    } else {
      const char* rest = nullptr;
      if (!ParseSecondsToNs(line, &g.timestamp_ns, &rest) || ParseNumbers(rest, v, 7) != 7) {
        return Status(StatusCode::kParseError, "expected 't tx ty tz qx qy qz qw'", nullptr, Status::kNone, it.line);
      }
      for (int k = 0; k < 3; ++k) g.position_m[k] = v[k];
      for (int k = 0; k < 4; ++k) g.orientation_xyzw[k] = v[3 + k];
    }
    ground_truth_[ground_truth_count_++] = g;
  }
  return Status::Ok();
}

Status DatasetReplay::LoadKittiPoses(const char* path) noexcept {
  InitBuffer<char> text;
  SWBA_RETURN_IF_ERROR(ReadText(path, &text));
  std::size_t lines = 1;
  for (const char* p = text.data(); *p != '\0'; ++p) lines += *p == '\n' ? 1 : 0;
  if (lines > kMaxGroundTruth) return Status(StatusCode::kCapacityExceeded, "too many ground-truth rows");
  SWBA_RETURN_IF_ERROR(ground_truth_.Allocate(lines));
  Lines it{text.data()};
  const double period_ns = 1e9 / config_.kitti_rate_hz;
  std::size_t k = 0;
  for (char* line = it.Next(); line != nullptr; line = it.Next()) {
    if (line[0] == '\0') continue;
    double m[12];
    if (ParseNumbers(line, m, 12) != 12) {
      return Status(StatusCode::kParseError, "expected 12 numbers (3x4 row-major)", nullptr, Status::kNone, it.line);
    }
    Eigen::Matrix3d r;
    r << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
    const Eigen::Quaterniond q(r);
    GroundTruthPose g;
    // The pose of frame k carries frame k's stamp.
    g.timestamp_ns = k < entry_count_ ? entries_[k].left_ns : static_cast<std::int64_t>(static_cast<double>(k) * period_ns);
    g.position_m[0] = m[3];
    g.position_m[1] = m[7];
    g.position_m[2] = m[11];
    const Eigen::Quaterniond qn = q.normalized();
    g.orientation_xyzw[0] = qn.x();
    g.orientation_xyzw[1] = qn.y();
    g.orientation_xyzw[2] = qn.z();
    g.orientation_xyzw[3] = qn.w();
    ground_truth_[ground_truth_count_++] = g;
    ++k;
  }
  return Status::Ok();
}

Status DatasetReplay::GroundTruthAt(std::int64_t t_ns, std::int64_t tolerance_ns, GroundTruthPose* out) const noexcept {
  // Binary search on the sorted stamps, then the nearer neighbour.
  std::size_t lo = 0, hi = ground_truth_count_;
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (ground_truth_[mid].timestamp_ns < t_ns) lo = mid + 1; else hi = mid;
  }
  std::size_t best = ground_truth_count_;
  std::uint64_t best_d = UINT64_MAX;
  for (std::size_t k = lo > 0 ? lo - 1 : 0; k <= lo && k < ground_truth_count_; ++k) {
    // Unsigned: t_ns is the caller's and may be anything; the distance never wraps.
    const std::int64_t g = ground_truth_[k].timestamp_ns;
    const std::uint64_t d = g > t_ns ? static_cast<std::uint64_t>(g) - static_cast<std::uint64_t>(t_ns)
                                     : static_cast<std::uint64_t>(t_ns) - static_cast<std::uint64_t>(g);
    if (d < best_d) { best_d = d; best = k; }
  }
  if (best == ground_truth_count_ || tolerance_ns < 0 || best_d > static_cast<std::uint64_t>(tolerance_ns)) {
    return Status(StatusCode::kNotFound, "no ground-truth pose within the tolerance");
  }
  *out = ground_truth_[best];
  return Status::Ok();
}

hal::CameraConfig DatasetReplay::NativeConfig() const noexcept {
  hal::CameraConfig c;
  c.format = hal::PixelFormat::kGrey8;
  c.width = calibration_.width;
  c.height = calibration_.height;
  c.fps = calibration_.rate_hz > 0.0 ? calibration_.rate_hz : 20.0;
  c.trigger_mode = hal::TriggerMode::kFreeRunning;
  return c;
}

Status DatasetReplay::Configure(const hal::CameraConfig& config) noexcept {
  if (!opened_) return Status(StatusCode::kFailedPrecondition, "configure before open");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "configure while streaming");
  if (config.format != hal::PixelFormat::kGrey8) {
    return Status(StatusCode::kNotSupported, "recorded images are 8-bit grey", "format");
  }
  if (config.width != calibration_.width || config.height != calibration_.height) {
    return Status(StatusCode::kNotSupported, "size differs from the recording", "width");
  }
  SWBA_RETURN_IF_ERROR(pool_.Allocate(config_.buffers_per_side, config.width, config.height));
  camera_config_ = config;
  configured_ = true;
  return Status::Ok();
}

Status DatasetReplay::Start() noexcept {
  if (!configured_) return Status(StatusCode::kFailedPrecondition, "start before configure");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "already streaming");
  streaming_ = true;
  return Status::Ok();
}

Status DatasetReplay::Stop() noexcept {
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "not streaming");
  streaming_ = false;
  pool_.FreeAll();
  return Status::Ok();
}

void DatasetReplay::Close() noexcept {
  if (streaming_) (void)Stop();
  CloseSpool();
  configured_ = opened_ = false;
}

Status DatasetReplay::WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept {
  (void)timeout_ns;
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "WaitPair while not streaming");
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null frame");
  if (next_position_ >= played_count_) {
    if (!config_.loop) return Status(StatusCode::kOutOfRange, "end of the recording");
    next_position_ = 0;
  }
  const int l = pool_.Acquire(0);
  if (l < 0) {
    ++stats_.no_buffer_drops;
    return Status(StatusCode::kCapacityExceeded, "every buffer is held: release frames first");
  }
  const int r = pool_.Acquire(1);
  if (r < 0) {
    pool_.Free(0, l);
    ++stats_.no_buffer_drops;
    return Status(StatusCode::kCapacityExceeded, "every buffer is held: release frames first");
  }
  const PlaybackConfig& p = config_.playback;
  const std::size_t position = next_position_++;
  const std::size_t index = PlaybackSource(p, entry_count_, position);
  const Entry& e = entries_[index];
  Status s;
  if (config_.kind == DatasetKind::kSpool) {
    s = ReadSpoolImage(e.left_path, pool_.Image(0, l));
    if (s.ok()) s = ReadSpoolImage(e.right_path, pool_.Image(1, r));
  } else {
    s = decoder_.Decode(paths_.data() + e.left_path, pool_.Image(0, l));
    if (s.ok()) s = decoder_.Decode(paths_.data() + e.right_path, pool_.Image(1, r));
  }
  if (!s.ok()) {
    pool_.Free(0, l);
    pool_.Free(1, r);
    ++replay_stats_.decode_errors;
    ++stats_.data_errors;
    return s.WithKey("pair", static_cast<int>(index));
  }
  if (p.gain != 1.0) {
    ApplyGain(pool_.Image(0, l), gain_table_);
    ApplyGain(pool_.Image(1, r), gain_table_);
  }
  // Reversed orders get synthesised stamps (strictly increasing at stride x the interval);
  // the right image keeps its recorded offset from the left.
  const std::int64_t left_ns =
      PlaybackSynthesisesStamps(p) ? PlaybackStamp(p, entries_[p.start].left_ns, interval_ns_, position) : e.left_ns;
  const std::int64_t right_ns = left_ns + (e.right_ns - e.left_ns);
  hal::StereoFrame f;
  f.left = pool_.Image(0, l).View();
  f.right = pool_.Image(1, r).View();
  f.left_meta = hal::ImageMeta{e.left_sequence, left_ns, hal::TimestampMarks::kUnknown, CheckImage(f.left)};
  f.right_meta = hal::ImageMeta{e.right_sequence, right_ns, hal::TimestampMarks::kUnknown, CheckImage(f.right)};
  for (const hal::ImageMeta* m : {&f.left_meta, &f.right_meta}) {
    if ((m->flags & hal::kImageBlack) != 0) ++stats_.black_frames;
    if ((m->flags & hal::kImageSaturated) != 0) ++stats_.saturated_frames;
  }
  f.triggered = false;
  f.trigger_sequence = position;  // the playback position (RecordedStamp maps it back)
  f.trigger_time_ns = left_ns;
  f.pair_index = pair_index_++;
  f.handle = pool_.HandOut(l, r);
  *out = f;
  ++stats_.pairs_delivered;
  ++stats_.sync.pairs;
  return Status::Ok();
}

Status DatasetReplay::Release(const hal::StereoFrame& frame) noexcept {
  const Status s = configured_ ? pool_.Release(frame.handle)
                               : Status(StatusCode::kFailedPrecondition, "release on a closed camera");
  if (!s.ok()) ++stats_.release_errors;
  return s;
}

hal::CameraStats DatasetReplay::Stats() const noexcept {
  hal::CameraStats s = stats_;
  s.data_errors += replay_stats_.missing_left + replay_stats_.missing_right;
  s.sync.dropped_left = replay_stats_.unpaired_right;
  s.sync.dropped_right = replay_stats_.unpaired_left;
  return s;
}

}  // namespace swba::drivers
