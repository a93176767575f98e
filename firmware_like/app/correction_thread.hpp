// CorrectionThread: the global correction on the second core.
//
// Overview
//   The real-time loop hands over each keyframe as it leaves the window (its last window
//   estimate, the relative pose and information to its predecessor, its loop-database entry
//   built when it was made) through a bounded single-producer queue (correction_queue.hpp;
//   full: the keyframe is dropped and counted). This thread, at a lower priority than the
//   loop and pinned to another core where there is one, adds each to a PoseGraph (a node,
//   the odometry edge), queries the LoopDetector with it and inserts it; an accepted loop
//   becomes a loop edge. After `min_loops` new loops it optimises the graph (bounded by the
//   iteration caps, and in real-time mode by `deadline_ms` of wall time) and posts one
//   rigid correction into a single-slot mailbox: G = T_wc_graph(k) T_wc_window(k)^-1 of the
//   newest node k, which maps the window's world frame onto the corrected map. The loop
//   applies it between frames (SlidingWindowEstimator::Reanchor) and keeps its published
//   stream continuous (app_correction.cpp).
//
// Coalescing (real-time mode)
//   A solve is started only when the queue is empty: keyframes that arrived while the thread
//   was busy (a solve, a slow core) are all ingested first, and the solve is of the newest
//   state, at the newest keyframe, with every loop completed so far. A solve that was due at
//   an older keyframe while newer ones waited is counted (`coalesced`). A loop can still
//   arrive while a solve runs; it joins the next one. Deterministic mode solves where the
//   solve is due, whatever is queued (what is queued depends on the machine's speed).
//
// Frames
//   A node's initial pose is its predecessor's graph pose times the relative pose, so the
//   graph never needs the window's world frame, which moves at every applied correction.
//   Each keyframe carries `epoch`, the number of corrections the window had applied when
//   it was pushed; the thread computes a correction only at a keyframe whose epoch equals
//   the number it has posted, i.e. whose pose is in the window's current frame. One
//   correction is therefore in flight at a time and the mailbox is always empty when posted.
//
// Determinism
//   The thread's work is a function of the keyframes' contents alone (no clock in
//   deterministic mode: the solve is bounded by its iteration caps). The loop makes the
//   epochs deterministic too: a correction computed at the keyframe pushed at frame f is
//   applied before frame f + apply_delay_frames, the loop waiting up to wait_ms for the
//   thread to be done with it (app_correction.cpp).
//
// Memory: Init allocates the queue, the graph's arena, the loop database and the logs;
// Start creates the thread. Nothing allocates afterwards, in either thread.
#pragma once

#include <pthread.h>

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/core/arena.hpp"
#include "estimator/global/pose_graph.hpp"
#include "estimator/loop/loop_detector.hpp"
#include "firmware_like/app/config.hpp"
#include "firmware_like/app/correction_queue.hpp"

namespace swba::app {

// One queue slot: a keyframe leaving the window.
struct CorrectionKeyframe {
  std::uint64_t seq = 0;        // 1, 2, ... in push order
  std::uint64_t frame = 0;      // the loop's frame index at the push
  std::uint64_t epoch = 0;      // corrections the window had applied at the push
  std::int64_t push_ns = 0;     // wall clock at the push [ns] (for the timing log only)
  std::int64_t t_ns = 0;        // the keyframe's image stamp [ns]
  SE3 T_wc;                     // last window estimate, the window's world frame (rectified left camera)
  SE3 T_wc_odom;                // the same pose in the published (odometry) frame
  bool has_predecessor = false;  // false: the first keyframe, or the first after a re-initialisation
  SE3 T_pred_this;              // predecessor camera from this camera
  Mat6 information = Mat6::Identity();  // of T_pred_this, over the pose graph's residual tangent
  bool has_entry = false;       // `entry` holds the keyframe's loop-database entry
  loop::LoopKeyframe entry;
};

// A finished solve, for the timing log and the report.
struct CorrectionRecord {
  std::uint64_t number = 0;      // the correction's number (0: the final solve at Stop)
  std::uint64_t frame = 0;       // the frame of the keyframe it was computed at
  std::uint32_t nodes = 0, edges = 0, loops = 0;
  double ms = 0.0;               // wall time of Optimize [ms]
  double cpu_ms = 0.0;           // the thread's CPU time in Optimize [ms] (ms minus it: waiting for the core)
  std::int64_t end_ns = 0;       // wall clock when it ended [ns]
  Termination termination = Termination::kNotRun;
  int iterations = 0, cg_iterations = 0;
};

struct LoopRecord {
  std::uint32_t match = 0, query = 0;  // pose-graph nodes
  std::int64_t match_t_ns = 0, query_t_ns = 0;
  std::int64_t push_ns = 0;            // wall clock when the query keyframe was pushed [ns]
  std::int64_t done_ns = 0;            // wall clock when the thread had verified the loop [ns]
};

// What the thread was granted at Start.
struct CorrectionScheduling {
  bool fifo = false;          // SCHED_FIFO asked (the loop has it)
  bool fifo_granted = false;
  int priority = 0;           // SCHED_FIFO priority asked
  bool nice_granted = false;  // nice asked when not SCHED_FIFO
  int nice = 0;
  int cpu = -1;               // CPU asked (-1: not pinned, a single online CPU)
  bool pinned = false;
};

// Counters: written by the thread, read by the loop at any time.
struct CorrectionCounters {
  std::atomic<std::uint64_t> processed{0};    // keyframes taken off the queue
  std::atomic<std::uint64_t> loops{0};        // loop edges added
  std::atomic<std::uint64_t> solves{0};       // Optimize calls (final one included)
  std::atomic<std::uint64_t> posted{0};       // corrections posted to the mailbox
  std::atomic<std::uint64_t> deadline{0};     // solves stopped by deadline_ms
  std::atomic<std::uint64_t> graph_full{0};   // keyframes not added: max_keyframes reached
  std::atomic<std::uint64_t> rejected{0};     // edges or nodes the graph refused
  std::atomic<std::uint64_t> solve_failed{0};  // solves refused or without progress: nothing posted
  std::atomic<std::uint64_t> coalesced{0};    // real-time mode: due solves deferred to a newer queued keyframe
};

class CorrectionThread {
 public:
  static constexpr std::uint32_t kMaxRecords = 1024;  // solves kept for the report
  static constexpr std::uint32_t kMaxLoopRecords = 4096;

  CorrectionThread() noexcept = default;
  CorrectionThread(const CorrectionThread&) = delete;
  CorrectionThread& operator=(const CorrectionThread&) = delete;
  ~CorrectionThread();

  Status Init(const LoopClosureConfig& config, bool deterministic, const StereoPinhole& camera) noexcept;
  // Creates the thread: SCHED_FIFO at loop_fifo_priority - priority_below_loop when the
  // loop has SCHED_FIFO (loop_fifo_priority > 0), else SCHED_OTHER at `nice`; pinned to `cpu`.
  Status Start(int loop_fifo_priority) noexcept;
  // Processes what is queued, then (final_solve) one last solve over every loop; joins.
  // Safe to call twice. Afterwards the graph and the logs may be read.
  void Stop(bool final_solve) noexcept;

  // ---- the loop's side
  CorrectionKeyframe* Claim() noexcept { return queue_.Claim(); }
  void Commit() noexcept { queue_.Commit(); }
  std::uint64_t processed_seq() const noexcept { return processed_seq_.load(std::memory_order_acquire); }
  CorrectionMailbox& mailbox() noexcept { return mailbox_; }
  std::size_t queued() const noexcept { return queue_.size(); }
  std::size_t queue_capacity() const noexcept { return queue_.capacity(); }
  const CorrectionCounters& counters() const noexcept { return counters_; }
  const CorrectionScheduling& scheduling() const noexcept { return sched_; }
  bool running() const noexcept { return started_ && !joined_; }
  std::size_t MemoryBytes() const noexcept { return bytes_; }

  // ---- after Stop
  const PoseGraph& graph() const noexcept { return *graph_; }
  std::int64_t NodeTime(std::uint32_t i) const noexcept { return node_t_ns_[i]; }
  const SE3& NodeOdometryPose(std::uint32_t i) const noexcept { return node_odom_[i]; }
  const CorrectionRecord* records() const noexcept { return records_; }
  std::uint32_t record_count() const noexcept { return record_count_; }
  const LoopRecord* loop_records() const noexcept { return loop_records_; }
  std::uint32_t loop_record_count() const noexcept { return loop_record_count_; }

 private:
  static void* ThreadMain(void* self) noexcept;
  void Main() noexcept;
  void ApplyScheduling() noexcept;
  // One keyframe: node, odometry edge, loop query, insertion.
  void Ingest(CorrectionKeyframe& kf) noexcept;
  // What a solve needs of the keyframe it is computed at (the slot is popped before).
  struct SolvePoint {
    std::uint64_t frame = 0, epoch = 0;
    std::int64_t t_ns = 0;
    SE3 T_wc;
  };
  // A solve when due at this keyframe; posts the correction.
  void MaybeCorrect(const SolvePoint& kf) noexcept;
  bool Solve(std::uint64_t number, std::uint64_t frame, PoseGraphSummary* summary) noexcept;

  LoopClosureConfig config_;
  bool deterministic_ = false;
  SpscSlots<CorrectionKeyframe> queue_;
  CorrectionMailbox mailbox_;
  std::atomic<std::uint64_t> processed_seq_{0};
  std::atomic<bool> stop_{false};
  std::atomic<bool> final_solve_{false};
  std::atomic<int> ready_{0};  // 1: the thread applied its scheduling
  CorrectionCounters counters_;
  CorrectionScheduling sched_;

  // The thread's own state.
  unsigned char* arena_memory_ = nullptr;
  Arena* arena_ = nullptr;
  PoseGraph* graph_ = nullptr;
  loop::LoopDetector* detector_ = nullptr;
  std::int64_t* node_t_ns_ = nullptr;
  SE3* node_odom_ = nullptr;
  CorrectionRecord* records_ = nullptr;
  std::uint32_t record_count_ = 0;
  LoopRecord* loop_records_ = nullptr;
  std::uint32_t loop_record_count_ = 0;
  std::uint32_t loops_pending_ = 0;  // loop edges since the last posted correction
  std::uint64_t posted_ = 0;
  std::size_t bytes_ = 0;

  pthread_t thread_{};
  bool initialised_ = false, started_ = false, joined_ = false;
};

}  // namespace swba::app
