#include "firmware_like/app/correction_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <new>
#include <vector>

#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::app {
namespace {

// Index of stamp t in the sorted stamps, or m.
std::size_t Find(const std::int64_t* t, std::size_t m, std::int64_t v) noexcept {
  const std::int64_t* it = std::lower_bound(t, t + m, v);
  return it != t + m && *it == v ? static_cast<std::size_t>(it - t) : m;
}

// ATE RMSE after SE(3) alignment (and without, when asked) of est against gt.
double Ate(const std::vector<SE3>& est, const std::vector<SE3>& gt, double* unaligned) noexcept {
  if (est.size() < 3) return report::kNotMeasured;
  report::TrajectorySpan span{nullptr, est.data(), gt.data(), est.size()};
  report::Alignment a;
  report::AteResult r;
  if (!report::AlignSE3(span, &a).ok() || !report::ComputeAte(span, a.T_gt_est, &r).ok()) return report::kNotMeasured;
  if (unaligned != nullptr) *unaligned = r.unaligned_rmse_m;
  return r.rmse_m;
}

}  // namespace

void ComputeCorrectionFigures(const App& app, const std::int64_t* t_truth, std::size_t m,
                              CorrectionFigures* out) noexcept {
  const CorrectionThread* c = app.correction();
  if (c == nullptr) return;
  CorrectionFigures& f = *out;
  f.enabled = true;
  const PoseGraph& g = c->graph();
  f.loops = g.num_loop_edges();
  // The records hold every frame's truth, sorted by stamp: the keyframes are looked up there.
  const FrameRecord* rec = app.records();
  const std::size_t n = app.record_count();
  std::vector<std::int64_t> stamps(n);
  for (std::size_t i = 0; i < n; ++i) stamps[i] = rec[i].t_ns;
  std::vector<SE3> before, after, gt, map, map_gt;
  for (std::uint32_t k = 0; k < g.num_nodes(); ++k) {
    const std::size_t i = Find(stamps.data(), n, c->NodeTime(k));
    if (i == n || !rec[i].has_truth) continue;
    // The records' poses are of the raw left camera, the graph's of the rectified one.
    before.push_back(c->NodeOdometryPose(k) * app.T_rect_raw());
    after.push_back(g.Pose(k) * app.T_rect_raw());
    gt.push_back(rec[i].T_wc_truth);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!rec[i].has_truth) continue;
    map.push_back(rec[i].T_wc_map);
    map_gt.push_back(rec[i].T_wc_truth);
  }
  f.keyframes = static_cast<std::uint32_t>(gt.size());
  f.keyframes_ate_before_m = Ate(before, gt, nullptr);
  double unaligned = report::kNotMeasured;
  f.keyframes_ate_after_m = Ate(after, gt, &unaligned);
  f.keyframes_ate_after_unaligned_m = unaligned;
  f.map_ate_m = Ate(map, map_gt, nullptr);
  // Solve times; a posted solve overlaps a loop when a later loop's keyframe arrived
  // (was pushed) before it ended.
  const LoopRecord* lr = c->loop_records();
  for (std::uint32_t r = 0; r < c->record_count(); ++r) {
    const CorrectionRecord& cr = c->records()[r];
    if (cr.number == 0) continue;
    f.solve_ms_max = std::isnan(f.solve_ms_max) ? cr.ms : std::max(f.solve_ms_max, cr.ms);
    f.solve_cpu_ms_max = std::isnan(f.solve_cpu_ms_max) ? cr.cpu_ms : std::max(f.solve_cpu_ms_max, cr.cpu_ms);
    ++f.posted_solves;
    const std::int64_t start = cr.end_ns - static_cast<std::int64_t>(cr.ms * 1e6);
    // The same with the solve's CPU time as its length: what an unshared core would give.
    const std::int64_t cpu_end = start + static_cast<std::int64_t>(cr.cpu_ms * 1e6);
    bool wall = false, cpu = false;
    for (std::uint32_t l = 0; l < c->loop_record_count(); ++l) {
      if (lr[l].push_ns > start && lr[l].push_ns < cr.end_ns) wall = true;
      if (lr[l].push_ns > start && lr[l].push_ns < cpu_end) cpu = true;
    }
    f.solves_overlapping_loop += wall ? 1 : 0;
    f.solves_overlapping_loop_cpu += cpu ? 1 : 0;
  }
  for (std::uint32_t l = 0; l < c->loop_record_count(); ++l) {
    const double w = static_cast<double>(lr[l].done_ns - lr[l].push_ns) * 1e-6;
    f.loop_wait_ms_max = std::isnan(f.loop_wait_ms_max) ? w : std::max(f.loop_wait_ms_max, w);
  }
  if (m > 0 && c->loop_record_count() > 0) {
    f.loop_pairs = new (std::nothrow) std::uint32_t[2 * c->loop_record_count()];
    for (std::uint32_t l = 0; f.loop_pairs != nullptr && l < c->loop_record_count(); ++l) {
      const std::size_t a = Find(t_truth, m, lr[l].match_t_ns), b = Find(t_truth, m, lr[l].query_t_ns);
      if (a == m || b == m) continue;
      f.loop_pairs[2 * f.n_loop_pairs] = static_cast<std::uint32_t>(a);
      f.loop_pairs[2 * f.n_loop_pairs + 1] = static_cast<std::uint32_t>(b);
      ++f.n_loop_pairs;
    }
  }
}

void FreeCorrectionFigures(CorrectionFigures* f) noexcept {
  delete[] f->loop_pairs;
  f->loop_pairs = nullptr;
  f->n_loop_pairs = 0;
}

void PrintCorrectionSummary(const App& app, const CorrectionFigures& f) noexcept {
  const CorrectionThread* c = app.correction();
  if (c == nullptr) return;
  using U = unsigned long long;
  const CorrectionHealth& h = app.correction_health();
  const CorrectionCounters& k = c->counters();
  const CorrectionScheduling& s = c->scheduling();
  std::printf("loop closure: %llu keyframes handed over (%llu dropped, queue %zu), %u loops, %llu solves, "
              "%llu corrections applied (%llu late, %llu waits ran out, %llu refused), solve deadline %llu, "
              "coalesced %llu\n",
              static_cast<U>(h.pushed), static_cast<U>(h.dropped_full), c->queue_capacity(), f.loops,
              static_cast<U>(k.solves.load()), static_cast<U>(h.corrections), static_cast<U>(h.late),
              static_cast<U>(h.late_waits), static_cast<U>(h.refused), static_cast<U>(k.deadline.load()),
              static_cast<U>(k.coalesced.load()));
  std::printf("loop closure: thread %s %d %s, cpu %d %s\n", s.fifo ? "SCHED_FIFO" : "nice", s.fifo ? s.priority : s.nice,
              (s.fifo ? s.fifo_granted : s.nice_granted) ? "granted" : "refused", s.cpu,
              s.pinned ? "pinned" : "not pinned");
  std::printf("loop closure: keyframe ATE %.4f m published frame -> %.4f m corrected (%u keyframes; unaligned %.4f m); "
              "window pose in the map frame (causal) %.4f m\n",
              f.keyframes_ate_before_m, f.keyframes_ate_after_m, f.keyframes, f.keyframes_ate_after_unaligned_m,
              f.map_ate_m);
  std::printf("loop closure: solves (number, frame, nodes, loops, wall ms, cpu ms, LM, PCG, end):");
  for (std::uint32_t r = 0; r < c->record_count(); ++r) {
    const CorrectionRecord& cr = c->records()[r];
    std::printf(" [%llu %llu %u %u %.1f %.1f %d %d %s]", static_cast<U>(cr.number), static_cast<U>(cr.frame), cr.nodes,
                cr.loops, cr.ms, cr.cpu_ms, cr.iterations, cr.cg_iterations, TerminationName(cr.termination));
  }
  std::printf("\nloop closure: %u of %u posted solves still running when a later loop arrived (%u by their CPU time); "
              "longest %.1f ms wall, %.1f ms CPU; a loop verified at most %.1f ms after its keyframe arrived\n",
              f.solves_overlapping_loop, f.posted_solves, f.solves_overlapping_loop_cpu, f.solve_ms_max, f.solve_cpu_ms_max,
              f.loop_wait_ms_max);
}

void AddCorrectionFields(const App& app, const CorrectionFigures& f, report::JsonFields* x) noexcept {
  const CorrectionThread* c = app.correction();
  if (c == nullptr) return;
  const CorrectionHealth& h = app.correction_health();
  const CorrectionCounters& k = c->counters();
  x->BeginObject("loop_closure")
      .Unsigned("corrections", h.corrections)
      .Unsigned("late", h.late)
      .Unsigned("late_waits", h.late_waits)
      .Unsigned("refused", h.refused)
      .Unsigned("pushed", h.pushed)
      .Unsigned("dropped_full", h.dropped_full)
      .Unsigned("loops", f.loops)
      .Unsigned("solves", k.solves.load())
      .Unsigned("solve_deadline", k.deadline.load())
      .Number("solve_ms_max", f.solve_ms_max)
      .Number("solve_cpu_ms_max", f.solve_cpu_ms_max)
      .Unsigned("posted_solves", f.posted_solves)
      .Unsigned("solves_overlapping_loop", f.solves_overlapping_loop)
      .Unsigned("solves_overlapping_loop_cpu", f.solves_overlapping_loop_cpu)
      .Unsigned("coalesced", k.coalesced.load())
      .Number("loop_wait_ms_max", f.loop_wait_ms_max)
      .Unsigned("keyframes", f.keyframes)
      .Number("keyframes_ate_before_m", f.keyframes_ate_before_m)
      .Number("keyframes_ate_corrected_m", f.keyframes_ate_after_m)
      .Number("keyframes_ate_corrected_unaligned_m", f.keyframes_ate_after_unaligned_m)
      .Number("map_frame_ate_m", f.map_ate_m)
      .Bool("thread_realtime_scheduling", c->scheduling().fifo_granted)
      .Bool("thread_pinned", c->scheduling().pinned)
      .EndObject();
}

}  // namespace swba::app
