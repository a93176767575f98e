// The report on real ground truth: KITTI sequence poses (51 frames) and the EuRoC V1_01
// TUM ground truth, with estimates made from them with known errors.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "firmware_like/report/report_plots.hpp"
#include "firmware_like/report/run_report.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

std::vector<SE3> ReadKittiPoses(const std::string& path) {
  std::vector<SE3> poses;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    Mat4 m = Mat4::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) ss >> m(r, c);
    }
    if (ss) poses.push_back(SE3::FromMatrix(m));
  }
  return poses;
}

struct TumRow {
  std::int64_t t_ns;
  SE3 T;
  std::string text;
};

std::vector<TumRow> ReadTum(const std::string& path) {
  std::vector<TumRow> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string ts;
    double tx, ty, tz, qx, qy, qz, qw;
    ss >> ts >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
    if (!ss) continue;
    // Seconds with a decimal fraction to integer nanoseconds, digit by digit.
    const std::size_t dot = ts.find('.');
    std::int64_t sec = std::stoll(ts.substr(0, dot));
    std::string frac = dot == std::string::npos ? "" : ts.substr(dot + 1);
    frac.resize(9, '0');
    rows.push_back({sec * 1000000000LL + std::stoll(frac),
                    SE3(SO3::FromQuaternion(Quat(qw, qx, qy, qz)), Vec3(tx, ty, tz)), line});
  }
  return rows;
}

}  // namespace

TEST_CASE("real data: KITTI sequence, scale drift and a rigid offset") {
  const std::string path = test::DataDir() + "/kitti_seq1/poses.txt";
  SWBA_REQUIRE_DATA(path);
  const std::vector<SE3> gt = ReadKittiPoses(path);
  REQUIRE(gt.size() == 51);  // the last line has no newline
  // An estimate with 2 % scale error and expressed in another world frame.
  const double k = 0.02;
  const SE3 offset = SE3::Exp((Vec6() << 2.0, 0.5, -1.0, 0.0, 0.3, 0.0).finished());
  std::vector<SE3> est;
  for (const SE3& p : gt) est.push_back(offset * SE3(p.rotation(), (1.0 + k) * p.translation()));
  std::vector<std::int64_t> t_ns;
  for (std::size_t i = 0; i < gt.size(); ++i) t_ns.push_back(static_cast<std::int64_t>(i) * 100000000LL);  // 10 Hz
  std::vector<double> scratch(MetricsScratchSize(gt.size()));
  TrajectorySpan s{t_ns.data(), est.data(), gt.data(), gt.size()};
  MetricsConfig cfg;
  TrajectoryMetrics m;
  REQUIRE_OK(ComputeTrajectoryMetrics(s, cfg, scratch.data(), scratch.size(), &m));
  std::printf("KITTI seq1 (%zu frames, path %.2f m): ATE %.4f m (unaligned %.3f m), RPE 1 s %.3f %% "
              "(%zu pairs), drift %.3f %% over %zu segments of %.1f..%.1f m\n",
              m.poses, m.path_length_m, m.ate.rmse_m, m.ate.unaligned_rmse_m, m.rpe.trans_pct, m.rpe.pairs,
              m.drift.trans_pct, m.drift.segments, m.drift.length_m[0], m.drift.length_m[m.drift.n_lengths - 1]);
  CHECK(m.path_length_m > 40.0);
  CHECK(m.alignment.rank >= 2);
  CHECK(m.ate.unaligned_rmse_m > 1.0);
  // Scale error is not removed by an SE(3) alignment: ATE stays of the order of k * extent.
  CHECK(m.ate.rmse_m > 0.1);
  CHECK(m.ate.rmse_m < k * m.path_length_m);
  CHECK(m.drift.segments > 50);
  // KITTI frames are ~1.2 m apart: a segment ends up to one frame beyond its length,
  // and the path is not perfectly straight, so the drift reads a little above k.
  CHECK(m.drift.trans_pct == Approx(100.0 * k).epsilon(0.1));
  CHECK(m.rpe.trans_pct == Approx(100.0 * k).epsilon(0.1));

  // The report page (x-z top view for the KITTI camera world) is well-formed enough to
  // be written; set SWBA_REPORT_SAMPLE_DIR to keep it.
  const char* dir = std::getenv("SWBA_REPORT_SAMPLE_DIR");
  if (dir != nullptr) {
    ReportPageInput page;
    page.trajectory.gt = gt.data();
    page.trajectory.est = est.data();
    page.trajectory.n = gt.size();
    page.trajectory.T_gt_est = m.alignment.T_gt_est;
    page.trajectory_options.plane = PlotPlane::kXZ;
    RunReport r;
    r.frames = gt.size();
    r.mode = "synthetic scale error";
    SetTrajectoryFields(m, &r);
    page.report = &r;
    REQUIRE_OK(WriteReportPage((std::string(dir) + "/kitti_report.svg").c_str(), page));
  }
}

TEST_CASE("real data: EuRoC TUM ground truth round-trips through FormatTumLine") {
  const std::string path = test::DataDir() + "/euroc_v101_micro/groundtruth_openvins/V1_01_easy.txt";
  SWBA_REQUIRE_DATA(path);
  const std::vector<TumRow> rows = ReadTum(path);
  REQUIRE(rows.size() > 2000);
  char line[kMaxTumLineLength];
  std::vector<std::int64_t> t_ns;
  std::vector<SE3> poses;
  for (const TumRow& r : rows) {
    REQUIRE_OK(FormatTumLine(r.t_ns, r.T, line, sizeof(line)));
    const std::vector<TumRow> back = [&] {
      std::istringstream ss(line);
      std::string ts;
      double v[7];
      ss >> ts >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> v[6];
      REQUIRE(ss);
      const std::size_t dot = ts.find('.');
      REQUIRE(ts.size() - dot - 1 == 9);  // nine decimals
      return std::vector<TumRow>{{std::stoll(ts.substr(0, dot)) * 1000000000LL + std::stoll(ts.substr(dot + 1)),
                                  SE3(SO3::FromQuaternion(Quat(v[6], v[3], v[4], v[5])), Vec3(v[0], v[1], v[2])),
                                  ""}};
    }();
    CHECK(back[0].t_ns == r.t_ns);
    CHECK((back[0].T.translation() - r.T.translation()).norm() < 1e-8);
    CHECK((back[0].T.rotation().Inverse() * r.T.rotation()).Log().norm() < 1e-8);
    t_ns.push_back(r.t_ns);
    poses.push_back(r.T);
  }
  // Metrics of the ground truth against itself with a 1 s time RPE on real timestamps.
  std::vector<double> scratch(poses.size());
  TrajectorySpan s{t_ns.data(), poses.data(), poses.data(), poses.size()};
  TrajectoryMetrics m;
  REQUIRE_OK(ComputeTrajectoryMetrics(s, MetricsConfig{}, scratch.data(), scratch.size(), &m));
  std::printf("EuRoC V1_01 ground truth: %zu poses, path %.2f m, %zu RPE pairs of 1 s\n", m.poses,
              m.path_length_m, m.rpe.pairs);
  CHECK(m.rpe.pairs > 2000);
  CHECK(m.ate.rmse_m < 1e-9);
}
