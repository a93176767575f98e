// Trajectory files (KITTI, TUM, EuRoC): reading, format detection, malformed lines named by
// line number and field, and the association of an estimate with its ground truth
// (mismatched lengths, stamps, frames). The real EuRoC ground truth in both of its forms.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "firmware_like/report/trajectory_file.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

struct Read {
  Status status;
  TrajectoryFileInfo info;
  std::vector<Mat34> poses;
  std::vector<std::int64_t> t_ns;
  std::vector<std::size_t> frame;
};

Read ReadText(const std::string& text, TrajectoryFormat format = TrajectoryFormat::kAuto,
              std::size_t capacity = 16) {
  Read r;
  r.poses.resize(capacity);
  r.t_ns.resize(capacity);
  r.frame.resize(capacity);
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  std::fputs(text.c_str(), f);
  std::rewind(f);
  r.status = ReadTrajectory(f, format, "estimate", TrajectoryBuffers{r.poses.data(), r.t_ns.data(), r.frame.data(), capacity},
                            &r.info);
  std::fclose(f);
  return r;
}

const char* kKittiLine = "1 0 0 1.5 0 1 0 -2 0 0 1 3\n";

// A malformed file: kParseError at `line`, keyed by the role, field `field` (or none).
void RequireParseError(const std::string& text, int line, int field = Status::kNone) {
  const Read r = ReadText(text);
  INFO(text << "-> " << r.status.ToText().c_str);
  CHECK(r.status.code() == StatusCode::kParseError);
  CHECK(r.status.line() == line);
  CHECK(r.status.index() == field);
  REQUIRE(r.status.key() != nullptr);
  CHECK(std::string(r.status.key()) == "estimate");
}

}  // namespace

TEST_CASE("trajectory files: the three formats, detected, with comments and CR LF") {
  SECTION("KITTI, 12 numbers: frame = pose line") {
    const Read r = ReadText(std::string("# a comment\n\n") + kKittiLine + "\r\n" + kKittiLine);
    REQUIRE_OK(r.status);
    CHECK(r.info.format == TrajectoryFormat::kKitti);
    CHECK(r.info.poses == 2);
    CHECK(!r.info.has_stamps);
    CHECK(!r.info.has_frame_index);
    CHECK(r.frame[1] == 1);
    CHECK(r.poses[0](0, 3) == 1.5);
    CHECK(r.poses[0](2, 3) == 3.0);
  }
  SECTION("KITTI, 13 numbers: the frame index first") {
    const Read r = ReadText(std::string("2 ") + kKittiLine + "7 " + kKittiLine);
    REQUIRE_OK(r.status);
    CHECK(r.info.has_frame_index);
    CHECK(r.frame[0] == 2);
    CHECK(r.frame[1] == 7);
  }
  SECTION("TUM: stamps exact to the nanosecond, quaternion x y z w") {
    const Read r = ReadText("# t tx ty tz qx qy qz qw\n1403715273.262142976 1 2 3 0 0 0.7071067811865476 0.7071067811865476\r\n"
                            "1403715273.3 1 2 3 0 0 0 1\n");
    REQUIRE_OK(r.status);
    CHECK(r.info.format == TrajectoryFormat::kTum);
    CHECK(r.info.has_stamps);
    CHECK(r.t_ns[0] == 1403715273262142976LL);
    CHECK(r.t_ns[1] == 1403715273300000000LL);
    CHECK(r.poses[0](0, 1) == Approx(-1.0));  // 90 deg about z
    CHECK(r.poses[0].col(3) == Vec3(1, 2, 3));
  }
  SECTION("EuRoC: CSV, t[ns], p, quaternion w x y z, with or without the 9 extra fields") {
    const Read r = ReadText("#timestamp,px,py,pz,qw,qx,qy,qz\n100,1,2,3,1,0,0,0\n200, 1, 2, 3, 0, 1, 0, 0,0,0,0,0,0,0,0,0,0\n");
    REQUIRE_OK(r.status);
    CHECK(r.info.format == TrajectoryFormat::kEuroc);
    CHECK(r.t_ns[1] == 200);
    CHECK(r.poses[1](1, 1) == Approx(-1.0));  // 180 deg about x
  }
  SECTION("a format given overrides the detection") {
    CHECK(ReadText(kKittiLine, TrajectoryFormat::kTum).status.code() == StatusCode::kParseError);
    TrajectoryFormat f = TrajectoryFormat::kAuto;
    CHECK(ParseTrajectoryFormat("euroc", &f));
    CHECK(f == TrajectoryFormat::kEuroc);
    CHECK(!ParseTrajectoryFormat("csv", &f));
  }
}

TEST_CASE("trajectory files: every malformed line is an error with its line number") {
  RequireParseError(std::string(kKittiLine) + "1 0 0 1.5 0 1 0 -2 0 0 1\n", 2);                 // 11 numbers
  RequireParseError(std::string("#\n") + kKittiLine + "1 0 0 x 0 1 0 -2 0 0 1 3\n", 3, 3);      // not a number
  RequireParseError(std::string(kKittiLine) + "1 0 0 nan 0 1 0 -2 0 0 1 3\n", 2, 3);            // not finite
  RequireParseError("2 0 0 1.5 0 1 0 -2 0 0 1 3\n", 1);                                         // det 2
  RequireParseError(std::string("5 ") + kKittiLine + "5 " + kKittiLine, 2, 0);                  // frame repeats
  RequireParseError(std::string("1.5 ") + kKittiLine, 1, 0);                                    // frame not whole
  RequireParseError(std::string("3 ") + kKittiLine + kKittiLine, 2);                            // index, then none
  RequireParseError("1 2 3\n", 1);                                                              // unknown format
  RequireParseError("1.0 1 2 3 0 0 0 1\n0.5 1 2 3 0 0 0 1\n", 2, 0);                            // TUM stamps go back
  RequireParseError("1.0 1 2 3 0 0 0 2\n", 1);                                                  // |q| = 2
  RequireParseError("abc 1 2 3 0 0 0 1\n", 1, 0);                                               // TUM stamp
  RequireParseError("1.0 1 2 3 0 0 0 1\n2.0 1 2 3 0,0 0 1\n", 2);                               // comma in TUM
  RequireParseError("100,1,2,3,1,0,0,0\n200,1,2,3,1,0,0\n", 2);                                 // 7 fields
  RequireParseError("100,1,2,3,1,0,0,0\n200,1,,3,1,0,0,0\n", 2);                                // empty field
  RequireParseError("100,1,2,3,1,0,0,0\n2.5e2,1,2,3,1,0,0,0\n", 2, 0);                          // ns not whole
  RequireParseError(std::string(kKittiLine) + std::string(2000, '1') + "\n", 2);                // too long

  const Read full = ReadText(std::string(kKittiLine) + kKittiLine + kKittiLine, TrajectoryFormat::kAuto, 2);
  CHECK(full.status.code() == StatusCode::kCapacityExceeded);
  CHECK(full.status.line() == 3);
  TrajectoryFileInfo info;
  const Status missing = ReadTrajectory("/nonexistent/traj.txt", TrajectoryFormat::kAuto, "ground_truth",
                                        TrajectoryBuffers{}, &info);
  CHECK(missing.code() == StatusCode::kNotFound);
  CHECK(std::string(missing.key()) == "ground_truth");
  std::size_t count = 0;
  CHECK(CountTrajectoryLines("/nonexistent/traj.txt", "estimate", &count).code() == StatusCode::kNotFound);
}

TEST_CASE("association: mismatched lengths, frames and stamps are counted, never cut silently") {
  SECTION("by frame: an estimate longer than the ground truth") {
    const std::vector<std::size_t> est_frame{0, 1, 2, 3, 4, 5};
    std::vector<std::size_t> out(est_frame.size());
    AssociationResult r;
    REQUIRE_OK(AssociateByFrame(est_frame.data(), est_frame.size(), 4, out.data(), &r));
    CHECK(r.matched == 4);
    CHECK(r.est_unmatched == 2);
    CHECK(r.gt_unmatched == 0);
    CHECK(out[4] == kUnmatched);
    std::vector<std::size_t> in_place = est_frame;  // one array for both, as AssociateTrajectories does
    REQUIRE_OK(AssociateByFrame(in_place.data(), in_place.size(), 4, in_place.data(), &r));
    CHECK(r.est_unmatched == 2);
    CHECK(in_place[5] == kUnmatched);
  }
  SECTION("by frame: a shorter estimate with an index column that skips frames") {
    const std::vector<std::size_t> est_frame{2, 3, 7};
    std::vector<std::size_t> out(3);
    AssociationResult r;
    REQUIRE_OK(AssociateByFrame(est_frame.data(), 3, 10, out.data(), &r));
    CHECK(r.matched == 3);
    CHECK(r.gt_unmatched == 7);
  }
  SECTION("by time: nearest stamp within max_dt, each ground-truth pose used once") {
    const std::vector<std::int64_t> gt{0, 100, 200, 300, 400};
    const std::vector<std::int64_t> est{-50, 98, 104, 260, 1000};
    std::vector<std::size_t> out(est.size());
    AssociationResult r;
    REQUIRE_OK(AssociateByTime(gt.data(), gt.size(), est.data(), est.size(), 45, out.data(), &r));
    CHECK(out[0] == kUnmatched);  // 50 before the first
    CHECK(out[1] == 1);
    CHECK(out[2] == kUnmatched);  // nearest is 100 again, taken
    CHECK(out[3] == 3);           // 40 from 300, 60 from 200
    CHECK(out[4] == kUnmatched);
    CHECK(r.matched == 2);
    CHECK(r.est_unmatched == 3);
    CHECK(r.gt_unmatched == 3);
    CHECK(r.max_dt_ns == 40);
    const std::vector<std::int64_t> early{-3, 97};  // before the first stamp: still the nearest
    REQUIRE_OK(AssociateByTime(gt.data(), gt.size(), early.data(), 2, 45, out.data(), &r));
    CHECK(out[0] == 0);
    CHECK(out[1] == 1);
    const std::vector<std::int64_t> back{0, 100, 50};
    CHECK(AssociateByTime(gt.data(), gt.size(), back.data(), 3, 45, out.data(), &r).index() == 2);
  }
}

TEST_CASE("association: trajectories in place, by frame (ground truth whole) and by time (compacted)") {
  std::vector<Mat34> gt(6), est(4);
  for (std::size_t i = 0; i < gt.size(); ++i) gt[i] = IdentityMat34(), gt[i](0, 3) = static_cast<double>(i);
  for (std::size_t i = 0; i < est.size(); ++i) est[i] = IdentityMat34(), est[i](0, 3) = 10.0 + static_cast<double>(i);
  std::vector<std::int64_t> gt_t{0, 10, 20, 30, 40, 50}, est_t{19, 31, 52, 90};
  std::vector<std::size_t> gt_f{0, 1, 2, 3, 4, 5}, est_f{1, 3, 4, 9};
  AssociationResult r;
  AssociatedPoses p;
  MatchMode used = MatchMode::kAuto;
  SECTION("by frame") {
    LoadedTrajectory g{gt.data(), nullptr, gt_f.data(), gt.size(), false};
    LoadedTrajectory e{est.data(), nullptr, est_f.data(), est.size(), false};
    REQUIRE_OK(AssociateTrajectories(&g, &e, MatchMode::kAuto, 0, &r, &p, &used));
    CHECK(used == MatchMode::kFrame);
    CHECK(r.est_unmatched == 1);  // frame 9 is beyond the ground truth
    CHECK(p.gt.size() == 6);
    CHECK(p.est.size() == 3);
    CHECK(p.Frame(2) == 4);
    CHECK(p.est.Position(2).x() == 12.0);
    REQUIRE_OK(ValidateAssociated(p));
  }
  SECTION("by time") {
    LoadedTrajectory g{gt.data(), gt_t.data(), gt_f.data(), gt.size(), true};
    LoadedTrajectory e{est.data(), est_t.data(), est_f.data(), est.size(), true};
    REQUIRE_OK(AssociateTrajectories(&g, &e, MatchMode::kAuto, 5, &r, &p, &used));
    CHECK(used == MatchMode::kTime);
    CHECK(r.matched == 3);  // 19 -> 20, 31 -> 30, 52 -> 50; 90 has none
    CHECK(p.gt.size() == 3);
    CHECK(p.gt.Position(2).x() == 5.0);
    CHECK(p.Frame(2) == 2);
    CHECK(p.t_ns[1] == 31);
    REQUIRE_OK(ValidateAssociated(p));
  }
  SECTION("nothing matches, or time without stamps") {
    LoadedTrajectory g{gt.data(), gt_t.data(), gt_f.data(), gt.size(), true};
    LoadedTrajectory e{est.data(), est_t.data(), est_f.data(), est.size(), true};
    CHECK(AssociateTrajectories(&g, &e, MatchMode::kTime, 0, &r, &p).code() == StatusCode::kFailedPrecondition);
    g.has_stamps = false;
    CHECK(AssociateTrajectories(&g, &e, MatchMode::kTime, 5, &r, &p).code() == StatusCode::kInvalidArgument);
  }
}

TEST_CASE("trajectory files: the EuRoC V1_01 ground truth as TUM text and as EuRoC CSV") {
  const std::string dir = test::DataDir() + "/euroc_v101_micro/groundtruth_openvins";
  SWBA_REQUIRE_DATA(dir + "/V1_01_easy.csv");
  std::size_t n_tum = 0, n_csv = 0;
  REQUIRE_OK(CountTrajectoryLines((dir + "/V1_01_easy.txt").c_str(), "ground_truth", &n_tum));
  REQUIRE_OK(CountTrajectoryLines((dir + "/V1_01_easy.csv").c_str(), "estimate", &n_csv));
  CHECK(n_tum == 2895);
  REQUIRE(n_csv == n_tum);
  std::vector<Mat34> a(n_tum), b(n_csv);
  std::vector<std::int64_t> ta(n_tum), tb(n_csv);
  std::vector<std::size_t> fa(n_tum), fb(n_csv);
  TrajectoryFileInfo ia, ib;
  REQUIRE_OK(ReadTrajectory((dir + "/V1_01_easy.txt").c_str(), TrajectoryFormat::kAuto, "ground_truth",
                            TrajectoryBuffers{a.data(), ta.data(), fa.data(), n_tum}, &ia));
  REQUIRE_OK(ReadTrajectory((dir + "/V1_01_easy.csv").c_str(), TrajectoryFormat::kAuto, "estimate",
                            TrajectoryBuffers{b.data(), tb.data(), fb.data(), n_csv}, &ib));
  CHECK(ia.format == TrajectoryFormat::kTum);
  CHECK(ib.format == TrajectoryFormat::kEuroc);
  LoadedTrajectory g{a.data(), ta.data(), fa.data(), n_tum, true};
  LoadedTrajectory e{b.data(), tb.data(), fb.data(), n_csv, true};
  AssociationResult r;
  AssociatedPoses p;
  REQUIRE_OK(AssociateTrajectories(&g, &e, MatchMode::kAuto, 1000000, &r, &p));
  CHECK(r.matched == n_tum);
  CHECK(r.max_dt_ns < 10000);  // the text rounds the same stamps to 10 us
  double worst = 0.0;
  for (std::size_t k = 0; k < p.est.size(); ++k) worst = std::max(worst, (p.est[k] - p.gt[p.Frame(k)]).norm());
  CHECK(worst < 1e-5);  // both printed to 6 or so digits
}
