// Trajectory files: reading the three formats users have, and associating an estimate with
// its ground truth (docs/evaluation.md, "Trajectory files and association").
//
//   KITTI  12 numbers per line, the 3x4 [R | t] row major (frame = the pose line's index,
//          0-based), or 13 with the frame index first (as kitti-odom-eval reads them)
//   TUM    t tx ty tz qx qy qz qw (t in seconds; '#' comment lines)
//   EuRoC  CSV: t[ns], px, py, pz, qw, qx, qy, qz, and optionally 9 more fields (v, b_w, b_a)
//
// Lines may end in CR LF; blank lines and lines starting with '#' are skipped (they do not
// count as frames). Every other line must hold one pose: a malformed one is a kParseError
// whose key names the file's role ("estimate", "ground_truth"), whose index names the field
// (0-based) where one is to blame, and whose line() is the 1-based line number.
//
// Memory: nothing here allocates. The reader fills caller buffers (CountTrajectoryLines
// sizes them) and reads the file through a fixed line buffer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "common/status.hpp"
#include "firmware_like/report/pose_matrix.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::report {

enum class TrajectoryFormat : std::uint8_t { kAuto, kKitti, kTum, kEuroc };
// "auto", "kitti", "tum", "euroc".
const char* TrajectoryFormatName(TrajectoryFormat f) noexcept;
bool ParseTrajectoryFormat(const char* name, TrajectoryFormat* out) noexcept;

// Longest line accepted (characters before the line break).
constexpr std::size_t kMaxTrajectoryLineLength = 1023;

// Caller-owned arrays of `capacity` entries each; t_ns and frame may be null when not
// wanted. Pose i is poses[i]; t_ns[i] its stamp (TUM, EuRoC; 0 for KITTI); frame[i] its
// frame (KITTI: the index column or the pose line's index; TUM/EuRoC: i).
struct TrajectoryBuffers {
  Mat34* poses = nullptr;
  std::int64_t* t_ns = nullptr;
  std::size_t* frame = nullptr;
  std::size_t capacity = 0;
};

struct TrajectoryFileInfo {
  TrajectoryFormat format = TrajectoryFormat::kAuto;  // as read (detected for kAuto)
  std::size_t poses = 0;                              // pose lines read
  bool has_stamps = false;                            // TUM, EuRoC
  bool has_frame_index = false;                       // KITTI with 13 numbers per line
  int last_line = 0;                                  // 1-based number of the last line read
};

// Pose lines in the file (not blank, not a comment): the capacity ReadTrajectory needs.
Status CountTrajectoryLines(const char* path, const char* role, std::size_t* count) noexcept;

// Reads a whole file. kNotFound when it cannot be opened, kParseError for a malformed line,
// kCapacityExceeded beyond buf.capacity (with the line), kInvalidArgument for bad buffers.
// Checks: every number finite; KITTI: |det(R) - 1| <= 0.01, frame indices whole, >= 0 and
// increasing; TUM/EuRoC: |q| within 1e-3 of 1 (then normalised), stamps increasing.
Status ReadTrajectory(const char* path, TrajectoryFormat format, const char* role,
                      const TrajectoryBuffers& buf, TrajectoryFileInfo* info) noexcept;
// The same from an open stream (read to its end).
Status ReadTrajectory(std::FILE* f, TrajectoryFormat format, const char* role,
                      const TrajectoryBuffers& buf, TrajectoryFileInfo* info) noexcept;

// ---- Association ----

constexpr std::size_t kUnmatched = static_cast<std::size_t>(-1);

struct AssociationResult {
  std::size_t matched = 0;        // estimated poses with a ground-truth frame
  std::size_t est_unmatched = 0;  // estimated poses without one
  std::size_t gt_unmatched = 0;   // ground-truth frames no estimated pose took
  std::int64_t max_dt_ns = 0;     // largest |t_est - t_gt| among the matches (by time)
};

// By frame: estimated pose k gets ground-truth frame est_frame[k] when that is < n_gt
// (the frames of the estimate must increase strictly), else kUnmatched. The two arrays may
// be the same.
Status AssociateByFrame(const std::size_t* est_frame, std::size_t n_est, std::size_t n_gt,
                        std::size_t* gt_frame_of_est, AssociationResult* out) noexcept;
// By time: estimated pose k gets the ground-truth pose with the nearest stamp when it is
// within max_dt_ns and after the previous match (one estimated pose per ground-truth pose;
// of two estimated poses nearest to the same one, the first keeps it), else kUnmatched.
// Both stamp arrays must increase strictly.
Status AssociateByTime(const std::int64_t* gt_t_ns, std::size_t n_gt, const std::int64_t* est_t_ns,
                       std::size_t n_est, std::int64_t max_dt_ns, std::size_t* gt_frame_of_est,
                       AssociationResult* out) noexcept;

// How estimated poses find their ground truth: kAuto is by time when both files have
// stamps (TUM, EuRoC), else by frame (a KITTI file's frame index, or the pose's index).
enum class MatchMode : std::uint8_t { kAuto, kFrame, kTime };
const char* MatchModeName(MatchMode m) noexcept;  // "auto", "frame", "time"

// A trajectory as ReadTrajectory left it in its buffers.
struct LoadedTrajectory {
  Mat34* poses = nullptr;
  std::int64_t* t_ns = nullptr;
  std::size_t* frame = nullptr;
  std::size_t n = 0;
  bool has_stamps = false;
};

// Associates the estimate with the ground truth and returns them as AssociatedPoses, in
// place: the estimate keeps its matched poses (in order; frame[] becomes their ground-truth
// frame). By frame, the ground truth stays whole, so its frames without an estimate still
// count in path lengths and segment starts (as kitti-odom-eval evaluates a result file with
// missing frames). By time, the ground truth keeps only its matched poses and the frames
// are the associated pairs (a 200 Hz ground truth is not a frame sequence of a 20 Hz
// estimate). kFailedPrecondition when nothing matches, kInvalidArgument for kTime without
// stamps. *used (optional) receives the mode applied.
Status AssociateTrajectories(LoadedTrajectory* gt, LoadedTrajectory* est, MatchMode mode,
                             std::int64_t max_dt_ns, AssociationResult* result,
                             AssociatedPoses* out, MatchMode* used = nullptr) noexcept;

}  // namespace swba::report
