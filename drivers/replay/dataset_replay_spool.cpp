// DatasetReplay on a frame spool (frame_spool.hpp): the header and pair table are read and
// checked at Open; WaitPair reads each image with one pread into the pool's buffer. A
// ground-truth file is TUM text of the body pose, as for EuRoC.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

#include "drivers/replay/dataset_replay.hpp"
#include "drivers/replay/frame_spool.hpp"

namespace swba::drivers {
namespace {

// Reads exactly n bytes at offset; false on a short read or an error.
bool ReadAt(int fd, void* dst, std::size_t n, std::uint64_t offset) noexcept {
  auto* p = static_cast<unsigned char*>(dst);
  std::size_t done = 0;
  while (done < n) {
    const ssize_t got = ::pread(fd, p + done, n - done, static_cast<off_t>(offset + done));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    done += static_cast<std::size_t>(got);
  }
  return true;
}

}  // namespace

void DatasetReplay::CloseSpool() noexcept {
  if (spool_fd_ >= 0) ::close(spool_fd_);
  spool_fd_ = -1;
}

Status DatasetReplay::OpenSpool() noexcept {
  CloseSpool();
  spool_fd_ = ::open(config_.root, O_RDONLY | O_CLOEXEC);
  if (spool_fd_ < 0) return Status(StatusCode::kNotFound, "cannot open the frame spool", "root");
  struct stat st {};
  if (::fstat(spool_fd_, &st) != 0 || st.st_size < 0)
    return Status(StatusCode::kIoError, "cannot stat the frame spool", "root");
  const std::uint64_t file_bytes = static_cast<std::uint64_t>(st.st_size);
  SpoolHeader h;
  if (!ReadAt(spool_fd_, &h, sizeof(h), 0) || !SpoolMagicOk(h)) {
    return Status(StatusCode::kParseError, "not a frame spool (bad header)", "root");
  }
  if (h.width == 0 || h.height == 0 || h.width > 8192 || h.height > 8192) {
    return Status(StatusCode::kParseError, "frame spool image size out of range (1..8192 px)", "root");
  }
  if (h.pair_count > kMaxFrames || h.image_count > 2 * kMaxFrames) {
    return Status(StatusCode::kCapacityExceeded, "frame spool holds more pairs than the replay's capacity", "root");
  }
  const std::uint64_t image_bytes = static_cast<std::uint64_t>(h.width) * h.height;
  const std::uint64_t images_end = sizeof(SpoolHeader) + h.image_count * image_bytes;
  if (h.table_offset < images_end || h.table_offset > file_bytes ||
      (file_bytes - h.table_offset) / sizeof(SpoolPair) < h.pair_count) {
    return Status(StatusCode::kParseError, "frame spool shorter than its header says", "root");
  }
  replay_stats_.rows_left = h.frames_left;
  replay_stats_.rows_right = h.frames_right;
  replay_stats_.missing_left = h.unreadable_left;
  replay_stats_.missing_right = h.unreadable_right;
  replay_stats_.unpaired_left = h.unpaired_left;
  replay_stats_.unpaired_right = h.unpaired_right;
  const std::size_t pairs = static_cast<std::size_t>(h.pair_count);
  SWBA_RETURN_IF_ERROR(entries_.Allocate(pairs + 1));
  InitBuffer<SpoolPair> table;  // Open-time scratch
  SWBA_RETURN_IF_ERROR(table.Allocate(pairs + 1));
  if (pairs > 0 && !ReadAt(spool_fd_, table.data(), pairs * sizeof(SpoolPair), h.table_offset)) {
    return Status(StatusCode::kIoError, "cannot read the frame spool's pair table", "root");
  }
  for (std::size_t k = 0; k < pairs; ++k) {
    const SpoolPair& p = table[k];
    const bool stamps_ok = p.left_ns <= hal::kMaxTimestampNs && p.left_ns >= -hal::kMaxTimestampNs &&
                           p.right_ns <= hal::kMaxTimestampNs && p.right_ns >= -hal::kMaxTimestampNs &&
                           (k == 0 || p.left_ns > table[k - 1].left_ns);
    if (!stamps_ok)
      return Status(StatusCode::kParseError, "frame spool stamps must increase within +-2^62 ns", "pair",
                    static_cast<int>(k));
    if (p.left_image >= h.image_count || p.right_image >= h.image_count) {
      return Status(StatusCode::kParseError, "frame spool pair names an image it does not hold", "pair",
                    static_cast<int>(k));
    }
    Entry& e = entries_[entry_count_++];
    e.left_ns = p.left_ns;
    e.right_ns = p.right_ns;
    e.left_sequence = p.left_sequence;
    e.right_sequence = p.right_sequence;
    e.left_path = static_cast<std::uint32_t>(p.left_image);  // < 2 * kMaxFrames
    e.right_path = static_cast<std::uint32_t>(p.right_image);
  }
  replay_stats_.pairs_available = entry_count_;
  if (entry_count_ == 0) return Status(StatusCode::kNotFound, "no stereo pair in the frame spool", "root");
  if (config_.ground_truth_path != nullptr) {
    // As for EuRoC: TUM poses of the body; the caller's calibration places the left camera.
    const Status s = LoadTumGroundTruth(config_.ground_truth_path);
    if (!s.ok()) return s.WithKey("ground_truth_path");
    ground_truth_frame_ = GroundTruthFrame::kBody;
  }
  calibration_.width = static_cast<int>(h.width);
  calibration_.height = static_cast<int>(h.height);
  calibration_.rectified = false;
  calibration_.rate_hz = 0.0;
  SWBA_RETURN_IF_ERROR(SetUpPlayback());
  // The source states no rate: the median spacing of the pairs gives it.
  calibration_.rate_hz = 1e9 / static_cast<double>(interval_ns_);
  return Status::Ok();
}

Status DatasetReplay::ReadSpoolImage(std::uint32_t image, const MutableImageView& out) noexcept {
  const std::uint64_t bytes = static_cast<std::uint64_t>(out.width) * static_cast<std::uint64_t>(out.height);
  if (spool_fd_ < 0 || out.stride != out.width) return Status(StatusCode::kFailedPrecondition, "frame spool not open");
  if (!ReadAt(spool_fd_, out.data, static_cast<std::size_t>(bytes), sizeof(SpoolHeader) + image * bytes)) {
    return Status(StatusCode::kDataLoss, "frame spool image unreadable (truncated file)");
  }
  return Status::Ok();
}

}  // namespace swba::drivers
