// swba_replay's command line (tools/replay/replay_options.hpp): the playback options parse
// and combine; every bad value is exit code 2 with the option and its accepted range.
#include <string>
#include <vector>

#include "replay_options.hpp"
#include "test_support.hpp"

using namespace swba::tools;
using swba::drivers::PlaybackOrder;

namespace {

struct Parsed {
  int code = -1;
  ReplayOptions options;
  std::string error;
};

Parsed Parse(std::vector<const char*> args) {
  args.insert(args.begin(), "swba_replay");
  Parsed p;
  p.code = ParseReplayOptions(static_cast<int>(args.size()), args.data(), &p.options, &p.error);
  return p;
}

// Exit code 2 and a message holding every one of `parts`.
void RequireRejected(std::vector<const char*> args, std::vector<std::string> parts) {
  args.insert(args.begin(), {"--kitti", "/data/kitti"});
  const Parsed p = Parse(args);
  INFO(p.error);
  REQUIRE(p.code == 2);
  for (const std::string& part : parts) CHECK(p.error.find(part) != std::string::npos);
}

}  // namespace

TEST_CASE("replay options: the playback options parse and combine") {
  Parsed p = Parse({"--kitti", "/d", "--stride", "2", "--start", "10", "--reverse"});
  REQUIRE(p.code == 0);
  CHECK(std::string(p.options.kitti) == "/d");
  CHECK(p.options.playback.stride == 2);
  CHECK(p.options.playback.start == 10);
  CHECK(p.options.playback.order == PlaybackOrder::kReverse);
  CHECK(p.options.playback.gain == 1.0);
  p = Parse({"--euroc", "/e", "--palindrome", "--gain", "0.5", "--mode", "fixed", "--deterministic", "--quiet",
             "--frames", "40", "--out", "/tmp/x"});
  REQUIRE(p.code == 0);
  CHECK(p.options.playback.order == PlaybackOrder::kPalindrome);
  CHECK(p.options.playback.gain == 0.5);
  CHECK(p.options.deterministic);
  CHECK(p.options.quiet);
  CHECK(p.options.frames == 40);
  CHECK(std::string(p.options.mode) == "fixed");
  p = Parse({"--kitti", "/d"});
  REQUIRE(p.code == 0);
  CHECK(p.options.playback.identity());
  CHECK(p.options.frames == -1);
  CHECK_FALSE(p.options.deterministic);
  // The range ends are accepted.
  CHECK(Parse({"--kitti", "/d", "--stride", "1000", "--start", "1000000", "--gain", "10"}).code == 0);
  CHECK(Parse({"--kitti", "/d", "--stride", "1", "--start", "0", "--gain", "0.1"}).code == 0);
}

TEST_CASE("replay options: bad values exit 2 naming the option and the accepted range") {
  RequireRejected({"--stride", "0"}, {"--stride 0", "out of range", "[1, 1000]"});
  RequireRejected({"--stride", "1001"}, {"--stride 1001", "[1, 1000]"});
  RequireRejected({"--stride", "-3"}, {"--stride -3", "[1, 1000]"});
  RequireRejected({"--stride", "two"}, {"--stride two", "not an integer", "[1, 1000]"});
  RequireRejected({"--stride", "2x"}, {"--stride 2x", "not an integer"});
  RequireRejected({"--stride", ""}, {"not an integer", "[1, 1000]"});
  RequireRejected({"--stride", "99999999999999999999"}, {"out of range", "[1, 1000]"});
  RequireRejected({"--stride"}, {"--stride needs a value", "[1, 1000]"});
  RequireRejected({"--start", "-1"}, {"--start -1", "[0, 1000000]"});
  RequireRejected({"--start", "1.5"}, {"--start 1.5", "not an integer", "[0, 1000000]"});
  RequireRejected({"--gain", "0"}, {"--gain 0", "out of range", "[0.1, 10]"});
  RequireRejected({"--gain", "10.01"}, {"--gain 10.01", "[0.1, 10]"});
  RequireRejected({"--gain", "-1"}, {"--gain -1", "[0.1, 10]"});
  RequireRejected({"--gain", "inf"}, {"--gain inf", "[0.1, 10]"});
  RequireRejected({"--gain", "nan"}, {"--gain nan", "[0.1, 10]"});
  RequireRejected({"--gain", "bright"}, {"--gain bright", "not a number", "[0.1, 10]"});
  RequireRejected({"--gain"}, {"--gain needs a value", "[0.1, 10]"});
  RequireRejected({"--reverse", "--palindrome"}, {"--reverse and --palindrome", "at most one"});
  RequireRejected({"--frames", "-5"}, {"--frames -5", "[0, 1000000000]"});
  RequireRejected({"--mode", "batch"}, {"--mode batch", "marginalize, fixed"});
  RequireRejected({"--out"}, {"--out needs a value"});
  RequireRejected({"--strid", "2"}, {"unknown option --strid"});
  const Parsed none = Parse({"--stride", "2"});
  CHECK(none.code == 2);
  CHECK(none.error.find("--euroc DIR, --kitti DIR and --rosbag FILE") != std::string::npos);
  CHECK(Parse({"--euroc", "/e", "--kitti", "/k"}).code == 2);
  CHECK(std::string(ReplayUsage()).find("--palindrome") != std::string::npos);
}

TEST_CASE("replay options: start and stride must leave two pairs of the clip") {
  swba::drivers::PlaybackConfig p;
  std::string error;
  CHECK(CheckPlaybackAgainstClip(p, 51, &error) == 0);
  p.start = 49;
  CHECK(CheckPlaybackAgainstClip(p, 51, &error) == 0);  // pairs 49 and 50
  p.start = 50;
  REQUIRE(CheckPlaybackAgainstClip(p, 51, &error) == 2);
  CHECK(error.find("--start 50") != std::string::npos);
  CHECK(error.find("[0, 49]") != std::string::npos);
  CHECK(error.find("51 pairs") != std::string::npos);
  p.start = 20;
  p.stride = 30;
  CHECK(CheckPlaybackAgainstClip(p, 51, &error) == 0);  // 20 and 50
  p.stride = 31;
  REQUIRE(CheckPlaybackAgainstClip(p, 51, &error) == 2);
  CHECK(error.find("--start 20") != std::string::npos);
  CHECK(error.find("[0, 19]") != std::string::npos);
  p.start = 0;
  p.stride = 51;
  REQUIRE(CheckPlaybackAgainstClip(p, 51, &error) == 2);
  CHECK(error.find("--stride 51") != std::string::npos);
  CHECK(error.find("[1, 50]") != std::string::npos);
  p.stride = 1;
  CHECK(CheckPlaybackAgainstClip(p, 1, &error) == 2);  // one pair: no trajectory
  CHECK(CheckPlaybackAgainstClip(p, 0, &error) == 2);
}

TEST_CASE("replay options: --rosbag takes the bag and its two topics, and only with them") {
  Parsed p = Parse({"--rosbag", "/b.bag", "--left", "/cam0/image_raw", "--right", "/cam1/image_raw", "--stride", "2"});
  REQUIRE(p.code == 0);
  CHECK(std::string(p.options.rosbag) == "/b.bag");
  CHECK(std::string(p.options.left_topic) == "/cam0/image_raw");
  CHECK(std::string(p.options.right_topic) == "/cam1/image_raw");
  CHECK(p.options.playback.stride == 2);
  p = Parse({"--rosbag", "/b.bag", "--left", "/cam0/image_raw"});
  CHECK(p.code == 2);
  CHECK(p.error == "--rosbag needs --left TOPIC and --right TOPIC (the two sensor_msgs/Image topics)");
  p = Parse({"--rosbag", "/b.bag", "--euroc", "/e", "--left", "/a", "--right", "/b"});
  CHECK(p.code == 2);
  CHECK(p.error == "exactly one of --euroc DIR, --kitti DIR and --rosbag FILE is needed");
  RequireRejected({"--right", "/cam1/image_raw"}, {"--left and --right name the topics of a --rosbag FILE"});
  RequireRejected({"--rosbag"}, {"--rosbag needs a value"});
}
