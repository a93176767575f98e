#include "firmware_like/app/correction_thread.hpp"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <new>

#include "drivers/linux/monotonic_clock.hpp"

namespace swba::app {
namespace {

std::int64_t WallNs() noexcept { return drivers::MonotonicClock().NowNs(); }
std::int64_t WallNsCtx(void*) { return WallNs(); }

// The calling thread's CPU time [ns] (0 where the clock is missing).
std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return 0;
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void SleepUs(long us) noexcept {
  timespec ts{0, us * 1000L};
  nanosleep(&ts, nullptr);
}

// A keyframe whose window information was not usable, or the first after a re-initialisation
// (the relative pose then comes from the published stream): the motion model's sigmas at
// about one keyframe interval (0.15 m, 0.15 rad), so the edge joins the chain without
// claiming precision.
Mat6 WeakInformation() noexcept {
  const Mat6 L = SqrtInfoFromSigmas(0.15, 0.15);
  return L.transpose() * L;
}

}  // namespace

CorrectionThread::~CorrectionThread() {
  Stop(false);
  delete graph_;
  delete arena_;
  delete[] arena_memory_;
  delete detector_;
  delete[] node_t_ns_;
  delete[] node_odom_;
  delete[] records_;
  delete[] loop_records_;
}

Status CorrectionThread::Init(const LoopClosureConfig& config, bool deterministic,
                              const StereoPinhole& camera) noexcept {
  if (initialised_) return Status(StatusCode::kFailedPrecondition, "Init called twice");
  config_ = config;
  deterministic_ = deterministic;
  Status s = queue_.Init(config.queue_capacity);
  if (!s.ok()) return s;
  const PoseGraphCapacity cap{config.max_keyframes, 2 * config.max_keyframes};
  // Slack for the arena's alignment of each array on a buffer new[] aligns less (32-bit).
  const std::size_t graph_bytes = PoseGraph::BytesNeeded(cap) + 4096;
  arena_memory_ = new (std::nothrow) unsigned char[graph_bytes];
  arena_ = arena_memory_ != nullptr ? new (std::nothrow) Arena(arena_memory_, graph_bytes) : nullptr;
  graph_ = arena_ != nullptr ? new (std::nothrow) PoseGraph : nullptr;
  if (graph_ == nullptr) return Status(StatusCode::kCapacityExceeded, "out of memory", "loop_closure.max_keyframes");
  s = graph_->Init(cap, arena_);
  if (!s.ok()) return s;
  detector_ = new (std::nothrow) loop::LoopDetector;
  if (detector_ == nullptr) return Status(StatusCode::kCapacityExceeded, "out of memory", "loop_closure");
  s = detector_->Init(loop::LoopConfig{}, camera);
  if (!s.ok()) return s;
  node_t_ns_ = new (std::nothrow) std::int64_t[config.max_keyframes];
  node_odom_ = new (std::nothrow) SE3[config.max_keyframes];
  records_ = new (std::nothrow) CorrectionRecord[kMaxRecords];
  loop_records_ = new (std::nothrow) LoopRecord[kMaxLoopRecords];
  if (node_t_ns_ == nullptr || node_odom_ == nullptr || records_ == nullptr || loop_records_ == nullptr) {
    return Status(StatusCode::kCapacityExceeded, "out of memory", "loop_closure");
  }
  bytes_ = graph_bytes + detector_->MemoryBytes() + queue_.capacity() * sizeof(CorrectionKeyframe) +
           config.max_keyframes * (sizeof(std::int64_t) + sizeof(SE3)) + kMaxRecords * sizeof(CorrectionRecord) +
           kMaxLoopRecords * sizeof(LoopRecord);
  initialised_ = true;
  return Status::Ok();
}

Status CorrectionThread::Start(int loop_fifo_priority) noexcept {
  if (!initialised_) return Status(StatusCode::kFailedPrecondition, "Start before Init");
  if (started_) return Status::Ok();
  sched_.fifo = loop_fifo_priority > 0;
  sched_.priority = loop_fifo_priority - config_.priority_below_loop;
  if (sched_.priority < 1) sched_.priority = 1;
  sched_.nice = config_.nice;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  sched_.cpu = config_.cpu >= 0 ? config_.cpu : (cpus >= 2 ? static_cast<int>(cpus - 1) : -1);
  int r = -1;
  if (sched_.fifo) {
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    sched_param param{};
    param.sched_priority = sched_.priority;
    pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
    pthread_attr_setschedparam(&attr, &param);
    r = pthread_create(&thread_, &attr, &CorrectionThread::ThreadMain, this);
    pthread_attr_destroy(&attr);
    sched_.fifo_granted = r == 0;
  }
  if (r != 0) {
    // Not SCHED_FIFO (not asked, or refused): SCHED_OTHER, and the thread lowers its nice.
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    sched_param param{};
    pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
    pthread_attr_setschedparam(&attr, &param);
    r = pthread_create(&thread_, &attr, &CorrectionThread::ThreadMain, this);
    pthread_attr_destroy(&attr);
  }
  if (r != 0) return Status(StatusCode::kIoError, "cannot create the correction thread", "pthread_create", r);
  started_ = true;
  // The grants are known when Start returns (the thread sets its nice and affinity first).
  while (ready_.load(std::memory_order_acquire) == 0) SleepUs(100);
  return Status::Ok();
}

void CorrectionThread::ApplyScheduling() noexcept {
  if (!sched_.fifo_granted) {
    const pid_t tid = static_cast<pid_t>(syscall(SYS_gettid));
    sched_.nice_granted = setpriority(PRIO_PROCESS, static_cast<id_t>(tid), sched_.nice) == 0;
  }
  if (sched_.cpu >= 0 && sched_.cpu < CPU_SETSIZE) {
    cpu_set_t set;
    CPU_ZERO(&set);
    const std::size_t cpu = static_cast<std::size_t>(sched_.cpu);
    CPU_SET(cpu, &set);
    sched_.pinned = pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
  }
  ready_.store(1, std::memory_order_release);
}

void CorrectionThread::Stop(bool final_solve) noexcept {
  if (!started_ || joined_) return;
  final_solve_.store(final_solve, std::memory_order_relaxed);
  stop_.store(true, std::memory_order_release);
  pthread_join(thread_, nullptr);
  joined_ = true;
}

void* CorrectionThread::ThreadMain(void* self) noexcept {
  static_cast<CorrectionThread*>(self)->Main();
  return nullptr;
}

void CorrectionThread::Main() noexcept {
  ApplyScheduling();
  for (;;) {
    CorrectionKeyframe* kf = queue_.Front();
    if (kf != nullptr) {
      Ingest(*kf);
      const SolvePoint at{kf->frame, kf->epoch, kf->t_ns, kf->T_wc};
      const std::uint64_t seq = kf->seq;
      queue_.Pop();
      // Real-time mode coalesces: with more keyframes queued the solve waits for the newest.
      if (!deterministic_ && queue_.Front() != nullptr) {
        if (loops_pending_ >= config_.min_loops && at.epoch == posted_) {
          counters_.coalesced.fetch_add(1, std::memory_order_relaxed);
        }
      } else {
        MaybeCorrect(at);
      }
      counters_.processed.fetch_add(1, std::memory_order_relaxed);
      processed_seq_.store(seq, std::memory_order_release);
      continue;
    }
    // The loop pushes before it sets stop_: after seeing it, the queue is looked at once more.
    if (stop_.load(std::memory_order_acquire)) {
      if (queue_.Front() != nullptr) continue;
      break;
    }
    SleepUs(500);
  }
  if (final_solve_.load(std::memory_order_relaxed) && graph_->num_loop_edges() > 0) {
    PoseGraphSummary sum;
    (void)Solve(0, 0, &sum);
  }
}

void CorrectionThread::Ingest(CorrectionKeyframe& kf) noexcept {
  PoseGraph& g = *graph_;
  const std::uint32_t n = g.num_nodes();
  if (n >= config_.max_keyframes) {
    counters_.graph_full.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // The initial pose follows the chain from the predecessor's graph pose (frame-free).
  SE3 rel;
  Mat6 info;
  if (n > 0 && kf.has_predecessor) {
    rel = kf.T_pred_this;
    info = kf.information;
  } else if (n > 0) {
    rel = node_odom_[n - 1].Inverse() * kf.T_wc_odom;  // the published stream is continuous
    info = WeakInformation();
  }
  const SE3 initial = n == 0 ? kf.T_wc : g.Pose(n - 1) * rel;
  if (!g.AddNode(initial).ok()) {
    counters_.rejected.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  node_t_ns_[n] = kf.t_ns;
  node_odom_[n] = kf.T_wc_odom;
  if (n > 0 && !g.AddRelative(n - 1, n, rel, info, EdgeKind::kOdometry).ok()) {
    counters_.rejected.fetch_add(1, std::memory_order_relaxed);
    (void)g.AddRelative(n - 1, n, rel, WeakInformation(), EdgeKind::kOdometry);
  }
  if (!kf.has_entry) return;
  // The database holds graph-frame poses (its odometry gate compares them), ids = nodes.
  kf.entry.id = n;
  kf.entry.T_wc = initial;
  loop::LoopConstraint lc;
  bool found = false;
  if (detector_->Detect(kf.entry, &lc, &found).ok() && found) {
    const std::uint32_t match = static_cast<std::uint32_t>(lc.match_id);
    if (g.AddRelative(match, n, lc.T_match_query, lc.information, EdgeKind::kLoop).ok()) {
      ++loops_pending_;
      counters_.loops.fetch_add(1, std::memory_order_relaxed);
      if (loop_record_count_ < kMaxLoopRecords) {
        loop_records_[loop_record_count_++] = LoopRecord{match, n, node_t_ns_[match], kf.t_ns, kf.push_ns, WallNs()};
      }
    } else {
      counters_.rejected.fetch_add(1, std::memory_order_relaxed);
    }
  }
  (void)detector_->Insert(kf.entry);
}

bool CorrectionThread::Solve(std::uint64_t number, std::uint64_t frame, PoseGraphSummary* summary) noexcept {
  PoseGraphOptions o;
  o.max_iterations = static_cast<int>(config_.max_iterations);
  o.max_cg_iterations = static_cast<int>(config_.max_cg_iterations);
  o.loop_loss = RobustLoss{LossType::kCauchy, config_.loop_loss_scale};
  const std::int64_t t0 = WallNs();
  const std::int64_t c0 = ThreadCpuNs();
  if (!deterministic_ && number != 0) {  // the final solve at Stop has no deadline
    o.now = WallNsCtx;
    o.deadline_ns = t0 + static_cast<std::int64_t>(config_.deadline_ms * 1e6);
  }
  *summary = graph_->Optimize(o);
  const std::int64_t t1 = WallNs();
  const std::int64_t c1 = ThreadCpuNs();
  counters_.solves.fetch_add(1, std::memory_order_relaxed);
  if (summary->termination == Termination::kDeadline) counters_.deadline.fetch_add(1, std::memory_order_relaxed);
  if (record_count_ < kMaxRecords) {
    CorrectionRecord& r = records_[record_count_++];
    r.number = number;
    r.frame = frame;
    r.nodes = graph_->num_nodes();
    r.edges = graph_->num_edges();
    r.loops = graph_->num_loop_edges();
    r.ms = static_cast<double>(t1 - t0) * 1e-6;
    r.cpu_ms = static_cast<double>(c1 - c0) * 1e-6;
    r.end_ns = t1;
    r.termination = summary->termination;
    r.iterations = summary->iterations;
    r.cg_iterations = summary->cg_iterations;
  }
  const bool ok = summary->status.ok() && summary->accepted > 0;
  if (!ok) counters_.solve_failed.fetch_add(1, std::memory_order_relaxed);
  return ok;
}

void CorrectionThread::MaybeCorrect(const SolvePoint& kf) noexcept {
  // Due: enough new loops, and this keyframe's pose is in the window's current frame (every
  // posted correction was applied before it was pushed).
  if (loops_pending_ < config_.min_loops || kf.epoch != posted_) return;
  const std::uint32_t n = graph_->num_nodes();
  if (n == 0 || node_t_ns_[n - 1] != kf.t_ns) return;  // this keyframe is not in the graph
  PoseGraphSummary sum;
  loops_pending_ = 0;
  if (!Solve(posted_ + 1, kf.frame, &sum)) return;
  Correction c;
  c.number = posted_ + 1;
  c.epoch = kf.epoch;
  c.due_frame = kf.frame + config_.apply_delay_frames;
  c.keyframe = n - 1;
  c.G_new_old = graph_->Pose(n - 1) * kf.T_wc.Inverse();
  if (!c.G_new_old.Matrix().allFinite() || !mailbox_.Post(c)) {
    counters_.solve_failed.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ++posted_;
  counters_.posted.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace swba::app
