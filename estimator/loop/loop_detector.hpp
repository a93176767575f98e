// LoopDetector: a keyframe database of bounded memory that recognises a place seen before
// and measures the relative pose to it (docs/loop_closure.md).
//
//   keyframe (BRIEF descriptors + 3D points of its stereo landmarks, pose)
//     -> appearance: the set of its words in a fixed, training-free vocabulary (each of
//        kLoopHashTables tables hashes kLoopHashBits fixed bits of a descriptor)
//     -> retrieval: a linear scan of the database's word sets (cosine of the sets), the
//        newest keyframes and the recent past excluded; the best max_candidates kept.
//        Worst case = capacity x kLoopWordBlocks popcounts, whatever the map holds.
//     -> verification: BRIEF matching (mutual, ratio), RansacRigid (3-point rigid fits
//        scored by stereo reprojection, Gauss-Newton refit on the inliers), then strict
//        acceptance: inlier count and ratio, spread over a 4x4 image grid, RMS after the
//        refit, the reverse mapping (query into match) agreeing, and the odometry gate
//        (the loop may not move the query further than the drift the path allows).
//     -> LoopConstraint { query_id, match_id, T_match_query, inliers, ... }
//
// Every buffer is allocated in Init; Insert and Detect never touch the heap. When the
// database is full the eviction policy (thinning by insertion number) frees one slot per
// insert and counts it. Not on the real-time path: a library for a global correction.
#pragma once

#include <cstdint>
#include <vector>

#include "common/status.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/frontend/ransac.hpp"
#include "estimator/loop/loop_types.hpp"

namespace swba::loop {

class LoopDetector {
 public:
  // Validates the config and the camera, allocates the database (config.capacity slots).
  // The only call that allocates.
  Status Init(const LoopConfig& config, const StereoPinhole& camera) noexcept;

  // Copies `kf` into the database, evicting by the policy when full. Refuses (with a
  // Status, database unchanged) a call before Init and a malformed keyframe: a non-finite
  // pose, num_points outside [0, kMaxLoopPoints], a point not finite or not in front, an id
  // not above the last inserted one.
  Status Insert(const LoopKeyframe& kf) noexcept;

  // Looks for a loop of `query` among the stored keyframes (query not yet inserted).
  // *found tells whether *out holds a verified loop; when several candidates pass, the one
  // with the most inliers. Refuses the same inputs as Insert.
  Status Detect(const LoopKeyframe& query, LoopConstraint* out, bool* found) noexcept;

  int size() const noexcept { return stored_; }
  int capacity() const noexcept { return initialised_ ? config_.capacity : 0; }
  const LoopCounters& counters() const noexcept { return counters_; }
  const LoopConfig& config() const noexcept { return config_; }
  // The stored keyframe with this id, or null.
  const LoopKeyframe* Find(std::uint64_t id) const noexcept;
  // Bytes allocated by Init.
  std::size_t MemoryBytes() const noexcept;

 private:
  struct Slot {
    LoopKeyframe kf;
    std::uint64_t words[kLoopWordBlocks];
    int word_count = 0;
    std::uint64_t sequence = 0;  // insertion number, from 1; 0: free
    double path_m = 0.0;         // odometry path length from the first keyframe [m]
  };
  struct Candidate {
    int slot = -1;
    double score = 0.0;
  };
  struct Verdict {
    bool accepted = false;
    LoopConstraint loop;
  };

  Status CheckKeyframe(const LoopKeyframe& kf) const noexcept;
  // keyframe_database.cpp: the vocabulary, the word sets, eviction and retrieval.
  void BuildPattern() noexcept;
  int WordsOf(const LoopKeyframe& kf, std::uint64_t* words) const noexcept;
  int EvictionVictim() const noexcept;
  int Retrieve(const LoopKeyframe& query, const std::uint64_t* words, int word_count,
               Candidate* out) const noexcept;
  // loop_detector.cpp: geometric verification of one candidate.
  Verdict Verify(const LoopKeyframe& query, const Slot& match, double query_path_m, double score) noexcept;
  // Path length at `kf` if it were inserted now [m].
  double PathAt(const LoopKeyframe& kf) const noexcept;

  bool initialised_ = false;
  LoopConfig config_;
  StereoPinhole camera_;
  std::vector<Slot> slots_;  // config.capacity, allocated in Init
  int stored_ = 0;
  std::uint64_t next_sequence_ = 1;
  std::uint64_t last_id_ = 0;
  bool have_id_ = false;
  Vec3 last_position_ = Vec3::Zero();  // of the last inserted keyframe (world) [m]
  double path_m_ = 0.0;                // path length at it [m]
  std::uint8_t pattern_[kLoopHashTables][kLoopHashBits] = {};  // bit index per table and bit
  LoopCounters counters_;
  // Verification scratch.
  std::uint64_t query_words_[kLoopWordBlocks] = {};
  int match_[kMaxLoopPoints] = {};
  StaticVector<frontend::PointPair, kMaxLoopPoints> pairs_;
  Vec3 dst_[kMaxLoopPoints];
  Vec3 src_match_[kMaxLoopPoints];
  bool inlier_[kMaxLoopPoints] = {};
};

}  // namespace swba::loop
