// swba_sim_run: the whole pipeline on the simulated stereo rig, end to end, with ground
// truth: rendered 752x480 pairs (drivers/sim, hardware-trigger simulation, seeded faults)
// -> pair sync -> front-end (estimator/frontend) -> sliding-window BA -> pose per frame,
// evaluated against the rig's true poses. The real-time application (firmware_like/swba_fw,
// with deadlines and its Init/Arm/Run structure) is a later issue; this tool wires the same
// layers so the main job runs the most complete thing that exists.
//
//   swba_sim_run [--frames N] [--mode marginalize|fixed] [--faults none|light] [--seed S]
//                [--levels L] [--no-rescue] [--trace FROM TO] [--quiet]
//                [--carry 0|1]
// Last stdout line: one JSON object with the figures.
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
#include "drivers/sim/sim_rig.hpp"
#include "firmware_like/app/board.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/window/sliding_window.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

using namespace swba;

namespace {
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
  return v[i];
}
SE3 FromRig(const drivers::RigPose& p) {
  return SE3(SO3::FromQuaternion(p.rotation_wc), p.position_w);
}
}  // namespace

int main(int argc, char** argv) {
  int frames = 1200;
  bool fixed = false, faults = true, quiet = false;
  int trace_from = -1, trace_to = -1;
  std::uint64_t seed = 42;
  int levels = 0;  // 0: the front-end's default
  bool rescue = true;
  const WindowConfig defaults;
  bool carry = defaults.carry_observations;
  std::int64_t prev_ts = 0;
  std::vector<std::uint32_t> prev_ids;
  frontend::FrontendCounters prev_tot{};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (a == "--mode" && i + 1 < argc) fixed = std::string(argv[++i]) == "fixed";
    else if (a == "--faults" && i + 1 < argc) faults = std::string(argv[++i]) != "none";
    else if (a == "--quiet") quiet = true;
    else if (a == "--seed" && i + 1 < argc) seed = static_cast<std::uint64_t>(std::strtoull(argv[++i], nullptr, 10));
    else if (a == "--levels" && i + 1 < argc) levels = std::atoi(argv[++i]);
    else if (a == "--no-rescue") rescue = false;
    else if (a == "--carry" && i + 1 < argc) carry = std::atoi(argv[++i]) != 0;
    else if (a == "--trace" && i + 2 < argc) { trace_from = std::atoi(argv[++i]); trace_to = std::atoi(argv[++i]); }
    else {
      std::fprintf(stderr,
                   "usage: swba_sim_run [--frames N] [--mode marginalize|fixed] [--faults none|light] [--seed S]\n"
                   "                    [--levels L] [--no-rescue] [--trace FROM TO] [--quiet]\n"
                   "                    [--carry 0|1]\n"
                   "  --seed S        fault seed (default 42)\n"
                   "  --levels L      front-end pyramid levels (default: the front-end's)\n"
                   "  --no-rescue     disable the front-end's global-shift rescue of failed tracks\n"
                   "  --carry 0|1     window.carry_observations (default: the estimator's)\n"
                   "  --trace A B     per-frame diagnostics of frames A..B (front-end losses, inliers, errors;\n"
                   "                  its printing allocates: heap count after init not 0)\n");
      return 2;
    }
  }
  if (frames < 2) frames = 2;

  // ---- Init: every allocation happens here.
  drivers::SimRigConfig rc;
  rc.scenario = drivers::SimScenario::kCorridorLoop;
  if (faults) {  // a light dose
    rc.faults.seed = seed;
    rc.faults.drop_left = 0.005;
    rc.faults.drop_right = 0.005;
    rc.faults.timestamp_jitter_ns = 20000;
  }
  auto rig = std::make_unique<drivers::SimRig>(rc);
  Status st = rig->Open();
  if (st.ok()) st = rig->Configure(hal::CameraConfig{});
  if (st.ok()) st = rig->Start();
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: rig: %s\n", st.ToText().c_str);
    return 1;
  }
  const drivers::StereoRigCalibration& rcal = rig->camera().calibration();
  const StereoCalibration calib = app::CalibrationOfSimRig(rcal.fx, rcal.fy, rcal.cx, rcal.cy, rcal.baseline_m,
                                                          rcal.width, rcal.height, 20.0);
  auto fe = std::make_unique<frontend::StereoFrontend>();
  frontend::FrontendConfig fc;
  if (levels > 0) fc.pyramid_levels = fc.lk.levels = levels;
  if (!rescue) fc.rescue_failed_fraction = 0.0f;
  st = fe->Init(calib, fc);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: front-end: %s\n", st.ToText().c_str);
    return 1;
  }
  WindowConfig wc;
  wc.mode = fixed ? WindowMode::kFixed : WindowMode::kMarginalize;
  wc.carry_observations = carry;
  std::vector<unsigned char> arena_memory(SlidingWindowEstimator::ArenaBytes());
  Arena arena(arena_memory.data(), arena_memory.size());
  auto est = std::make_unique<SlidingWindowEstimator>();
  st = est->Init(wc, fe->model(), &arena);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_sim_run: estimator: %s\n", st.ToText().c_str);
    return 1;
  }
  auto obs = std::make_unique<FrameObservations>();
  std::vector<SE3> est_poses, gt_poses;
  std::vector<double> frame_ms;
  est_poses.reserve(static_cast<std::size_t>(frames));
  gt_poses.reserve(static_cast<std::size_t>(frames));
  frame_ms.reserve(static_cast<std::size_t>(frames));
  prev_ids.reserve(kMaxFeatures);
  std::uint64_t timeouts = 0, lost = 0, frontend_errors = 0, degraded = 0;
  bool first = true;

  // The first output allocates stdio's buffer: do it during Init.
  std::printf("swba_sim_run: corridor loop, 752x480 at 20 Hz, hardware-trigger simulation, faults %s, "
              "mode %s, %d frames\n", faults ? "light" : "none", fixed ? "fixed" : "marginalize", frames);
  std::fflush(stdout);
  // ---- Run.
  const std::uint64_t allocs_at_run = alloc_guard::AllocationCount();
  const auto t_start = std::chrono::steady_clock::now();
  int done = 0;
  for (int attempt = 0; done < frames && attempt < 4 * frames; ++attempt) {
    hal::StereoFrame f;
    st = rig->camera().WaitPair(100000000, &f);
    if (!st.ok()) {
      if (st.code() == StatusCode::kTimeout) ++timeouts;
      else ++lost;
      continue;
    }
    drivers::SimGroundTruth gt;
    const bool have_gt = rig->camera().GroundTruth(f, &gt).ok();
    const auto t0 = std::chrono::steady_clock::now();
    const std::int64_t t_ns = f.left_meta.timestamp_ns;
    if (!fe->ProcessFrame(f.left, f.right, t_ns, obs.get()).ok()) ++frontend_errors;
    obs->frame_index = static_cast<std::uint64_t>(done);
    if (first && have_gt) {
      est->Reset(FromRig(gt.pose));  // start the estimate at the true first pose
      first = false;
    }
    const FrameResult r = est->ProcessFrame(*obs);
    const auto t1 = std::chrono::steady_clock::now();
    (void)rig->camera().Release(f);
    if (r.quality == PoseQuality::kDegraded) {
      ++degraded;
      if (!quiet) {
        std::printf("frame %5d degraded: %u inliers of %zu observations (motion-model pose)\n", done,
                    r.tracked, obs->observations.size());
      }
    }
    if (done >= trace_from && done <= trace_to) {
      const auto& fl = fe->health().last;
      std::uint32_t common_ids = 0;
      for (const auto& o : obs->observations) {
        for (std::uint32_t id : prev_ids) common_ids += id == o.track_id ? 1u : 0u;
      }
      const double err = have_gt ? (r.T_wc.translation() - FromRig(gt.pose).translation()).norm() : -1.0;
      std::printf("TRACE %d dt %.2f ms obs %zu common %u fe: tracked %d detected %d stereo %d ransac %d/%d "
                  "rejected %d | est: inliers %u kf %d q %d lm %u err %.3f\n",
                  done, static_cast<double>(t_ns - prev_ts) * 1e-6, obs->observations.size(), common_ids,
                  fl.tracked, fl.detected, fl.stereo, fl.ransac_inliers, fl.ransac_pairs, fl.rejected, r.tracked,
                  r.keyframe ? 1 : 0, static_cast<int>(r.quality), est->num_landmarks(), err);
      if (have_gt && !est_poses.empty()) {
        const SE3 ge = FromRig(gt.pose);
        const SE3 de = est_poses.back().Inverse() * r.T_wc, dg = gt_poses.back().Inverse() * ge;
        const SE3 rot_err = ge.Inverse() * r.T_wc;
        std::printf("      step est |t| %.3f |r| %.4f  gt |t| %.3f |r| %.4f  rot err %.4f rad\n",
                    de.translation().norm(), de.rotation().Log().norm(), dg.translation().norm(),
                    dg.rotation().Log().norm(), rot_err.rotation().Log().norm());
      }
      const auto& c = fe->health().totals;
      std::printf("      lost: oob %lu lowtex %lu div %lu fb %lu valid %lu | rej ransac %lu reproj %lu epi %lu | rescue %lu recovered %lu\n",
                  static_cast<unsigned long>(c.lk_out_of_image - prev_tot.lk_out_of_image),
                  static_cast<unsigned long>(c.lk_low_texture - prev_tot.lk_low_texture),
                  static_cast<unsigned long>(c.lk_diverged - prev_tot.lk_diverged),
                  static_cast<unsigned long>(c.fb_rejected - prev_tot.fb_rejected),
                  static_cast<unsigned long>(c.left_valid_area - prev_tot.left_valid_area),
                  static_cast<unsigned long>(c.ransac_rejected - prev_tot.ransac_rejected),
                  static_cast<unsigned long>(c.reprojection_rejected - prev_tot.reprojection_rejected),
                  static_cast<unsigned long>(c.epipolar_rejected - prev_tot.epipolar_rejected),
                  static_cast<unsigned long>(c.rescue_runs - prev_tot.rescue_runs),
                  static_cast<unsigned long>(c.rescue_recovered - prev_tot.rescue_recovered));
    }
    prev_tot = fe->health().totals;
    prev_ts = t_ns;
    if (trace_from >= 0) {
      prev_ids.clear();
      for (const auto& o : obs->observations) prev_ids.push_back(o.track_id);
    }
    frame_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (have_gt) {
      est_poses.push_back(r.T_wc);
      gt_poses.push_back(FromRig(gt.pose));
    }
    ++done;
    if (!quiet && done % 100 == 0) {
      const double err = (r.T_wc.translation() - gt_poses.back().translation()).norm();
      const double el = std::chrono::duration<double>(t1 - t_start).count();
      std::printf("frame %5d  %.1f fps  keyframes %lu  landmarks %u  position error %.3f m\n", done,
                  done / el, static_cast<unsigned long>(est->health().keyframes), est->num_landmarks(), err);
      std::fflush(stdout);
    }
  }
  const std::uint64_t allocs_after_init = alloc_guard::AllocationCount() - allocs_at_run;

  // The estimate starts at the true first pose, so its ATE needs no alignment (identity).
  const double path = report::PathLength(gt_poses.data(), gt_poses.size());
  report::AteResult ate_result;
  const report::TrajectorySpan span{nullptr, est_poses.data(), gt_poses.data(), gt_poses.size()};
  const double ate = report::ComputeAte(span, SE3(), &ate_result).ok() ? ate_result.rmse_m : 0.0;
  const hal::CameraStats cs = rig->camera().Stats();
  const WindowHealth& h = est->health();
  std::printf("frames %d, keyframes %lu, path %.2f m, ATE RMSE %.4f m (%.2f%% of path), degraded %lu\n",
              done, static_cast<unsigned long>(h.keyframes), path, ate, path > 0 ? 100.0 * ate / path : 0.0,
              static_cast<unsigned long>(degraded));
  std::printf("per-frame front-end + estimator: p50 %.2f ms, p99 %.2f ms, max %.2f ms (rendering excluded)\n",
              Percentile(frame_ms, 0.5), Percentile(frame_ms, 0.99), Percentile(frame_ms, 1.0));
  std::printf("sync: pairs %lu, dropped left %lu, dropped right %lu, dropped both %lu; timeouts %lu, "
              "device lost %lu; front-end errors %lu\n",
              static_cast<unsigned long>(cs.sync.pairs), static_cast<unsigned long>(cs.sync.dropped_left),
              static_cast<unsigned long>(cs.sync.dropped_right), static_cast<unsigned long>(cs.sync.dropped_both),
              static_cast<unsigned long>(timeouts), static_cast<unsigned long>(lost),
              static_cast<unsigned long>(frontend_errors));
  std::printf("heap allocations after init: %lu\n", static_cast<unsigned long>(allocs_after_init));
  std::printf("{\"frames\": %d, \"keyframes\": %lu, \"path_length_m\": %.3f, \"ate_rmse_m\": %.4f, "
              "\"frame_ms_p50\": %.3f, \"frame_ms_p99\": %.3f, \"frame_ms_max\": %.3f, "
              "\"allocs_after_init\": %lu, \"mode\": \"%s\"}\n",
              done, static_cast<unsigned long>(h.keyframes), path, ate, Percentile(frame_ms, 0.5),
              Percentile(frame_ms, 0.99), Percentile(frame_ms, 1.0),
              static_cast<unsigned long>(allocs_after_init), fixed ? "fixed" : "marginalize");
  return 0;
}
