#include "replay_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace swba::tools {
namespace {

std::string Quote(const char* s) { return s == nullptr ? std::string("(none)") : std::string(s); }

// A whole decimal integer in [lo, hi]; false with *error naming the option and the range.
bool ParseInteger(const char* option, const char* text, long long lo, long long hi, long long* out,
                  std::string* error) {
  const std::string range = "(accepted: an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "])";
  if (text == nullptr) {
    *error = std::string(option) + " needs a value " + range;
    return false;
  }
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  const bool digits = text[0] != '\0' && text[0] != ' ' && end != text && *end == '\0';
  if (!digits) {
    *error = std::string(option) + " " + Quote(text) + ": not an integer " + range;
    return false;
  }
  if (errno == ERANGE || v < lo || v > hi) {
    *error = std::string(option) + " " + Quote(text) + ": out of range " + range;
    return false;
  }
  *out = v;
  return true;
}

bool ParseGain(const char* text, double* out, std::string* error) {
  const char* range = "(accepted: a number in [0.1, 10])";
  if (text == nullptr) {
    *error = std::string("--gain needs a value ") + range;
    return false;
  }
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (text[0] == '\0' || text[0] == ' ' || end == text || *end != '\0') {
    *error = "--gain " + Quote(text) + ": not a number " + range;
    return false;
  }
  if (!std::isfinite(v) || v < drivers::kMinPlaybackGain || v > drivers::kMaxPlaybackGain) {
    *error = "--gain " + Quote(text) + ": out of range " + range;
    return false;
  }
  *out = v;
  return true;
}

}  // namespace

const char* ReplayUsage() noexcept {
  return "usage: swba_replay --euroc DIR | --kitti DIR | --rosbag FILE --left TOPIC --right TOPIC\n"
         "                   [--config F] [--mode marginalize|fixed] [--out DIR]\n"
         "                   [--realtime] [--deterministic] [--frames N] [--quiet]\n"
         "                   [--stride K] [--start N] [--reverse | --palindrome] [--gain G]\n"
         "  --rosbag FILE   a ROS1 bag: sensor_msgs/Image mono8 or mono16 on the two topics, paired by\n"
         "                  header.stamp; needs --config F with a calibration (a bag carries none)\n"
         "  --stride K      every K-th recorded pair, K in [1, 1000] (ground truth follows)\n"
         "  --start N       the selection begins at recorded pair N (0-based), N in [0, 1000000]\n"
         "  --reverse       play the selection last to first (stamps synthesised, increasing)\n"
         "  --palindrome    forward, then back to the first pair (the turning pair once)\n"
         "  --gain G        scale both images' brightness by G in [0.1, 10], saturating at 255\n"
         "  --deterministic no wall-clock deadline in the solver: the same input gives the same output\n";
}

int ParseReplayOptions(int argc, const char* const* argv, ReplayOptions* out, std::string* error) {
  error->clear();
  ReplayOptions o;
  bool reverse = false, palindrome = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* value = i + 1 < argc ? argv[i + 1] : nullptr;
    auto text_option = [&](const char* name, const char** dst) {
      if (std::strcmp(a, name) != 0) return false;
      if (value == nullptr) {
        *error = std::string(name) + " needs a value";
        return true;
      }
      *dst = value;
      ++i;
      return true;
    };
    long long v = 0;
    if (text_option("--euroc", &o.euroc) || text_option("--kitti", &o.kitti) || text_option("--rosbag", &o.rosbag) ||
        text_option("--left", &o.left_topic) || text_option("--right", &o.right_topic) ||
        text_option("--config", &o.config_path) || text_option("--mode", &o.mode) || text_option("--out", &o.out)) {
      if (!error->empty()) return 2;
    } else if (std::strcmp(a, "--frames") == 0) {
      if (!ParseInteger(a, value, 0, kMaxReplayFrames, &o.frames, error)) return 2;
      ++i;
    } else if (std::strcmp(a, "--stride") == 0) {
      if (!ParseInteger(a, value, 1, drivers::kMaxPlaybackStride, &v, error)) return 2;
      o.playback.stride = static_cast<std::uint32_t>(v);
      ++i;
    } else if (std::strcmp(a, "--start") == 0) {
      if (!ParseInteger(a, value, 0, drivers::kMaxPlaybackStart, &v, error)) return 2;
      o.playback.start = static_cast<std::uint32_t>(v);
      ++i;
    } else if (std::strcmp(a, "--gain") == 0) {
      if (!ParseGain(value, &o.playback.gain, error)) return 2;
      ++i;
    } else if (std::strcmp(a, "--reverse") == 0) {
      reverse = true;
    } else if (std::strcmp(a, "--palindrome") == 0) {
      palindrome = true;
    } else if (std::strcmp(a, "--realtime") == 0) {
      o.realtime = true;
    } else if (std::strcmp(a, "--deterministic") == 0) {
      o.deterministic = true;
    } else if (std::strcmp(a, "--quiet") == 0) {
      o.quiet = true;
    } else {
      *error = "unknown option " + Quote(a);
      return 2;
    }
  }
  if ((o.euroc != nullptr ? 1 : 0) + (o.kitti != nullptr ? 1 : 0) + (o.rosbag != nullptr ? 1 : 0) != 1) {
    *error = "exactly one of --euroc DIR, --kitti DIR and --rosbag FILE is needed";
    return 2;
  }
  if (o.rosbag != nullptr && (o.left_topic == nullptr || o.right_topic == nullptr)) {
    *error = "--rosbag needs --left TOPIC and --right TOPIC (the two sensor_msgs/Image topics)";
    return 2;
  }
  if (o.rosbag == nullptr && (o.left_topic != nullptr || o.right_topic != nullptr)) {
    *error = "--left and --right name the topics of a --rosbag FILE (accepted only with --rosbag)";
    return 2;
  }
  if (o.mode != nullptr && std::strcmp(o.mode, "fixed") != 0 && std::strcmp(o.mode, "marginalize") != 0) {
    *error = "--mode " + Quote(o.mode) + ": unknown (accepted: marginalize, fixed)";
    return 2;
  }
  if (reverse && palindrome) {
    *error = "--reverse and --palindrome exclude each other (accepted: at most one of them)";
    return 2;
  }
  o.playback.order = reverse      ? drivers::PlaybackOrder::kReverse
                     : palindrome ? drivers::PlaybackOrder::kPalindrome
                                  : drivers::PlaybackOrder::kForward;
  *out = o;
  return 0;
}

int CheckPlaybackAgainstClip(const drivers::PlaybackConfig& p, std::size_t pairs, std::string* error) {
  if (drivers::PlaybackSelected(p, pairs) >= 2) return 0;
  const std::string clip = "this clip has " + std::to_string(pairs) + " pairs";
  if (pairs < 2 || p.stride + 1 > pairs) {
    *error = "--stride " + std::to_string(p.stride) + ": out of range for this clip (accepted: an integer in [1, " +
             std::to_string(pairs < 2 ? 1 : pairs - 1) + "]; " + clip + ")";
    return 2;
  }
  *error = "--start " + std::to_string(p.start) + ": out of range for this clip with --stride " +
           std::to_string(p.stride) + " (accepted: an integer in [0, " + std::to_string(pairs - 1 - p.stride) +
           "], which leaves at least 2 pairs; " + clip + ")";
  return 2;
}

}  // namespace swba::tools
