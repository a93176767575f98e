#include "drivers/replay/frame_spool_writer.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace swba::drivers {

Status SpoolWriter::WriteAt(const void* data, std::size_t n, std::uint64_t offset) noexcept {
  const auto* p = static_cast<const unsigned char*>(data);
  std::size_t done = 0;
  while (done < n) {
    const ssize_t put = ::pwrite(fd_, p + done, n - done, static_cast<off_t>(offset + done));
    if (put < 0 && errno == EINTR) continue;
    if (put <= 0) return Status(StatusCode::kIoError, "cannot write the frame spool (disk full?)", "spool");
    done += static_cast<std::size_t>(put);
  }
  return Status::Ok();
}

Status SpoolWriter::Begin(int fd, int width, int height) noexcept {
  if (fd < 0) return Status(StatusCode::kInvalidArgument, "no spool file", "spool");
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    return Status(StatusCode::kInvalidArgument, "image size out of range (1..8192 px)", "spool");
  }
  fd_ = fd;
  width_ = static_cast<std::uint32_t>(width);
  height_ = static_cast<std::uint32_t>(height);
  image_count_ = 0;
  if (::ftruncate(fd_, 0) != 0) return Status(StatusCode::kIoError, "cannot truncate the frame spool", "spool");
  SpoolHeader placeholder;  // not a spool until Finish writes the magic
  std::memset(placeholder.magic, 0, sizeof(placeholder.magic));
  return WriteAt(&placeholder, sizeof(placeholder), 0);
}

Status SpoolWriter::AddImage(const std::uint8_t* grey, std::uint64_t* index) noexcept {
  if (fd_ < 0) return Status(StatusCode::kFailedPrecondition, "AddImage before Begin", "spool");
  const std::uint64_t bytes = static_cast<std::uint64_t>(width_) * height_;
  SWBA_RETURN_IF_ERROR(WriteAt(grey, static_cast<std::size_t>(bytes), sizeof(SpoolHeader) + image_count_ * bytes));
  *index = image_count_++;
  return Status::Ok();
}

Status SpoolWriter::Finish(const SpoolPair* pairs, std::size_t pair_count, const SpoolHeader& counts) noexcept {
  if (fd_ < 0) return Status(StatusCode::kFailedPrecondition, "Finish before Begin", "spool");
  SpoolHeader h = counts;
  std::memcpy(h.magic, kSpoolMagic, sizeof(h.magic));
  h.width = width_;
  h.height = height_;
  h.image_count = image_count_;
  h.pair_count = pair_count;
  h.table_offset = sizeof(SpoolHeader) + image_count_ * static_cast<std::uint64_t>(width_) * height_;
  if (pair_count > 0) SWBA_RETURN_IF_ERROR(WriteAt(pairs, pair_count * sizeof(SpoolPair), h.table_offset));
  return WriteAt(&h, sizeof(h), 0);
}

}  // namespace swba::drivers
