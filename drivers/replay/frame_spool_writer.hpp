// SpoolWriter: writes a frame spool (frame_spool.hpp) into an open file, the form in which
// swba_replay hands DatasetReplay a recording that is not a folder of PNG files (a ROS bag).
// Images are appended as they come; Finish writes the pair table and the header. Errors are
// a Status whose message says what failed; nothing is allocated.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "drivers/replay/frame_spool.hpp"

namespace swba::drivers {

class SpoolWriter {
 public:
  // fd: a file open for writing, written from offset 0. width x height: every image's size.
  Status Begin(int fd, int width, int height) noexcept;
  // Appends one packed 8-bit image of the Begin size; *index is its image index.
  Status AddImage(const std::uint8_t* grey, std::uint64_t* index) noexcept;
  // Writes the pair table and the header; `counts` gives the frames_*, unreadable_* and
  // unpaired_* fields (the rest is the writer's).
  Status Finish(const SpoolPair* pairs, std::size_t pair_count, const SpoolHeader& counts) noexcept;
  std::uint64_t image_count() const noexcept { return image_count_; }

 private:
  Status WriteAt(const void* data, std::size_t n, std::uint64_t offset) noexcept;

  int fd_ = -1;
  std::uint32_t width_ = 0, height_ = 0;
  std::uint64_t image_count_ = 0;
};

}  // namespace swba::drivers
