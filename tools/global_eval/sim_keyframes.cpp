#include "sim_keyframes.hpp"

#include <chrono>
#include <cstdio>
#include <memory>

#include "drivers/sim/sim_rig.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/loop/keyframe_builder.hpp"
#include "estimator/loop/loop_detector.hpp"
#include "estimator/window/sliding_window.hpp"
#include "firmware_like/app/board.hpp"

namespace swba::global_eval {

namespace {
SE3 FromRig(const drivers::RigPose& p) { return SE3(SO3::FromQuaternion(p.rotation_wc), p.position_w); }

struct Recorder {
  std::vector<int> slot;  // per frame index: keyframe slot, -1 none
  std::vector<SE3> truth_by_frame;
  SimKeyframes* out = nullptr;

  // The window's pair (k0, k1) as an odometry edge (once per pair, in order).
  void Pair(SlidingWindowEstimator& est, std::uint32_t k0, std::uint32_t k1) {
    synth::PoseGraphEdge e;
    e.i = static_cast<std::uint32_t>(slot[est.KeyframeFrameIndex(k0)]);
    e.j = static_cast<std::uint32_t>(slot[est.KeyframeFrameIndex(k1)]);
    if (!out->odometry.empty() && out->odometry.back().j >= e.j) return;
    if (!est.KeyframeRelativeInformation(k0, k1, &e.T_i_j, &e.information).ok()) {
      // Fallback: the relative pose of the estimates with the motion model's sigmas at 0.3 s.
      ++out->information_failures;
      e.T_i_j = est.KeyframePose(k0).Inverse() * est.KeyframePose(k1);
      const Mat6 L = SqrtInfoFromSigmas(0.15, 0.15);
      e.information = L.transpose() * L;
    }
    out->odometry.push_back(e);
  }
  void Keyframes(const SlidingWindowEstimator& est) {
    for (std::uint32_t k = 0; k < est.num_keyframes(); ++k) {
      const std::size_t f = static_cast<std::size_t>(est.KeyframeFrameIndex(k));
      if (slot[f] < 0) {
        slot[f] = static_cast<int>(out->estimate.size());
        out->estimate.emplace_back();
        out->truth.push_back(truth_by_frame[f]);
      }
      out->estimate[static_cast<std::size_t>(slot[f])] = est.KeyframePose(k);
    }
  }
};
}  // namespace

// Queries the detector with the newest keyframe (slot `id`, the window's pose at its
// creation), then inserts it; an accepted loop is kept as an edge (match -> query).
void DetectLoop(const frontend::StereoFrontend& fe, const FrameObservations& obs, std::uint32_t id, const SE3& T_wc,
                loop::LoopDetector* det, loop::LoopKeyframe* kf, SimKeyframes* out) {
  const auto t0 = std::chrono::steady_clock::now();
  (void)loop::BuildLoopKeyframe(obs, fe.left_pyramid().Level(1).View(), fe.model(), id, T_wc, kf);
  loop::LoopConstraint lc;
  bool found = false;
  if (det->Detect(*kf, &lc, &found).ok() && found) {
    synth::PoseGraphEdge e;
    e.i = static_cast<std::uint32_t>(lc.match_id);
    e.j = static_cast<std::uint32_t>(lc.query_id);
    e.T_i_j = lc.T_match_query;
    e.information = lc.information;
    e.kind = EdgeKind::kLoop;
    out->detected.push_back(e);
    out->detected_inliers.push_back(lc.inliers);
  }
  (void)det->Insert(*kf);
  out->detect_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool RunSimScenario(const SimRunOptions& o, SimKeyframes* out) {
  drivers::SimRigConfig rc;
  rc.scenario = o.scenario;
  if (o.faults) {
    rc.faults.seed = o.seed;
    rc.faults.drop_left = 0.005;
    rc.faults.drop_right = 0.005;
    rc.faults.timestamp_jitter_ns = 20000;
  }
  auto rig = std::make_unique<drivers::SimRig>(rc);
  Status st = rig->Open();
  if (st.ok()) st = rig->Configure(hal::CameraConfig{});
  if (st.ok()) st = rig->Start();
  if (!st.ok()) {
    std::fprintf(stderr, "swba_pose_graph_eval: rig: %s\n", st.ToText().c_str);
    return false;
  }
  const drivers::StereoRigCalibration& rcal = rig->camera().calibration();
  const StereoCalibration calib =
      app::CalibrationOfSimRig(rcal.fx, rcal.fy, rcal.cx, rcal.cy, rcal.baseline_m, rcal.width, rcal.height, 20.0);
  auto fe = std::make_unique<frontend::StereoFrontend>();
  st = fe->Init(calib, frontend::FrontendConfig{});
  std::vector<unsigned char> memory(SlidingWindowEstimator::ArenaBytes());
  Arena arena(memory.data(), memory.size());
  auto est = std::make_unique<SlidingWindowEstimator>();
  const WindowConfig wc;
  if (st.ok()) st = est->Init(wc, fe->model(), &arena);
  auto det = std::make_unique<loop::LoopDetector>();
  if (st.ok() && o.detect_loops) st = det->Init(o.loop, fe->model());
  if (!st.ok()) {
    std::fprintf(stderr, "swba_pose_graph_eval: front-end/window: %s\n", st.ToText().c_str);
    return false;
  }
  const int frames = o.frames > 0 ? o.frames : static_cast<int>(rig->camera().world().DurationS() * 20.0);
  auto obs = std::make_unique<FrameObservations>();
  auto kf = std::make_unique<loop::LoopKeyframe>();
  Recorder rec;
  rec.out = out;
  rec.slot.assign(static_cast<std::size_t>(frames), -1);
  rec.truth_by_frame.resize(static_cast<std::size_t>(frames));
  const auto t0 = std::chrono::steady_clock::now();
  bool first = true;
  int done = 0;
  for (int attempt = 0; done < frames && attempt < 4 * frames; ++attempt) {
    hal::StereoFrame f;
    if (!rig->camera().WaitPair(100000000, &f).ok()) continue;
    drivers::SimGroundTruth gt;
    if (!rig->camera().GroundTruth(f, &gt).ok()) {
      (void)rig->camera().Release(f);
      continue;  // every recorded keyframe has its truth
    }
    (void)fe->ProcessFrame(f.left, f.right, f.left_meta.timestamp_ns, obs.get());
    obs->frame_index = static_cast<std::uint64_t>(done);
    rec.truth_by_frame[static_cast<std::size_t>(done)] = FromRig(gt.pose);
    if (first) {
      est->Reset(FromRig(gt.pose));  // the estimate starts at the true first pose
      first = false;
    }
    const FrameResult r = est->ProcessFrame(*obs);
    rec.Keyframes(*est);
    const int id = rec.slot[static_cast<std::size_t>(done)];
    if (o.detect_loops && r.keyframe && id >= 0) {
      DetectLoop(*fe, *obs, static_cast<std::uint32_t>(id), r.T_wc, det.get(), kf.get(), out);
    }
    (void)rig->camera().Release(f);
    if (r.keyframe && est->num_keyframes() == wc.max_keyframes) rec.Pair(*est, 0, 1);
    ++done;
  }
  for (std::uint32_t k = 1; k < est->num_keyframes(); ++k) rec.Pair(*est, k - 1, k);
  out->frames = done;
  out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

}  // namespace swba::global_eval
