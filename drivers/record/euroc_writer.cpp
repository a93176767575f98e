#include "drivers/record/euroc_writer.hpp"

#include <cstdio>
#include <cstring>

namespace swba::drivers {
namespace {

const char* const kLogPaths[4] = {"mav0/cam0/data.csv", "mav0/cam1/data.csv", "mav0/trigger0/data.csv",
                                  "mav0/state_groundtruth_estimate0/data.csv"};
const char* const kLogHeaders[4] = {
    "#timestamp [ns],filename\n",
    "#timestamp [ns],filename\n",
    "#timestamp [ns],sequence,triggered,cam0 [ns],cam1 [ns],cam0 sequence,cam1 sequence\n",
    "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n"};

// The sensor.yaml of one camera, in EuRoC's layout (numbers round-trip: %.17g).
int FormatSensorYaml(char* out, std::size_t n, int camera, const EurocCameraInfo& c) noexcept {
  const double* t = c.T_BS;
  return std::snprintf(
      out, n,
      "%%YAML:1.0\n"
      "# General sensor definitions.\n"
      "sensor_type: camera\n"
      "comment: swba recording, cam%d (%s)\n"
      "\n"
      "# Sensor extrinsics wrt. the body-frame.\n"
      "T_BS:\n"
      "  cols: 4\n"
      "  rows: 4\n"
      "  data: [%.17g, %.17g, %.17g, %.17g,\n"
      "         %.17g, %.17g, %.17g, %.17g,\n"
      "         %.17g, %.17g, %.17g, %.17g,\n"
      "         %.17g, %.17g, %.17g, %.17g]\n"
      "\n"
      "# Camera specific definitions.\n"
      "rate_hz: %.17g\n"
      "resolution: [%d, %d]\n"
      "camera_model: pinhole\n"
      "intrinsics: [%.17g, %.17g, %.17g, %.17g] #fu, fv, cu, cv\n"
      "distortion_model: %s\n"
      "distortion_coefficients: [%.17g, %.17g, %.17g, %.17g]\n",
      camera, camera == 0 ? "left" : "right", t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11],
      t[12], t[13], t[14], t[15], c.rate_hz, c.width, c.height, c.intrinsics[0], c.intrinsics[1], c.intrinsics[2],
      c.intrinsics[3], c.equidistant ? "equidistant" : "radial-tangential", c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3]);
}

}  // namespace

Status EurocWriter::Fail(const Status& s, const char* path) noexcept {
  std::snprintf(failed_path_, sizeof(failed_path_), "%s", path);
  return s;
}

Status EurocWriter::Open(RecordStorage* storage, const char* root, const EurocCameraInfo cameras[2],
                         bool with_ground_truth) noexcept {
  Close();
  if (storage == nullptr || root == nullptr || root[0] == '\0') {
    return Status(StatusCode::kInvalidArgument, "no recording folder", "directory");
  }
  if (std::strlen(root) >= kMaxRoot) return Status(StatusCode::kInvalidArgument, "path too long", "directory");
  storage_ = storage;
  std::snprintf(root_, sizeof(root_), "%s", root);
  failed_path_[0] = '\0';
  stats_ = EurocWriterStats{};
  have_last_ = false;
  with_ground_truth_ = with_ground_truth;
  static const char* const kDirs[] = {"mav0/cam0/data", "mav0/cam1/data", "mav0/trigger0",
                                      "mav0/state_groundtruth_estimate0"};
  for (int d = 0; d < (with_ground_truth ? 4 : 3); ++d) {
    std::snprintf(path_, sizeof(path_), "%s/%s", root_, kDirs[d]);
    const Status s = storage_->MakeDirectories(path_);
    if (!s.ok()) return Fail(s, path_);
  }
  char yaml[2048];
  for (int c = 0; c < 2; ++c) {
    const int n = FormatSensorYaml(yaml, sizeof(yaml), c, cameras[c]);
    if (n < 0 || static_cast<std::size_t>(n) >= sizeof(yaml)) return Status(StatusCode::kInvalidArgument, "sensor.yaml too long");
    std::snprintf(path_, sizeof(path_), "%s/mav0/cam%d/sensor.yaml", root_, c);
    const Status s = storage_->WriteFile(path_, reinterpret_cast<const std::uint8_t*>(yaml), static_cast<std::size_t>(n));
    if (!s.ok()) return Fail(s, path_);
  }
  for (int l = 0; l < (with_ground_truth ? 4 : 3); ++l) {
    std::snprintf(path_, sizeof(path_), "%s/%s", root_, kLogPaths[l]);
    Status s = storage_->OpenLog(path_, &logs_[l]);
    if (s.ok()) s = storage_->Append(logs_[l], kLogHeaders[l], std::strlen(kLogHeaders[l]));
    if (!s.ok()) return Fail(s, path_);
    log_bytes_[l] = std::strlen(kLogHeaders[l]);
  }
  return Status::Ok();
}

Status EurocWriter::WriteImage(int camera, std::int64_t stamp_ns, const MutableImageView& image,
                               PngEncoder* encoder) noexcept {
  std::snprintf(path_, sizeof(path_), "%s/mav0/cam%d/data/%lld.png", root_, camera, static_cast<long long>(stamp_ns));
  Status s = encoder->Encode(image.View());
  if (s.ok()) s = storage_->WriteFile(path_, encoder->data(), encoder->size());
  if (!s.ok()) return Fail(s, path_);
  stats_.png_bytes += encoder->size();
  return Status::Ok();
}

Status EurocWriter::AppendRows(const RecordedPair& p) noexcept {
  char rows[kLogs][320];
  int n[kLogs] = {0, 0, 0, 0};
  const long long l = p.left_meta.timestamp_ns, r = p.right_meta.timestamp_ns;
  n[kCam0] = std::snprintf(rows[kCam0], sizeof(rows[kCam0]), "%lld,%lld.png\n", l, l);
  n[kCam1] = std::snprintf(rows[kCam1], sizeof(rows[kCam1]), "%lld,%lld.png\n", r, r);
  n[kTrigger] = std::snprintf(rows[kTrigger], sizeof(rows[kTrigger]), "%lld,%llu,%d,%lld,%lld,%llu,%llu\n",
                              static_cast<long long>(p.trigger_time_ns),
                              static_cast<unsigned long long>(p.trigger_sequence), p.triggered ? 1 : 0, l, r,
                              static_cast<unsigned long long>(p.left_meta.sequence),
                              static_cast<unsigned long long>(p.right_meta.sequence));
  const bool pose = with_ground_truth_ && p.pose.valid;
  if (pose) {
    const double* t = p.pose.position_m;
    const double* q = p.pose.orientation_xyzw;
    n[kGroundTruth] = std::snprintf(rows[kGroundTruth], sizeof(rows[kGroundTruth]),
                                    "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", l, t[0], t[1], t[2], q[3],
                                    q[0], q[1], q[2]);
  }
  // The auxiliary rows first, the two index rows last: whatever data.csv lists is complete.
  static const Log kOrder[kLogs] = {kTrigger, kGroundTruth, kCam0, kCam1};
  for (int k = 0; k < kLogs; ++k) {
    const Log log = kOrder[k];
    if (log == kGroundTruth && !pose) continue;
    Status s = storage_->Append(logs_[log], rows[log], static_cast<std::size_t>(n[log]));
    if (!s.ok()) {
      for (int undo = 0; undo < k; ++undo) {
        const Log u = kOrder[undo];
        if (u == kGroundTruth && !pose) continue;
        (void)storage_->Truncate(logs_[u], log_bytes_[u]);
      }
      std::snprintf(path_, sizeof(path_), "%s/%s", root_, kLogPaths[log]);
      return Fail(s, path_);
    }
  }
  for (int k = 0; k < kLogs; ++k) {
    if (k == kGroundTruth && !pose) continue;
    log_bytes_[k] += static_cast<std::size_t>(n[k]);
  }
  return Status::Ok();
}

Status EurocWriter::WritePair(const RecordedPair& p, PngEncoder* encoder) noexcept {
  if (storage_ == nullptr) return Status(StatusCode::kFailedPrecondition, "writer not open");
  const std::int64_t l = p.left_meta.timestamp_ns, r = p.right_meta.timestamp_ns;
  if (have_last_ && (l <= last_left_ns_ || r <= last_right_ns_)) {
    ++stats_.out_of_order;  // the replay refuses stamps that do not increase
    return Status::Ok();
  }
  Status s = WriteImage(0, l, p.left, encoder);
  if (!s.ok()) return s;
  s = WriteImage(1, r, p.right, encoder);
  if (!s.ok()) {
    std::snprintf(path_, sizeof(path_), "%s/mav0/cam0/data/%lld.png", root_, static_cast<long long>(l));
    storage_->Remove(path_);
    return s;
  }
  for (int c = 0; c < 2 && s.ok(); ++c) {
    std::snprintf(path_, sizeof(path_), "%s/mav0/cam%d/data", root_, c);
    s = storage_->SyncDirectory(path_);
    if (!s.ok()) (void)Fail(s, path_);
  }
  if (s.ok()) s = AppendRows(p);
  if (!s.ok()) {
    for (int c = 0; c < 2; ++c) {
      std::snprintf(path_, sizeof(path_), "%s/mav0/cam%d/data/%lld.png", root_, c,
                    static_cast<long long>(c == 0 ? l : r));
      storage_->Remove(path_);
    }
    return s;
  }
  have_last_ = true;
  last_left_ns_ = l;
  last_right_ns_ = r;
  ++stats_.written;
  return Status::Ok();
}

void EurocWriter::Close() noexcept {
  if (storage_ == nullptr) return;
  for (int& h : logs_) {
    if (h >= 0) storage_->Close(h);
    h = -1;
  }
  storage_ = nullptr;
}

}  // namespace swba::drivers
