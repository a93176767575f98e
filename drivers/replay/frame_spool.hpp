// The frame spool: already converted 8-bit grey stereo pairs in one flat file, the form in
// which a recording that is not a folder of PNG files (a ROS bag: tools/replay) reaches
// DatasetReplay (DatasetKind::kSpool).
//
// Layout (host byte order: the file is written and read on the same machine, next to the
// run, and never shipped):
//   SpoolHeader                                   at 0
//   image_count images of width x height bytes    at sizeof(SpoolHeader), in writing order,
//                                                 rows packed (stride == width)
//   pair_count SpoolPair rows                     at table_offset, by increasing left stamp
// A pair names its two images by index, so a writer appends each image as it reads it and
// writes the pairing once it knows it; images that ended up in no pair stay unreferenced.
// The header also carries what the writer could not pair or read, per side, so the
// camera's counters tell the same story as the writer's report.
//
// Reading a pair is two pread calls into the caller's buffers: no heap, no decoding.
#pragma once

#include <cstdint>
#include <cstring>

namespace swba::drivers {

inline constexpr char kSpoolMagic[8] = {'S', 'W', 'B', 'A', 'F', 'S', 'P', '1'};

struct SpoolHeader {
  char magic[8] = {'S', 'W', 'B', 'A', 'F', 'S', 'P', '1'};
  std::uint32_t width = 0;            // [px]
  std::uint32_t height = 0;           // [px]
  std::uint64_t image_count = 0;      // images stored (both sides)
  std::uint64_t pair_count = 0;       // rows of the pair table
  std::uint64_t table_offset = 0;     // [bytes from the file start]
  std::uint64_t frames_left = 0;      // frames the source held per side (read or not)
  std::uint64_t frames_right = 0;
  std::uint64_t unreadable_left = 0;  // frames the source listed but could not deliver
  std::uint64_t unreadable_right = 0;
  std::uint64_t unpaired_left = 0;    // read frames with no partner within the tolerance
  std::uint64_t unpaired_right = 0;
};
static_assert(sizeof(SpoolHeader) == 88, "the spool header is 88 bytes");

struct SpoolPair {
  std::int64_t left_ns = 0;           // [ns]
  std::int64_t right_ns = 0;          // [ns]
  std::uint64_t left_sequence = 0;    // the frame's position on its side in the source
  std::uint64_t right_sequence = 0;
  std::uint64_t left_image = 0;       // image index in the spool
  std::uint64_t right_image = 0;
};
static_assert(sizeof(SpoolPair) == 48, "a spool pair row is 48 bytes");

inline bool SpoolMagicOk(const SpoolHeader& h) noexcept {
  return std::memcmp(h.magic, kSpoolMagic, sizeof(kSpoolMagic)) == 0;
}

}  // namespace swba::drivers
