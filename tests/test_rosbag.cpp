// swba_replay --rosbag's reader (tools/replay/rosbag_spool.hpp) on bags this test writes
// with librosbag_storage itself: mono8 and mono16 (both byte orders), a left frame without
// its right, a chunk whose bytes are overwritten in the file (bz2, and uncompressed); then refusals (encoding,
// message type, topic, size); then real EuRoC frames through a bag against the same frames
// from the EuRoC folder: the trajectories must be byte-identical.
#include <fcntl.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "drivers/replay/dataset_replay.hpp"
#include "firmware_like/app/app.hpp"
#include "rosbag_spool.hpp"
#include "test_support.hpp"

using namespace swba;
using swba::drivers::DatasetKind;
using swba::drivers::DatasetReplay;
using swba::drivers::ReplayConfig;
using swba::hal::StereoFrame;

namespace {

constexpr int kW = 24, kH = 16;
constexpr std::int64_t kT0 = 1403715273000000000LL, kDt = 50000000LL;  // [ns]
const char* const kTopic[2] = {"/cam0/image_raw", "/cam1/image_raw"};

// The 16-bit scene of frame k; an 8-bit image carries its top byte, which is also what the
// conversion of a 16-bit image keeps.
std::uint16_t Pixel16(int side, int k, int x, int y) {
  return static_cast<std::uint16_t>((side * 7919 + k * 977 + x * 131 + y * 257) * 37 + x * y);
}
std::uint8_t Grey(int side, int k, int x, int y) { return static_cast<std::uint8_t>(Pixel16(side, k, x, y) >> 8); }

ros::Time RosTime(std::int64_t ns) {
  ros::Time t;
  t.sec = static_cast<std::uint32_t>(ns / 1000000000LL);
  t.nsec = static_cast<std::uint32_t>(ns % 1000000000LL);
  return t;
}

// Rows padded by 3 bytes (step > width * bytes per pixel), as some drivers deliver them.
sensor_msgs::Image Synthetic(int side, int k, const std::string& encoding, bool big_endian) {
  sensor_msgs::Image m;
  m.header.seq = static_cast<std::uint32_t>(k);
  m.header.stamp = RosTime(kT0 + k * kDt);
  m.header.frame_id = side == 0 ? "cam0" : "cam1";
  m.width = kW;
  m.height = kH;
  m.encoding = encoding;
  m.is_bigendian = big_endian ? 1 : 0;
  const int bpp = encoding == "mono16" ? 2 : 1;
  m.step = static_cast<std::uint32_t>(kW * bpp + 3);
  m.data.assign(static_cast<std::size_t>(m.step) * kH, 0xee);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      std::uint8_t* p = &m.data[static_cast<std::size_t>(y) * m.step + static_cast<std::size_t>(x * bpp)];
      const std::uint16_t v = Pixel16(side, k, x, y);
      if (bpp == 1) {
        p[0] = static_cast<std::uint8_t>(v >> 8);
      } else {
        p[big_endian ? 0 : 1] = static_cast<std::uint8_t>(v >> 8);
        p[big_endian ? 1 : 0] = static_cast<std::uint8_t>(v & 0xff);
      }
    }
  }
  return m;
}

// Frames 0..7 on the left, the same without frame 5 on the right; chunks of one message
// each (bz2 unless told); receive times 2 ms after the stamps.
void WriteSyntheticBag(const std::string& path, const std::string& encoding, bool big_endian,
                       rosbag::compression::CompressionType compression = rosbag::compression::BZ2) {
  rosbag::Bag bag;
  bag.open(path, rosbag::bagmode::Write);
  bag.setCompression(compression);
  bag.setChunkThreshold(1);
  for (int k = 0; k < 8; ++k) {
    for (int side = 0; side < 2; ++side) {
      if (side == 1 && k == 5) continue;
      bag.write(kTopic[side], RosTime(kT0 + k * kDt + 2000000), Synthetic(side, k, encoding, big_endian));
    }
  }
  bag.close();
}

struct Chunk {
  std::size_t data_offset, data_bytes;
};

// The chunk records (op 0x05) of a ROS bag 2.0 file, in file order: after the 13-byte
// version line, records of [u32 header length, fields "name=value" each after a u32
// length, u32 data length, data].
std::vector<Chunk> Chunks(const std::vector<char>& f) {
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    std::memcpy(&v, f.data() + at, 4);
    return static_cast<std::size_t>(v);
  };
  std::vector<Chunk> out;
  std::size_t at = 13;
  while (at + 8 <= f.size()) {
    const std::size_t header_bytes = u32(at);
    bool chunk = false;
    for (std::size_t p = at + 4; p + 4 <= at + 4 + header_bytes;) {
      const std::size_t n = u32(p);
      const std::string field(f.data() + p + 4, n);
      if (field.size() == 4 && field.compare(0, 3, "op=") == 0 && field[3] == 0x05) chunk = true;
      p += 4 + n;
    }
    const std::size_t data_at = at + 4 + header_bytes + 4;
    const std::size_t data_bytes = u32(at + 4 + header_bytes);
    if (chunk) out.push_back(Chunk{data_at, data_bytes});
    at = data_at + data_bytes;
  }
  return out;
}

// Inverts 8 bytes of the n-th chunk's data: in its middle (compressed: the decompressor
// sees it), or at its start (uncompressed: the length of the first record's header).
void CorruptChunk(const std::string& path, std::size_t n, bool at_start = false) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> f((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::vector<Chunk> chunks = Chunks(f);
  REQUIRE(chunks.size() == 15);  // 8 left + 7 right messages, one per chunk
  const Chunk& c = chunks[n];
  REQUIRE(c.data_bytes > 32);
  for (std::size_t i = 0; i < 8; ++i) {
    char& b = f[c.data_offset + (at_start ? 0 : c.data_bytes / 2) + i];
    b = static_cast<char>(~b);
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(f.data(), static_cast<std::streamsize>(f.size()));
}

struct Spool {
  std::string path;
  int fd = -1;
  explicit Spool(const std::string& p) : path(p) {
    fd = ::open(p.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0644);
    REQUIRE(fd >= 0);
  }
  ~Spool() { ::close(fd); }
};

bool ReadBag(const std::string& bag, const Spool& spool, tools::RosbagSpoolReport* report, std::string* error) {
  tools::RosbagSpoolOptions o;
  o.path = bag;
  o.topics[0] = kTopic[0];
  o.topics[1] = "cam1/image_raw";  // without its leading '/'
  return tools::WriteRosbagSpool(o, spool.fd, report, error);
}

}  // namespace

TEST_CASE("rosbag: mono8 and mono16 bags: the good pairs play, the dropped frame and the corrupt chunk are reported") {
  struct Case {
    const char* encoding;
    bool big_endian;
    bool compressed;
  };
  for (const Case& c : {Case{"mono8", false, true}, Case{"mono16", false, true}, Case{"mono16", true, true},
                        Case{"mono8", false, false}}) {
    INFO(c.encoding << (c.big_endian ? " big-endian" : "") << (c.compressed ? " bz2" : " uncompressed"));
    const std::string bag = std::string("test_rosbag_") + c.encoding + (c.big_endian ? "_be" : "") +
                            (c.compressed ? "" : "_plain") + ".bag";
    WriteSyntheticBag(bag, c.encoding, c.big_endian,
                      c.compressed ? rosbag::compression::BZ2 : rosbag::compression::Uncompressed);
    // Chunks in writing order: left 0, right 0, left 1, right 1, left 2, right 2: right 2.
    CorruptChunk(bag, 5, !c.compressed);
    Spool spool(bag + ".spool");
    tools::RosbagSpoolReport r;
    std::string error;
    REQUIRE(ReadBag(bag, spool, &r, &error));
    std::printf("rosbag %s%s%s: %s\n", c.encoding, c.big_endian ? " be" : "", c.compressed ? "" : " uncompressed",
                tools::RosbagSummary(r, 1000000).c_str());
    for (const std::string& p : r.problems) std::printf("  %s\n", p.c_str());
    CHECK(r.pairs == 6);
    CHECK(r.side[0].messages == 8);
    CHECK(r.side[0].read == 8);
    CHECK(r.side[0].unreadable == 0);
    CHECK(r.side[0].unpaired == 2);  // frame 5 (dropped on the right) and frame 2 (its right unreadable)
    CHECK(r.side[1].messages == 7);
    CHECK(r.side[1].read == 6);
    CHECK(r.side[1].unreadable == 1);
    CHECK(r.side[1].unpaired == 0);
    CHECK(r.side[0].encoding == c.encoding);
    REQUIRE(r.problems.size() == 1);
    CHECK(r.problems[0].find("right /cam1/image_raw, message 2 (bag time 1403715273.102000000 s): unreadable") == 0);

    ReplayConfig rc;
    rc.kind = DatasetKind::kSpool;
    rc.root = spool.path.c_str();
    DatasetReplay replay(rc);
    REQUIRE_OK(replay.Open());
    REQUIRE_OK(replay.Configure(replay.NativeConfig()));
    REQUIRE_OK(replay.Start());
    CHECK(replay.replay_stats().missing_right == 1);
    CHECK(replay.replay_stats().unpaired_left == 2);
    REQUIRE(replay.pair_count() == 6);
    for (int k : {0, 1, 3, 4, 6, 7}) {
      StereoFrame f;
      REQUIRE_OK(replay.WaitPair(0, &f));
      CHECK(f.left_meta.timestamp_ns == kT0 + k * kDt);
      CHECK(f.right_meta.timestamp_ns == kT0 + k * kDt);
      int wrong = 0;
      for (int y = 0; y < kH; ++y) {
        for (int x = 0; x < kW; ++x) {
          wrong += f.left.At(x, y) != Grey(0, k, x, y) ? 1 : 0;
          wrong += f.right.At(x, y) != Grey(1, k, x, y) ? 1 : 0;
        }
      }
      CHECK(wrong == 0);
      REQUIRE_OK(replay.Release(f));
    }
  }
}

TEST_CASE("rosbag: other encodings, message types, topics and sizes are refused with a clear error") {
  auto refused = [](const std::string& bag) {
    Spool spool(bag + ".spool");
    tools::RosbagSpoolReport r;
    std::string error;
    CHECK_FALSE(ReadBag(bag, spool, &r, &error));
    return error;
  };
  auto write_bag = [](const std::string& path, auto&& fill) {
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Write);
    fill(bag);
    bag.close();
  };
  write_bag("test_rosbag_rgb8.bag", [](rosbag::Bag& b) {
    sensor_msgs::Image m = Synthetic(0, 0, "mono8", false);
    m.encoding = "rgb8";
    b.write(kTopic[0], RosTime(kT0), m);
    b.write(kTopic[1], RosTime(kT0), m);
  });
  CHECK(refused("test_rosbag_rgb8.bag").find("encoding 'rgb8' is not supported (accepted: mono8, mono16)") !=
        std::string::npos);
  write_bag("test_rosbag_string.bag", [](rosbag::Bag& b) {
    b.write(kTopic[0], RosTime(kT0), Synthetic(0, 0, "mono8", false));
    std_msgs::String s;
    s.data = "not an image";
    b.write(kTopic[1], RosTime(kT0), s);
  });
  const std::string type = refused("test_rosbag_string.bag");
  CHECK(type.find("right topic /cam1/image_raw has type std_msgs/String") == 0);
  CHECK(type.find("expected sensor_msgs/Image (md5sum 060021388200f6f0f447d0fcd9c64743)") != std::string::npos);
  write_bag("test_rosbag_one_topic.bag",
            [](rosbag::Bag& b) { b.write("/other", RosTime(kT0), Synthetic(0, 0, "mono8", false)); });
  CHECK(refused("test_rosbag_one_topic.bag") == "left topic /cam0/image_raw is not in the bag (its topics: /other)");
  write_bag("test_rosbag_sizes.bag", [](rosbag::Bag& b) {
    b.write(kTopic[0], RosTime(kT0), Synthetic(0, 0, "mono8", false));
    sensor_msgs::Image m = Synthetic(1, 0, "mono8", false);
    m.height = kH / 2;
    b.write(kTopic[1], RosTime(kT0 + 1000000), m);  // read after the left one
  });
  const std::string sizes = refused("test_rosbag_sizes.bag");
  INFO(sizes);
  CHECK(sizes.find("right topic /cam1/image_raw, message 0 (bag time 1403715273.001000000 s): 24x8 differs from "
                   "the first image's 24x16") == 0);
  CHECK(refused("test_rosbag_absent.bag").find("cannot open the bag: ") == 0);
  // Cut off in the middle: the index at the end is missing.
  WriteSyntheticBag("test_rosbag_cut.bag", "mono8", false);
  REQUIRE(::truncate("test_rosbag_cut.bag", 3000) == 0);
  const std::string cut = refused("test_rosbag_cut.bag");
  CHECK(cut.find("cannot open the bag: ") == 0);
  CHECK(cut.find("needs 'rosbag reindex' first") != std::string::npos);
}

namespace {

struct Ran {
  int code = -1;
  std::string out;  // stdout and stderr
};

// swba_replay with these arguments.
Ran Replay(const std::string& args) {
  Ran r;
  const std::string cmd = std::string(SWBA_REPLAY_EXE) + " " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof(buf), p)) > 0;) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string RunApp(const app::AppConfig& c, std::uint64_t* frames) {
  auto application = std::make_unique<app::App>();
  app::ConfigError err;
  const Status s = application->Init(c, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  REQUIRE_OK(application->Arm());
  application->Run();
  REQUIRE_OK(application->Shutdown());
  CHECK(application->allocations_after_init() == 0);
  *frames = application->health().frames;
  return test::ReadFile(std::string(c.output.directory) + "/trajectory.tum");
}

}  // namespace

TEST_CASE("rosbag: EuRoC frames through a bag give the folder replay's trajectory, byte for byte") {
  const std::string root = test::DataDir() + "/euroc_v101_micro";
  const std::string truth = root + "/groundtruth_openvins/V1_01_easy.txt";
  SWBA_REQUIRE_DATA(root + "/mav0/cam0/data.csv");
  SWBA_REQUIRE_DATA(truth);
  // Both runs stop after kFrames and then drain what the camera still delivers, so the bag
  // holds more pairs than that: the two process the same frames.
  constexpr std::uint64_t kFrames = 20, kBagPairs = 40;
  // The bag: the folder's first pairs with their recorded stamps, mono8, lz4 chunks.
  {
    ReplayConfig rc;
    rc.root = root.c_str();
    DatasetReplay folder(rc);
    REQUIRE_OK(folder.Open());
    REQUIRE_OK(folder.Configure(folder.NativeConfig()));
    REQUIRE_OK(folder.Start());
    rosbag::Bag bag;
    bag.open("test_rosbag_euroc.bag", rosbag::bagmode::Write);
    bag.setCompression(rosbag::compression::LZ4);
    for (std::uint64_t i = 0; i < kBagPairs; ++i) {
      StereoFrame f;
      REQUIRE_OK(folder.WaitPair(0, &f));
      for (int side = 0; side < 2; ++side) {
        const ImageView& v = side == 0 ? f.left : f.right;
        const std::int64_t ns = side == 0 ? f.left_meta.timestamp_ns : f.right_meta.timestamp_ns;
        sensor_msgs::Image m;
        m.header.seq = static_cast<std::uint32_t>(i);
        m.header.stamp = RosTime(ns);
        m.width = static_cast<std::uint32_t>(v.width);
        m.height = static_cast<std::uint32_t>(v.height);
        m.encoding = "mono8";
        m.step = m.width;
        m.data.resize(static_cast<std::size_t>(m.step) * m.height);
        for (int y = 0; y < v.height; ++y) {
          std::memcpy(&m.data[static_cast<std::size_t>(y) * m.step], v.Row(y), m.width);
        }
        bag.write(kTopic[side], RosTime(ns), m);
      }
      REQUIRE_OK(folder.Release(f));
    }
    bag.close();
  }
  Spool spool("test_rosbag_euroc.spool");
  tools::RosbagSpoolReport r;
  std::string error;
  REQUIRE(ReadBag("test_rosbag_euroc.bag", spool, &r, &error));
  CHECK(r.pairs == kBagPairs);

  auto config = [&](const char* out) {
    app::AppConfig c;
    c.board = app::BoardKind::kReplay;
    c.loop.max_frames = kFrames;
    c.loop.deterministic = true;
    c.loop.health_period_s = 0.0;
    c.loop.progress_period_s = 0.0;
    c.output.quiet = true;
    c.output.record_capacity = 4000;
    std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
    return c;
  };
  app::AppConfig folder = config("test_rosbag_out/folder");
  std::snprintf(folder.replay.root, sizeof(folder.replay.root), "%s", root.c_str());
  app::AppConfig bag = config("test_rosbag_out/bag");
  bag.replay.spool = true;
  std::snprintf(bag.replay.root, sizeof(bag.replay.root), "%s", spool.path.c_str());
  std::snprintf(bag.replay.source, sizeof(bag.replay.source), "test_rosbag_euroc.bag");
  std::snprintf(bag.replay.ground_truth, sizeof(bag.replay.ground_truth), "%s", truth.c_str());
  bag.calibration.source = app::CalibrationSource::kEuroc;
  std::snprintf(bag.calibration.file, sizeof(bag.calibration.file), "%s/mav0/cam0/sensor.yaml", root.c_str());
  std::snprintf(bag.calibration.file_right, sizeof(bag.calibration.file_right), "%s/mav0/cam1/sensor.yaml",
                root.c_str());
  std::uint64_t folder_frames = 0, bag_frames = 0;
  const std::string a = RunApp(folder, &folder_frames);
  const std::string b = RunApp(bag, &bag_frames);
  CHECK(folder_frames >= kFrames);
  CHECK(bag_frames == folder_frames);
  CHECK(a.size() > 1000);
  CHECK(a == b);
  std::printf("rosbag: %llu EuRoC pairs through a bag: trajectory of %zu bytes, identical to the folder's\n",
              static_cast<unsigned long long>(bag_frames), b.size());

  // The same through the command line, 4 frames each way (and the drain).
  {
    std::ofstream cfg("test_rosbag_euroc.yaml");
    cfg << "%YAML:1.0\nboard: replay\ncalibration:\n  source: euroc\n  file: " << root
        << "/mav0/cam0/sensor.yaml\n  file_right: " << root
        << "/mav0/cam1/sensor.yaml\nreplay:\n  ground_truth: " << truth << "\n";
  }
  const Ran from_bag = Replay(
      "--rosbag test_rosbag_euroc.bag --left /cam0/image_raw --right cam1/image_raw "
      "--config test_rosbag_euroc.yaml --deterministic --quiet --frames 4 "
      "--out test_rosbag_out/cli_bag");
  INFO(from_bag.out);
  REQUIRE(from_bag.code == 0);
  CHECK(from_bag.out.find("swba_replay: rosbag test_rosbag_euroc.bag: 40 pairs of 752x480 (tolerance 1 ms); "
                          "left /cam0/image_raw (mono8): 40 messages, 0 unreadable, 0 unpaired") != std::string::npos);
  CHECK(from_bag.out.find("\"allocs_after_init\": 0,") != std::string::npos);
  const Ran from_folder =
      Replay("--euroc " + root + " --deterministic --quiet --frames 4 --out test_rosbag_out/cli_folder");
  REQUIRE(from_folder.code == 0);
  const auto frames_of = [](const std::string& out) {
    const std::size_t at = out.rfind("{\"frames\": ");
    return at == std::string::npos ? -1L : std::strtol(out.c_str() + at + 11, nullptr, 10);
  };
  CHECK(frames_of(from_bag.out) >= 4);
  CHECK(frames_of(from_bag.out) == frames_of(from_folder.out));
  const std::string cli_bag = test::ReadFile("test_rosbag_out/cli_bag/trajectory.tum");
  CHECK(cli_bag.size() > 200);
  CHECK(cli_bag == test::ReadFile("test_rosbag_out/cli_folder/trajectory.tum"));
  const Ran wrong_topic = Replay(
      "--rosbag test_rosbag_euroc.bag --left /cam0/image_raw --right /cam2 "
      "--config test_rosbag_euroc.yaml --quiet --out test_rosbag_out/cli_bad");
  CHECK(wrong_topic.code == 1);
  CHECK(wrong_topic.out.find("swba_replay: rosbag test_rosbag_euroc.bag: right topic /cam2 is not in the bag "
                             "(its topics: /cam0/image_raw, /cam1/image_raw)") != std::string::npos);
}

TEST_CASE("rosbag: a bag without a calibration source is refused by the replay board") {
  Spool spool("test_rosbag_nocal.spool");
  WriteSyntheticBag("test_rosbag_nocal.bag", "mono8", false);
  tools::RosbagSpoolReport r;
  std::string error;
  REQUIRE(ReadBag("test_rosbag_nocal.bag", spool, &r, &error));
  app::AppConfig c;
  c.board = app::BoardKind::kReplay;
  c.replay.spool = true;
  std::snprintf(c.replay.root, sizeof(c.replay.root), "%s", spool.path.c_str());
  std::snprintf(c.output.directory, sizeof(c.output.directory), "test_rosbag_out/nocal");
  auto application = std::make_unique<app::App>();
  app::ConfigError err;
  const Status s = application->Init(c, &err);
  CHECK(s.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(s.key() != nullptr ? s.key() : "") == "calibration.source");
}
