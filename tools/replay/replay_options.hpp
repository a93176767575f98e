// swba_replay's command line: parsing and range checks, apart from main() so the tests can
// call them. Every bad value is exit code 2 with one line naming the option and its
// accepted range; nothing here aborts or throws out.
#pragma once

#include <cstddef>
#include <string>

#include "drivers/replay/playback.hpp"

namespace swba::tools {

inline constexpr long long kMaxReplayFrames = 1000000000;  // --frames upper bound

struct ReplayOptions {
  const char* euroc = nullptr;        // --euroc DIR
  const char* kitti = nullptr;        // --kitti DIR
  const char* rosbag = nullptr;       // --rosbag FILE (a ROS1 bag)
  const char* left_topic = nullptr;   // --left TOPIC (with --rosbag)
  const char* right_topic = nullptr;  // --right TOPIC (with --rosbag)
  const char* config_path = nullptr;  // --config F
  const char* mode = nullptr;         // --mode marginalize|fixed (validated)
  const char* out = nullptr;          // --out DIR
  bool realtime = false;
  bool quiet = false;
  bool deterministic = false;         // loop.deterministic: no wall-clock deadline in the solver
  long long frames = -1;              // --frames N; -1: not given
  drivers::PlaybackConfig playback;   // --stride, --start, --reverse | --palindrome, --gain
};

// The usage text (several lines, ending in a newline).
const char* ReplayUsage() noexcept;

// Parses argv. Returns 0, or 2 with a one-line message in *error ("--stride 0: out of range
// (accepted: an integer in [1, 1000])").
int ParseReplayOptions(int argc, const char* const* argv, ReplayOptions* out, std::string* error);

// The start/stride ranges that depend on the clip: the selection must hold at least two of
// its `pairs` recorded pairs. Returns 0, or 2 with the message in *error.
int CheckPlaybackAgainstClip(const drivers::PlaybackConfig& playback, std::size_t pairs, std::string* error);

}  // namespace swba::tools
