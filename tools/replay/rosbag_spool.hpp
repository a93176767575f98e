// A ROS1 bag's two sensor_msgs/Image topics as a frame spool (drivers/replay/frame_spool.hpp),
// for swba_replay --rosbag. Host code: Debian's librosbag-storage-dev reads the bag, the
// message type comes from libsensor-msgs-dev; built only where both are found.
//
// One pass over the bag at start-up (the heap is allowed then; the replay loop afterwards
// only preads the spool):
//   1. The bag's connections for each topic must be sensor_msgs/Image with its md5sum;
//      a missing topic, another type or a changed md5sum is a fatal error naming them.
//   2. Each message is deserialised and converted to 8-bit grey, as the V4L2 driver
//      converts (drivers/linux/pixel_convert.hpp): mono8 copied, mono16 keeps the top byte
//      (Y16; Y16_BE when is_bigendian). Any other encoding is a fatal error that names it,
//      as is an image whose size differs from the first one.
//   3. A message the library cannot read (a corrupt or truncated chunk: bz2 and lz4 chunks
//      are checked by their decompressor; an uncompressed chunk only where the damage breaks
//      a record's structure or the image's size) is counted on its side, reported with its
//      topic, position and the library's message, and skipped; the rest is read on.
//   4. Each side is ordered by header.stamp; a stamp equal to an earlier one on the same
//      side is dropped and counted. The sides pair by stamp within the tolerance
//      (drivers/replay/stamp_pairing.hpp, the rule of the EuRoC folders); the rest is
//      counted as unpaired.
// Bounded: at most DatasetReplay::kMaxFrames frames per side are read; later ones are
// counted as beyond capacity and not played.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace swba::tools {

struct RosbagSpoolOptions {
  std::string path;                       // the .bag file
  std::string topics[2];                  // left, right (a missing leading '/' is added)
  std::int64_t pair_tolerance_ns = 1000000;  // largest |t_left - t_right| of a pair [ns]
};

struct RosbagSideReport {
  std::string topic;
  std::string encoding;                   // of the first image read
  std::uint64_t messages = 0;             // in the bag's index
  std::uint64_t read = 0;                 // deserialised and converted
  std::uint64_t unreadable = 0;           // the library could not read them (corrupt chunk)
  std::uint64_t duplicate_stamps = 0;     // header.stamp of an earlier frame of this side: dropped
  std::uint64_t beyond_capacity = 0;      // past DatasetReplay::kMaxFrames: not read
  std::uint64_t unpaired = 0;             // read, no partner within the tolerance
};

struct RosbagSpoolReport {
  RosbagSideReport side[2];
  std::uint64_t pairs = 0;
  int width = 0, height = 0;              // [px]
  std::vector<std::string> problems;      // one line per unreadable message (the first kMaxProblemLines)
  static constexpr std::size_t kMaxProblemLines = 16;
};

// Reads the bag into the spool file `spool_fd` (open for reading and writing, empty).
// True on success (frames may still have been skipped: see the report); false with a
// one-line message in *error for a fatal problem.
bool WriteRosbagSpool(const RosbagSpoolOptions& options, int spool_fd, RosbagSpoolReport* report, std::string* error);

// "6 pairs of 752x480 (tolerance 1 ms); left /cam0/image_raw (mono8): 8 messages, 1 unreadable, ..."
std::string RosbagSummary(const RosbagSpoolReport& report, std::int64_t pair_tolerance_ns);

}  // namespace swba::tools
