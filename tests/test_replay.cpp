// Dataset replay on the real EuRoC and KITTI folders, and on damaged copies of them.
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "drivers/replay/dataset_replay.hpp"
#include "replay_csv.hpp"
#include "test_support.hpp"

using namespace swba::drivers;
using swba::StatusCode;
using swba::hal::StereoFrame;
namespace fs = std::filesystem;

namespace {

#if defined(SWBA_TEST_EMULATED)
constexpr int kLoops = 1;
#else
constexpr int kLoops = 21;  // 21 x 95 = 1995 pairs
#endif

std::string Euroc() { return swba::test::DataDir() + "/euroc_v101_micro"; }
std::string Kitti() { return swba::test::DataDir() + "/kitti_seq1"; }

using swba::test::CsvStamps;

void OpenAndStart(DatasetReplay& replay) {
  REQUIRE_OK(replay.Open());
  REQUIRE_OK(replay.Configure(replay.NativeConfig()));
  REQUIRE_OK(replay.Start());
}

}  // namespace

TEST_CASE("replay: EuRoC micro yields all 95 pairs with the csv stamps, 4 missing files reported") {
  SWBA_REQUIRE_DATA(Euroc());
  ReplayConfig c;
  c.kind = DatasetKind::kEuroc;
  const std::string root = Euroc();
  const std::string gt = root + "/groundtruth_openvins/V1_01_easy.txt";
  c.root = root.c_str();
  c.ground_truth_path = gt.c_str();
  DatasetReplay replay(c);
  OpenAndStart(replay);
  const auto& rs = replay.replay_stats();
  CHECK(rs.rows_left == 95);
  CHECK(rs.rows_right == 99);
  CHECK(rs.missing_left == 0);
  CHECK(rs.missing_right == 4);
  CHECK(rs.unpaired_left + rs.unpaired_right == 0);
  REQUIRE(replay.pair_count() == 95);
  REQUIRE(replay.warnings().size() == 4);
  for (std::size_t i = 0; i < 4; ++i) {
    const swba::Status& w = replay.warnings()[i];
    CHECK(w.code() == StatusCode::kDataLoss);
    CHECK(std::string(w.key()) == "mav0/cam1/data.csv");
    CHECK(w.line() == static_cast<int>(97 + i));  // the last four rows of the csv
  }
  const auto stamps = CsvStamps(root + "/mav0/cam0/data.csv");
  REQUIRE(stamps.size() == 95);
  const auto& cal = replay.calibration();
  CHECK(cal.width == 752);
  CHECK(cal.height == 480);
  CHECK(cal.fx == Approx(458.654));
  CHECK(cal.cy == Approx(248.375));
  CHECK(cal.distortion[0] == Approx(-0.28340811));
  CHECK(cal.rate_hz == Approx(20.0));
  // Stereo extrinsic inv(T_BS_cam1) * T_BS_cam0: about 0.110 m of baseline.
  Eigen::Matrix4d t0 = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(cal.t_bs_left);
  Eigen::Matrix4d t1 = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(cal.t_bs_right);
  CHECK((t1.inverse() * t0).topRightCorner<3, 1>().norm() == Approx(0.110).margin(0.002));

  for (std::size_t i = 0; i < 95; ++i) {
    StereoFrame f;
    REQUIRE_OK(replay.WaitPair(0, &f));
    CHECK(f.left_meta.timestamp_ns == stamps[i]);
    CHECK(f.right_meta.timestamp_ns == stamps[i]);
    CHECK(f.left_meta.sequence == i);
    CHECK(f.pair_index == i);
    CHECK(f.left.width == 752);
    CHECK(f.left_meta.flags == swba::hal::kImageOk);
    if (i == 0) {
      // Ground truth: the first pose of the OpenVINS file is at the first image's stamp.
      GroundTruthPose g;
      REQUIRE_OK(replay.GroundTruthAt(f.left_meta.timestamp_ns, 1000000, &g));
      CHECK(g.position_m[0] == Approx(0.878895));
      CHECK(g.position_m[1] == Approx(2.183400));
      CHECK(g.orientation_xyzw[3] == Approx(0.069433));
      long sum = 0;
      for (int y = 0; y < 480; ++y) for (int x = 0; x < 752; ++x) sum += f.left.At(x, y);
      CHECK(sum / (752 * 480) > 20);
    }
    REQUIRE_OK(replay.Release(f));
  }
  StereoFrame f;
  CHECK(replay.WaitPair(0, &f).code() == StatusCode::kOutOfRange);
  CHECK(replay.ground_truth_frame() == GroundTruthFrame::kBody);
  CHECK(replay.ground_truth_count() > 2000);
  std::printf("replay: PNG arena high water %zu bytes\n", replay.png_arena_high_water());
}

TEST_CASE("replay: KITTI sequence yields 51 rectified pairs with poses") {
  SWBA_REQUIRE_DATA(Kitti());
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  const std::string root = Kitti();
  c.root = root.c_str();
  DatasetReplay replay(c);
  OpenAndStart(replay);
  REQUIRE(replay.pair_count() == 51);
  const auto& cal = replay.calibration();
  CHECK(cal.rectified);
  CHECK(cal.width == 1226);
  CHECK(cal.height == 370);
  CHECK(cal.fx == Approx(707.0912));
  CHECK(cal.baseline_m == Approx(0.5372).margin(1e-4));
  REQUIRE(replay.ground_truth_count() == 51);
  CHECK(replay.ground_truth()[0].orientation_xyzw[3] == Approx(1.0));
  CHECK(replay.ground_truth()[1].position_m[2] == Approx(1.198998));
  int n = 0;
  StereoFrame f;
  while (replay.WaitPair(0, &f).ok()) {
    CHECK(f.left_meta.timestamp_ns == static_cast<std::int64_t>(n) * 100000000);
    CHECK(f.right_meta.timestamp_ns == f.left_meta.timestamp_ns);
    CHECK(f.left.width == 1226);
    GroundTruthPose g;
    REQUIRE_OK(replay.GroundTruthAt(f.left_meta.timestamp_ns, 0, &g));
    REQUIRE_OK(replay.Release(f));
    ++n;
  }
  CHECK(n == 51);
  CHECK(replay.warnings().empty());
}

TEST_CASE("replay: damaged KITTI copy: missing and corrupt images are reported, not fatal") {
  SWBA_REQUIRE_DATA(Kitti());
  const fs::path dir = fs::temp_directory_path() / ("swba_replay_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  fs::copy_file(Kitti() + "/calib.txt", dir / "calib.txt");
  for (int k = 0; k < 4; ++k) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.png", k);
    fs::copy_file(Kitti() + "/image_l/" + name, dir / "image_0" / name);
    if (k != 2) fs::copy_file(Kitti() + "/image_r/" + name, dir / "image_1" / name);
  }
  fs::resize_file(dir / "image_1" / "000001.png", 5000);  // truncated
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  const std::string root = dir.string();
  c.root = root.c_str();
  DatasetReplay replay(c);
  OpenAndStart(replay);
  CHECK(replay.pair_count() == 3);
  CHECK(replay.replay_stats().missing_right == 1);
  REQUIRE(replay.warnings().size() == 1);
  CHECK(replay.warnings()[0].index() == 2);
  StereoFrame f;
  REQUIRE_OK(replay.WaitPair(0, &f));
  REQUIRE_OK(replay.Release(f));
  const swba::Status bad = replay.WaitPair(0, &f);
  CHECK(bad.code() == StatusCode::kDataLoss);
  CHECK(bad.index() == 1);
  REQUIRE_OK(replay.WaitPair(0, &f));
  CHECK(f.left_meta.sequence == 3);
  REQUIRE_OK(replay.Release(f));
  CHECK(replay.WaitPair(0, &f).code() == StatusCode::kOutOfRange);
  CHECK(replay.Stats().data_errors == 2);  // one missing file, one decode error
  fs::remove_all(dir);
}

TEST_CASE("replay: bad folders and wrong configs return a status") {
  ReplayConfig c;
  c.root = "/nonexistent/swba";
  DatasetReplay missing(c);
  CHECK(missing.Open().code() == StatusCode::kNotFound);
  ReplayConfig none;
  DatasetReplay unset(none);
  CHECK(unset.Open().code() == StatusCode::kInvalidArgument);
  SWBA_REQUIRE_DATA(Kitti());
  ReplayConfig k;
  k.kind = DatasetKind::kEuroc;  // a KITTI folder is not an EuRoC one
  const std::string root = Kitti();
  k.root = root.c_str();
  DatasetReplay wrong(k);
  CHECK(wrong.Open().code() == StatusCode::kNotFound);
  k.kind = DatasetKind::kKitti;
  DatasetReplay replay(k);
  REQUIRE_OK(replay.Open());
  auto cc = replay.NativeConfig();
  cc.width = 752;
  CHECK(replay.Configure(cc).code() == StatusCode::kNotSupported);
}

TEST_CASE("replay: no allocation over thousands of decoded EuRoC pairs") {
  SWBA_REQUIRE_DATA(Euroc());
  ReplayConfig c;
  const std::string root = Euroc();
  c.root = root.c_str();
  c.loop = true;
  DatasetReplay replay(c);
  OpenAndStart(replay);
  const int n = 95 * kLoops;
  int pairs = 0;
  swba::alloc_guard::NoAllocScope scope;
  for (int i = 0; i < n; ++i) {
    StereoFrame f;
    if (!replay.WaitPair(0, &f).ok()) continue;
    (void)replay.Release(f);
    ++pairs;
  }
  REQUIRE_NO_ALLOCATIONS(scope);
  CHECK(pairs == n);
  std::printf("replay: %d EuRoC pairs decoded with 0 allocations\n", pairs);
}
