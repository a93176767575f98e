// swba_sim_run: the whole pipeline on the simulated stereo rig, end to end, with ground
// truth: rendered 752x480 pairs (drivers/sim, hardware-trigger simulation, seeded faults)
// -> pair sync -> front-end (estimator/frontend) -> sliding-window BA -> pose per frame,
// evaluated against the rig's true poses (ATE without alignment: the estimate starts at
// the truth; drift as swba_fw's drift_pct). It wires the layers directly, without the
// real-time application around them (firmware_like/swba_fw: deadlines, Init/Arm/Run), so
// a front-end or estimator change can be traced frame by frame (--trace).
//
//   swba_sim_run [--scenario NAME] [--frames N] [--mode marginalize|fixed] [--faults none|light]
//                [--seed S] [--levels L] [--no-rescue] [--trace FROM TO] [--quiet]
//                [--carry 0|1] [--revisits FILE]
// --revisits FILE writes the run's ground-truth revisit events (drivers/sim/sim_revisits.hpp:
// back within 0.5 m and 15 degrees of a pose at least 100 frames earlier) as CSV, the
// reference a loop detector is scored against. Last stdout line: one JSON object with the
// figures.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "common/alloc_guard.hpp"
#include "drivers/sim/sim_revisits.hpp"
#include "drivers/sim/sim_rig.hpp"
#include "firmware_like/app/board.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/window/sliding_window.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

using namespace swba;

namespace {
constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
  return v[i];
}
SE3 FromRig(const drivers::RigPose& p) {
  return SE3(SO3::FromQuaternion(p.rotation_wc), p.position_w);
}

struct Options {
  drivers::SimScenario scenario = drivers::SimScenario::kCorridorLoop;
  int frames = 1200;  // 0: the scenario's nominal length
  std::string revisits_path;  // empty: no revisit CSV
  bool fixed = false, faults = true, quiet = false;
  int trace_from = -1, trace_to = -1;
  std::uint64_t seed = 42;
  int levels = 0;  // 0: the front-end's default
  bool rescue = true;
  bool carry = WindowConfig{}.carry_observations;
};

int Usage() {
  std::fprintf(stderr,
               "usage: swba_sim_run [--scenario NAME] [--frames N] [--mode marginalize|fixed] [--faults none|light]\n"
               "                    [--seed S] [--levels L] [--no-rescue] [--trace FROM TO] [--quiet]\n"
               "                    [--carry 0|1] [--revisits FILE]\n"
               "  --scenario NAME the sim.scenario names (default corridor_loop)\n"
               "  --frames N      frames to process (default 1200; 0: the scenario's nominal length)\n"
               "  --seed S        fault seed (default 42)\n"
               "  --levels L      front-end pyramid levels (default: the front-end's)\n"
               "  --no-rescue     disable the front-end's global-shift rescue of failed tracks\n"
               "  --carry 0|1     window.carry_observations (default: the estimator's)\n"
               "  --trace A B     per-frame diagnostics of frames A..B (front-end losses, inliers, errors;\n"
               "                  its printing allocates: heap count after init not 0)\n"
               "  --revisits FILE CSV of the ground-truth revisits (0.5 m, 15 deg, 100 frames apart)\n");
  return 2;
}

// The scenario of a sim.scenario name; false for an unknown name.
bool ParseScenario(const std::string& name, drivers::SimScenario* out) {
  // Every value of the enum, kCorridorLoop (0) to the last one, kHallway.
  for (int i = 0; i <= static_cast<int>(drivers::SimScenario::kHallway); ++i) {
    const auto sc = static_cast<drivers::SimScenario>(i);
    if (name == drivers::SimScenarioName(sc)) {
      *out = sc;
      return true;
    }
  }
  return false;
}

// False on an unknown or incomplete option.
bool ParseOptions(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) o->frames = std::atoi(argv[++i]);
    else if (a == "--scenario" && i + 1 < argc) { if (!ParseScenario(argv[++i], &o->scenario)) return false; }
    else if (a == "--revisits" && i + 1 < argc) o->revisits_path = argv[++i];
    else if (a == "--mode" && i + 1 < argc) o->fixed = std::string(argv[++i]) == "fixed";
    else if (a == "--faults" && i + 1 < argc) o->faults = std::string(argv[++i]) != "none";
    else if (a == "--quiet") o->quiet = true;
    else if (a == "--seed" && i + 1 < argc) o->seed = static_cast<std::uint64_t>(std::strtoull(argv[++i], nullptr, 10));
    else if (a == "--levels" && i + 1 < argc) o->levels = std::atoi(argv[++i]);
    else if (a == "--no-rescue") o->rescue = false;
    else if (a == "--carry" && i + 1 < argc) o->carry = std::atoi(argv[++i]) != 0;
    else if (a == "--trace" && i + 2 < argc) { o->trace_from = std::atoi(argv[++i]); o->trace_to = std::atoi(argv[++i]); }
    else return false;
  }
  if (o->frames != 0 && o->frames < 2) o->frames = 2;
  return true;
}

// The rig, the front-end and the estimator, and what the run collects: every allocation.
struct Pipeline {
  std::unique_ptr<drivers::SimRig> rig;
  std::unique_ptr<frontend::StereoFrontend> fe;
  std::vector<unsigned char> arena_memory;
  Arena arena;
  std::unique_ptr<SlidingWindowEstimator> est;
  std::unique_ptr<FrameObservations> obs;
  std::vector<SE3> est_poses, gt_poses;
  std::vector<drivers::RigPose> gt_rig;  // the true poses as the rig gives them (revisits)
  std::vector<std::int64_t> gt_t_ns;
  std::vector<double> frame_ms;
  // --trace: the previous frame's stamp, track ids and front-end totals.
  std::int64_t prev_ts = 0;
  std::vector<std::uint32_t> prev_ids;
  frontend::FrontendCounters prev_tot{};
  std::uint64_t timeouts = 0, lost = 0, frontend_errors = 0, degraded = 0;
  int done = 0;
};

// Opens and starts the rig, initialises the front-end and the estimator, reserves the
// run's vectors. False (after saying why) when a part cannot start.
bool InitPipeline(Options* o_inout, Pipeline* p) {
  Options& o = *o_inout;
  drivers::SimRigConfig rc;
  rc.scenario = o.scenario;
  if (o.faults) {  // a light dose
    rc.faults.seed = o.seed;
    rc.faults.drop_left = 0.005;
    rc.faults.drop_right = 0.005;
    rc.faults.timestamp_jitter_ns = 20000;
  }
  p->rig = std::make_unique<drivers::SimRig>(rc);
  Status st = p->rig->Open();
  if (st.ok()) st = p->rig->Configure(hal::CameraConfig{});
  if (st.ok()) st = p->rig->Start();
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: rig: %s\n", st.ToText().c_str);
    return false;
  }
  if (o.frames == 0) o.frames = std::max(2, static_cast<int>(std::lround(p->rig->camera().world().DurationS() * 20.0)));
  const drivers::StereoRigCalibration& rcal = p->rig->camera().calibration();
  const StereoCalibration calib = app::CalibrationOfSimRig(rcal.fx, rcal.fy, rcal.cx, rcal.cy, rcal.baseline_m,
                                                          rcal.width, rcal.height, 20.0);
  p->fe = std::make_unique<frontend::StereoFrontend>();
  frontend::FrontendConfig fc;
  if (o.levels > 0) fc.pyramid_levels = fc.lk.levels = o.levels;
  if (!o.rescue) fc.rescue_failed_fraction = 0.0f;
  st = p->fe->Init(calib, fc);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: front-end: %s\n", st.ToText().c_str);
    return false;
  }
  WindowConfig wc;
  wc.mode = o.fixed ? WindowMode::kFixed : WindowMode::kMarginalize;
  wc.carry_observations = o.carry;
  p->arena_memory.resize(SlidingWindowEstimator::ArenaBytes());
  p->arena = Arena(p->arena_memory.data(), p->arena_memory.size());
  p->est = std::make_unique<SlidingWindowEstimator>();
  st = p->est->Init(wc, p->fe->model(), &p->arena);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: estimator: %s\n", st.ToText().c_str);
    return false;
  }
  p->obs = std::make_unique<FrameObservations>();
  p->est_poses.reserve(static_cast<std::size_t>(o.frames));
  p->gt_poses.reserve(static_cast<std::size_t>(o.frames));
  p->gt_rig.reserve(static_cast<std::size_t>(o.frames));
  p->gt_t_ns.reserve(static_cast<std::size_t>(o.frames));
  p->frame_ms.reserve(static_cast<std::size_t>(o.frames));
  p->prev_ids.reserve(kMaxFeatures);
  return true;
}

// --trace: the front-end's and the estimator's view of one frame, and what it lost since
// the previous one.
void TraceFrame(const Pipeline& p, const FrameResult& r, std::int64_t t_ns, bool have_gt,
                const drivers::SimGroundTruth& gt) {
  const auto& fl = p.fe->health().last;
  std::uint32_t common_ids = 0;
  for (const auto& o : p.obs->observations) {
    for (std::uint32_t id : p.prev_ids) common_ids += id == o.track_id ? 1u : 0u;
  }
  const double err = have_gt ? (r.T_wc.translation() - FromRig(gt.pose).translation()).norm() : -1.0;
  std::printf("TRACE %d dt %.2f ms obs %zu common %u fe: tracked %d detected %d stereo %d ransac %d/%d "
              "rejected %d | est: inliers %u kf %d q %d lm %u err %.3f\n",
              p.done, static_cast<double>(t_ns - p.prev_ts) * 1e-6, p.obs->observations.size(), common_ids,
              fl.tracked, fl.detected, fl.stereo, fl.ransac_inliers, fl.ransac_pairs, fl.rejected, r.tracked,
              r.keyframe ? 1 : 0, static_cast<int>(r.quality), p.est->num_landmarks(), err);
  if (have_gt && !p.est_poses.empty()) {
    const SE3 ge = FromRig(gt.pose);
    const SE3 de = p.est_poses.back().Inverse() * r.T_wc, dg = p.gt_poses.back().Inverse() * ge;
    const SE3 rot_err = ge.Inverse() * r.T_wc;
    std::printf("      step est |t| %.3f |r| %.4f  gt |t| %.3f |r| %.4f  rot err %.4f rad\n",
                de.translation().norm(), de.rotation().Log().norm(), dg.translation().norm(),
                dg.rotation().Log().norm(), rot_err.rotation().Log().norm());
  }
  const auto& c = p.fe->health().totals;
  const frontend::FrontendCounters& prev = p.prev_tot;
  std::printf("      lost: oob %lu lowtex %lu div %lu fb %lu valid %lu | rej ransac %lu reproj %lu epi %lu | rescue %lu recovered %lu\n",
              static_cast<unsigned long>(c.lk_out_of_image - prev.lk_out_of_image),
              static_cast<unsigned long>(c.lk_low_texture - prev.lk_low_texture),
              static_cast<unsigned long>(c.lk_diverged - prev.lk_diverged),
              static_cast<unsigned long>(c.fb_rejected - prev.fb_rejected),
              static_cast<unsigned long>(c.left_valid_area - prev.left_valid_area),
              static_cast<unsigned long>(c.ransac_rejected - prev.ransac_rejected),
              static_cast<unsigned long>(c.reprojection_rejected - prev.reprojection_rejected),
              static_cast<unsigned long>(c.epipolar_rejected - prev.epipolar_rejected),
              static_cast<unsigned long>(c.rescue_runs - prev.rescue_runs),
              static_cast<unsigned long>(c.rescue_recovered - prev.rescue_recovered));
}

// Waits for pairs until o.frames were processed (at most 4 attempts a frame): front-end,
// estimator, the pose against ground truth. The estimate starts at the true first pose.
void RunFrames(const Options& o, Pipeline* p) {
  const auto t_start = std::chrono::steady_clock::now();
  bool first = true;
  for (int attempt = 0; p->done < o.frames && attempt < 4 * o.frames; ++attempt) {
    hal::StereoFrame f;
    const Status st = p->rig->camera().WaitPair(100000000, &f);
    if (!st.ok()) {
      if (st.code() == StatusCode::kTimeout) ++p->timeouts;
      else ++p->lost;
      continue;
    }
    drivers::SimGroundTruth gt;
    const bool have_gt = p->rig->camera().GroundTruth(f, &gt).ok();
    const auto t0 = std::chrono::steady_clock::now();
    const std::int64_t t_ns = f.left_meta.timestamp_ns;
    if (!p->fe->ProcessFrame(f.left, f.right, t_ns, p->obs.get()).ok()) ++p->frontend_errors;
    p->obs->frame_index = static_cast<std::uint64_t>(p->done);
    if (first && have_gt) {
      p->est->Reset(FromRig(gt.pose));  // start the estimate at the true first pose
      first = false;
    }
    const FrameResult r = p->est->ProcessFrame(*p->obs);
    const auto t1 = std::chrono::steady_clock::now();
    (void)p->rig->camera().Release(f);
    if (r.quality == PoseQuality::kDegraded) {
      ++p->degraded;
      if (!o.quiet) {
        std::printf("frame %5d degraded: %u inliers of %zu observations (motion-model pose)\n", p->done,
                    r.tracked, p->obs->observations.size());
      }
    }
    if (p->done >= o.trace_from && p->done <= o.trace_to) TraceFrame(*p, r, t_ns, have_gt, gt);
    p->prev_tot = p->fe->health().totals;
    p->prev_ts = t_ns;
    if (o.trace_from >= 0) {
      p->prev_ids.clear();
      for (const auto& ob : p->obs->observations) p->prev_ids.push_back(ob.track_id);
    }
    p->frame_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (have_gt) {
      p->est_poses.push_back(r.T_wc);
      p->gt_poses.push_back(FromRig(gt.pose));
      p->gt_rig.push_back(gt.pose);
      p->gt_t_ns.push_back(gt.time_ns);
    }
    ++p->done;
    if (!o.quiet && p->done % 100 == 0) {
      const double err = (r.T_wc.translation() - p->gt_poses.back().translation()).norm();
      const double el = std::chrono::duration<double>(t1 - t_start).count();
      std::printf("frame %5d  %.1f fps  keyframes %lu  landmarks %u  position error %.3f m\n", p->done,
                  p->done / el, static_cast<unsigned long>(p->est->health().keyframes), p->est->num_landmarks(), err);
      std::fflush(stdout);
    }
  }
}

// The ground-truth revisits of the run as CSV: one line per event (sim_revisits.hpp), the
// frames as processed (0 = the first), their stamps [s], distance [m] and angle [deg].
// Prints how many; false (after saying why) when the file cannot be written.
bool WriteRevisitsCsv(const std::string& path, const Pipeline& p) {
  const drivers::RevisitCriteria criteria;
  // Bounded by the frames that can revisit times the earlier passes one may see: 16 each.
  std::vector<drivers::RevisitEvent> events(16 * p.gt_rig.size() + 16);
  const drivers::RevisitResult r =
      drivers::FindRevisits(p.gt_rig.data(), p.gt_rig.size(), criteria, events.data(), events.size());
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    std::fprintf(stderr, "swba_sim_run: --revisits %s: cannot write\n", path.c_str());
    return false;
  }
  std::fprintf(f, "query_frame,match_frame,query_t_s,match_t_s,distance_m,angle_deg\n");
  for (std::size_t k = 0; k < r.events; ++k) {
    const drivers::RevisitEvent& e = events[k];
    std::fprintf(f, "%u,%u,%.9f,%.9f,%.4f,%.3f\n", e.query_frame, e.match_frame,
                 static_cast<double>(p.gt_t_ns[e.query_frame]) * 1e-9,
                 static_cast<double>(p.gt_t_ns[e.match_frame]) * 1e-9, e.distance_m, e.angle_rad * kDegPerRad);
  }
  const bool ok = std::fclose(f) == 0;
  std::printf("revisits: %zu events at %zu of %zu frames (within %.2f m and %.1f deg, >= %zu frames apart)%s -> %s\n",
              r.events, r.query_frames, p.gt_rig.size(), criteria.max_distance_m,
              criteria.max_angle_rad * kDegPerRad, criteria.min_gap_frames,
              r.overflow > 0 ? " (some did not fit)" : "", path.c_str());
  return ok && r.overflow == 0;
}

// The figures: ATE (no alignment: the estimate starts at the truth), drift (swba_fw's
// drift_pct: KITTI-style segments of 10..50 % of the path), latency, counters, then the
// JSON line.
void PrintSummary(const Options& o, const Pipeline& p, std::uint64_t allocs_after_init) {
  const double path = report::PathLength(p.gt_poses.data(), p.gt_poses.size());
  report::AteResult ate_result;
  const report::TrajectorySpan span{nullptr, p.est_poses.data(), p.gt_poses.data(), p.gt_poses.size()};
  const double ate = report::ComputeAte(span, SE3(), &ate_result).ok() ? ate_result.rmse_m : 0.0;
  std::vector<double> scratch(report::MetricsScratchSize(p.gt_poses.size()));
  report::DriftResult drift;
  const bool have_drift = report::ComputeKittiDrift(span, report::DriftConfig{}, scratch.data(), scratch.size(),
                                                    &drift).ok() && drift.segments > 0;
  const double end_error = p.gt_poses.empty() ? 0.0
      : (p.est_poses.back().translation() - p.gt_poses.back().translation()).norm();
  const hal::CameraStats cs = p.rig->camera().Stats();
  const WindowHealth& h = p.est->health();
  std::printf("%s: frames %d, keyframes %lu, path %.2f m, ATE RMSE %.4f m (%.2f%% of path), drift %.3f%%, "
              "end error %.3f m, degraded %lu\n",
              drivers::SimScenarioName(o.scenario), p.done, static_cast<unsigned long>(h.keyframes), path, ate,
              path > 0 ? 100.0 * ate / path : 0.0, have_drift ? drift.trans_pct : 0.0, end_error,
              static_cast<unsigned long>(p.degraded));
  std::printf("per-frame front-end + estimator: p50 %.2f ms, p99 %.2f ms, max %.2f ms (rendering excluded)\n",
              Percentile(p.frame_ms, 0.5), Percentile(p.frame_ms, 0.99), Percentile(p.frame_ms, 1.0));
  std::printf("sync: pairs %lu, dropped left %lu, dropped right %lu, dropped both %lu; timeouts %lu, "
              "device lost %lu; front-end errors %lu\n",
              static_cast<unsigned long>(cs.sync.pairs), static_cast<unsigned long>(cs.sync.dropped_left),
              static_cast<unsigned long>(cs.sync.dropped_right), static_cast<unsigned long>(cs.sync.dropped_both),
              static_cast<unsigned long>(p.timeouts), static_cast<unsigned long>(p.lost),
              static_cast<unsigned long>(p.frontend_errors));
  std::printf("heap allocations after init: %lu\n", static_cast<unsigned long>(allocs_after_init));
  std::printf("{\"scenario\": \"%s\", \"frames\": %d, \"keyframes\": %lu, \"degraded\": %lu, "
              "\"path_length_m\": %.3f, \"ate_rmse_m\": %.4f, \"drift_pct\": %.4f, \"end_error_m\": %.4f, "
              "\"frame_ms_p50\": %.3f, \"frame_ms_p99\": %.3f, \"frame_ms_max\": %.3f, "
              "\"allocs_after_init\": %lu, \"mode\": \"%s\"}\n",
              drivers::SimScenarioName(o.scenario), p.done, static_cast<unsigned long>(h.keyframes),
              static_cast<unsigned long>(p.degraded), path, ate, have_drift ? drift.trans_pct : 0.0, end_error,
              Percentile(p.frame_ms, 0.5),
              Percentile(p.frame_ms, 0.99), Percentile(p.frame_ms, 1.0),
              static_cast<unsigned long>(allocs_after_init), o.fixed ? "fixed" : "marginalize");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!ParseOptions(argc, argv, &o)) return Usage();
  // ---- Init: every allocation happens here.
  Pipeline p;
  if (!InitPipeline(&o, &p)) return 1;
  // The first output allocates stdio's buffer: do it during Init.
  std::printf("swba_sim_run: %s, 752x480 at 20 Hz, hardware-trigger simulation, faults %s, "
              "mode %s, %d frames\n", drivers::SimScenarioName(o.scenario), o.faults ? "light" : "none",
              o.fixed ? "fixed" : "marginalize", o.frames);
  std::fflush(stdout);
  // ---- Run.
  const std::uint64_t allocs_at_run = alloc_guard::AllocationCount();
  RunFrames(o, &p);
  const std::uint64_t allocs_after_init = alloc_guard::AllocationCount() - allocs_at_run;
  const bool revisits_ok = o.revisits_path.empty() || WriteRevisitsCsv(o.revisits_path, p);
  PrintSummary(o, p, allocs_after_init);
  return revisits_ok ? 0 : 1;
}
