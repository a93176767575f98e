// The sliding-window estimator on a synthetic corridor loop: accuracy against a full batch
// BA and dead-reckoning, zero allocations over thousands of frames, the PSD prior, and
// every bad-input case with its counter.
#include <limits>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include "estimator/window/pose_tracker.hpp"
#include "estimator/window/sliding_window.hpp"
#include "estimator_test_util.hpp"
#include "sequence.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;

namespace {

// The estimator is large (its landmark pool is inline): one instance per test, built once.
struct Rig {
  std::vector<unsigned char> memory;
  Arena arena;
  std::unique_ptr<SlidingWindowEstimator> est;

  explicit Rig(const WindowConfig& cfg, const StereoPinhole& cam = synth::Config::DefaultCamera()) {
    memory.resize(SlidingWindowEstimator::ArenaBytes());
    arena = Arena(memory.data(), memory.size());
    est = std::make_unique<SlidingWindowEstimator>();
    const Status st = est->Init(cfg, cam, &arena);
    INFO(st.ToText().c_str);
    REQUIRE(st.ok());
  }
};

struct RunResult {
  std::vector<SE3> frame_poses;         // T_wc per frame, as published at frame time
  std::vector<std::size_t> kf_frames;   // frame index of every keyframe, in order
  std::vector<SE3> kf_final;            // each keyframe's last estimate before it left
};

RunResult Run(SlidingWindowEstimator& est, const synth::Sequence& seq) {
  RunResult r;
  est.Reset(seq.T_wc[0]);
  std::vector<int> slot(seq.frames.size(), -1);
  for (std::size_t f = 0; f < seq.frames.size(); ++f) {
    const FrameResult fr = est.ProcessFrame(seq.frames[f]);
    r.frame_poses.push_back(fr.T_wc);
    for (std::uint32_t k = 0; k < est.num_keyframes(); ++k) {
      const std::size_t kf = static_cast<std::size_t>(est.KeyframeFrameIndex(k));
      if (slot[kf] < 0) {
        slot[kf] = static_cast<int>(r.kf_frames.size());
        r.kf_frames.push_back(kf);
        r.kf_final.emplace_back();
      }
      r.kf_final[static_cast<std::size_t>(slot[kf])] = est.KeyframePose(k);
    }
  }
  return r;
}

WindowConfig Config(WindowMode mode) {
  WindowConfig c;
  c.mode = mode;
  return c;
}

// Full batch BA over the given frames of the sequence, every observation of those frames
// (ground-truth track ids, so a point seen again is the same landmark), first pose held.
std::vector<SE3> Batch(const synth::Sequence& seq, const std::vector<SE3>& init_T_wc,
                       const std::vector<std::size_t>& frames) {
  synth::Problem p;
  p.camera = synth::Config::DefaultCamera();
  for (std::size_t f : frames) {
    p.poses.push_back(init_T_wc[f].Inverse());
    p.poses_gt.push_back(seq.T_wc[f].Inverse());
  }
  p.fixed.assign(p.poses.size(), 0);
  p.fixed[0] = 1;
  std::vector<std::vector<BaObservation>> per_point(seq.points.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    for (const StereoObservation& o : seq.frames[frames[k]].observations) {
      BaObservation b;
      b.pose = static_cast<std::uint32_t>(k);
      b.z = Vec3(o.u_left, o.v_left, o.u_right);
      per_point[o.track_id].push_back(b);
    }
  }
  for (auto& obs : per_point) {
    if (obs.empty()) continue;
    Vec3 p_c;
    if (!p.camera.Triangulate(obs[0].z, &p_c).ok()) continue;
    const std::uint32_t j = static_cast<std::uint32_t>(p.landmarks.size());
    p.landmarks.push_back(p.poses[obs[0].pose].Inverse() * p_c);
    p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
    for (auto& o : obs) {
      o.landmark = j;
      p.observations.push_back(o);
    }
  }
  p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
  test::SizedSolver s(test::SizedSolver::For(p));
  BaProblem v = p.View();
  v.loss = RobustLoss{LossType::kHuber, 1.0};
  SolverOptions o;
  o.max_iterations = 50;
  const SolverSummary sum = s.solver.Solve(&v, o);
  REQUIRE(sum.status.ok());
  std::vector<SE3> out;
  for (const SE3& T_cw : p.poses) out.push_back(T_cw.Inverse());
  return out;
}

// RMSE of per-frame poses at the given frames.
double RmseAt(const std::vector<SE3>& frame_poses, const synth::Sequence& seq,
              const std::vector<std::size_t>& frames) {
  std::vector<SE3> a, b;
  for (std::size_t f : frames) {
    a.push_back(frame_poses[f]);
    b.push_back(seq.T_wc[f]);
  }
  return synth::TranslationRmse(a, b);
}
double RmseOf(const std::vector<SE3>& poses, const synth::Sequence& seq,
              const std::vector<std::size_t>& frames) {
  std::vector<SE3> b;
  for (std::size_t f : frames) b.push_back(seq.T_wc[f]);
  return synth::TranslationRmse(poses, b);
}

}  // namespace

// The gold standard is a full batch BA over the same observations the window's bundle
// adjustment had: every observation of the marginalizing window's keyframes, with
// ground-truth track ids over the whole run (long tracks and re-observations stay one
// landmark). The window is evaluated at the same frames, on the poses it published at frame
// time (real time); each keyframe's final estimate (when it left the window) is printed too.
// One sequence is not a measurement: the RMSE of a drifting trajectory is one draw of a
// random walk (per seed, batch over every 5th frame vs batch over the keyframes differ by
// up to 3.6x), so the figures are means over 30 sequences (generator seeds 1..30).
TEST_CASE("GIVEN corridor runs WHEN estimated THEN marginalizing near batch, fixed no better, both beat dead-reckoning") {
  // SWBA_WINDOW_SEEDS=N measures seeds 1..N instead (the assertions are for the default 30).
  // Under the sanitizers and under qemu (make test-arm, ~50x slower) one seed runs: the code
  // path there, the accuracy ratios (means over the 30 seeds) on the host.
  const bool emulated = test::kEmulated || test::kSanitizedBuild;
  const char* env_seeds = std::getenv("SWBA_WINDOW_SEEDS");
  const int kSeeds = env_seeds != nullptr ? std::max(1, std::atoi(env_seeds)) : static_cast<int>(test::Frames(30, 1, 1));
  double sum_b = 0.0, sum_m = 0.0, sum_mf = 0.0, sum_fx = 0.0, sum_d = 0.0, sum_b5 = 0.0;
  double sum_md = 0.0, sum_mg = 0.0;
  // The marginalizing window as configured by default (the leaving keyframe's view of a
  // tracked landmark carried to a keyframe still in the window: window.carry_observations),
  // with that view dropped, and with only the pose tracker's inliers attached to a new
  // keyframe (window.attach_chi2_scale 1).
  WindowConfig dropping = Config(WindowMode::kMarginalize);
  dropping.carry_observations = false;
  WindowConfig gated = Config(WindowMode::kMarginalize);
  gated.attach_chi2_scale = 1.0;
  Rig marg(Config(WindowMode::kMarginalize));
  Rig marg_dropping(dropping);
  Rig marg_gated(gated);
  Rig fixed(Config(WindowMode::kFixed));
  for (int seed = 1; seed <= kSeeds; ++seed) {
    synth::SequenceConfig sc;
    sc.frames = emulated ? 200 : 500;  // 25 s, 25 m: most of a loop (10 m on the slow builds)
    sc.seed = static_cast<std::uint64_t>(seed);
    const synth::Sequence seq = synth::MakeSequence(sc);
    const RunResult rm = Run(*marg.est, seq);
    const RunResult rf = Run(*fixed.est, seq);
    const RunResult rd = Run(*marg_dropping.est, seq);
    const RunResult rg = Run(*marg_gated.est, seq);
    // Dead-reckoning: the constant-velocity motion model from the first two true poses.
    std::vector<SE3> dr;
    const Vec6 xi = (seq.T_wc[0].Inverse() * seq.T_wc[1]).Log();
    SE3 T = seq.T_wc[0];
    for (std::size_t f = 0; f < seq.frames.size(); ++f) {
      dr.push_back(T);
      T = T * SE3::Exp(xi);
    }
    const std::vector<std::size_t>& kfs = rm.kf_frames;
    std::vector<std::size_t> every5;
    for (std::size_t f = 0; f < seq.frames.size(); f += 5) every5.push_back(f);
    const double b = RmseOf(Batch(seq, rm.frame_poses, kfs), seq, kfs);
    const double b5 = RmseOf(Batch(seq, rm.frame_poses, every5), seq, every5);
    const double m = RmseAt(rm.frame_poses, seq, kfs);
    const double mf = RmseOf(rm.kf_final, seq, kfs);
    const double fx = RmseAt(rf.frame_poses, seq, kfs);
    const double md = RmseAt(rd.frame_poses, seq, kfs);
    const double mg = RmseAt(rg.frame_poses, seq, kfs);
    const double d = RmseAt(dr, seq, kfs);
    std::printf("seed %2d: batch (keyframes) %.4f m, batch (every 5th frame) %.4f m, marginalize %.4f m "
                "(final %.4f; views dropped %.4f m, tracker inliers only %.4f m), fixed %.4f m, "
                "dead-reckoning %.2f m; %zu keyframes\n",
                seed, b, b5, m, mf, md, mg, fx, d, kfs.size());
    sum_b += b;
    sum_b5 += b5;
    sum_m += m;
    sum_mf += mf;
    sum_fx += fx;
    sum_md += md;
    sum_mg += mg;
    sum_d += d;
  }
  const double b = sum_b / kSeeds, m = sum_m / kSeeds, fx = sum_fx / kSeeds, d = sum_d / kSeeds;
  const double md = sum_md / kSeeds, mg = sum_mg / kSeeds;
  std::printf("trajectory RMSE, mean of %d runs of 500 frames: batch %.4f m (every 5th frame %.4f m), "
              "marginalize %.4f m (final estimates %.4f m) = %.3f x batch, fixed %.4f m = %.3f x it, "
              "dead-reckoning %.2f m; with the views dropped %.4f m = %.3f x batch; tracker inliers only "
              "%.4f m = %.3f x batch\n",
              kSeeds, b, sum_b5 / kSeeds, m, sum_mf / kSeeds, m / b, fx, fx / m, d, md, md / b, mg, mg / b);
  // Target: marginalize within 15% of batch, fixed no better than marginalize.
  // Measured (docs/estimator.md, "Accuracy on the synthetic corridor"): by default on these
  // 30 seeds 1.091x batch, fixed 1.215x marginalize; with only the tracker's inliers
  // attached 1.242x; with the views dropped 1.178x.
  if (!emulated && kSeeds == 30) {
    CHECK(m <= 1.15 * b);
    CHECK(fx >= m);
    CHECK(m < md);  // carrying the views helps
    CHECK(m < mg);  // so does attaching what only the tracker's gate rejected
  }
  CHECK(m < 0.01 * d);
  CHECK(fx < 0.01 * d);
  CHECK(marg.est->health().marginalizations > 10u * static_cast<unsigned>(kSeeds));
  CHECK(marg.est->health().observations_carried > 10u * static_cast<unsigned>(kSeeds));
  CHECK(marg_dropping.est->health().observations_dropped > 0);
  CHECK(marg_dropping.est->health().observations_carried == 0);
  CHECK(fixed.est->health().keyframes_dropped > 10u * static_cast<unsigned>(kSeeds));
}

TEST_CASE("GIVEN thousands of frames with outliers and a small pool WHEN processed THEN zero heap allocations") {
  synth::SequenceConfig sc;
  // Two minutes at 20 Hz on the host: keyframes, marginalization, eviction, outlier removal.
  sc.frames = static_cast<int>(test::Frames(2400, 400, 300));
  sc.outlier_fraction = 0.03;
  const synth::Sequence seq = synth::MakeSequence(sc);
  for (const WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    WindowConfig cfg = Config(mode);
    cfg.max_landmarks = 300;  // forces the eviction policy
    Rig rig(cfg);
    rig.est->Reset(seq.T_wc[0]);
    alloc_guard::NoAllocScope scope;
    FrameResult last;
    for (const FrameObservations& f : seq.frames) last = rig.est->ProcessFrame(f);
    REQUIRE_NO_ALLOCATIONS(scope);
    const WindowHealth& h = rig.est->health();
    INFO("mode " << static_cast<int>(mode));
    const std::uint64_t frames = seq.frames.size();
    CHECK(h.frames == frames);
    CHECK(h.keyframes > frames / 8);
    CHECK(h.landmarks_evicted > 0);
    CHECK(h.tracking_outliers > 0);
    if (mode == WindowMode::kMarginalize) {
      CHECK(h.marginalizations > frames / 8);
    } else {
      CHECK(h.keyframes_dropped > frames / 8);
    }
    CHECK(last.T_wc.Matrix().allFinite());
    CHECK((last.T_wc.translation() - seq.T_wc.back().translation()).norm() < 1.0);
    // The track map after thousands of new and removed tracks: every slot that holds no
    // live landmark is free again, so looking up a new id ends at the first free slot
    // instead of scanning the whole table.
    INFO("track map: " << rig.est->track_map_free_slots() << " free of " << rig.est->track_map_slots()
                       << ", " << rig.est->num_landmarks() << " landmarks");
    CHECK(rig.est->track_map_free_slots() == rig.est->track_map_slots() - rig.est->num_landmarks());
  }
}

TEST_CASE("The marginalization prior stays symmetric positive semi-definite") {
  synth::SequenceConfig sc;
  sc.frames = 300;
  const synth::Sequence seq = synth::MakeSequence(sc);
  Rig rig(Config(WindowMode::kMarginalize));
  rig.est->Reset(seq.T_wc[0]);
  std::uint64_t checked = 0, last_marg = 0;
  for (const FrameObservations& f : seq.frames) {
    (void)rig.est->ProcessFrame(f);
    if (rig.est->health().marginalizations == last_marg) continue;
    last_marg = rig.est->health().marginalizations;
    const int n = 6 * static_cast<int>(rig.est->prior_poses());
    Eigen::Map<const Eigen::MatrixXd> H(rig.est->prior_H(), n, n);
    CHECK((H - H.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * H.cwiseAbs().maxCoeff());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
    CHECK(es.eigenvalues().minCoeff() >= -1e-9 * es.eigenvalues().maxCoeff());
    ++checked;
  }
  CHECK(checked > 20);
}

TEST_CASE("Bad input: each case is counted, the state stays finite, the next frame proceeds") {
  synth::SequenceConfig sc;
  sc.frames = 120;
  const synth::Sequence seq = synth::MakeSequence(sc);
  Rig rig(Config(WindowMode::kMarginalize));
  SlidingWindowEstimator& est = *rig.est;
  est.Reset(seq.T_wc[0]);
  for (int f = 0; f < 60; ++f) (void)est.ProcessFrame(seq.frames[static_cast<std::size_t>(f)]);
  const WindowHealth h0 = est.health();

  SECTION("NaN, inf, out-of-image, duplicates and negative disparity") {
    FrameObservations bad = seq.frames[60];
    bad.observations[0].u_left = std::numeric_limits<double>::quiet_NaN();
    bad.observations[1].v_left = std::numeric_limits<double>::infinity();
    bad.observations[2].u_right = -std::numeric_limits<double>::infinity();
    bad.observations[3].u_left = 5000.0;
    bad.observations[4].v_left = -3.0;
    bad.observations[6].track_id = bad.observations[5].track_id;  // duplicate
    bad.observations[7].u_right = bad.observations[7].u_left + 5.0;  // negative disparity
    const FrameResult r = est.ProcessFrame(bad);
    const WindowHealth& h = est.health();
    CHECK(h.rejected_nonfinite == h0.rejected_nonfinite + 3);
    CHECK(h.rejected_out_of_image == h0.rejected_out_of_image + 2);
    CHECK(h.rejected_duplicate == h0.rejected_duplicate + 1);
    CHECK(h.demoted_to_mono == h0.demoted_to_mono + 1);
    CHECK(r.quality == PoseQuality::kGood);
    CHECK((r.T_wc.translation() - seq.T_wc[60].translation()).norm() < 0.05);
  }
  SECTION("an empty frame falls back to the motion model, then tracking resumes") {
    FrameObservations empty;
    empty.timestamp_ns = seq.frames[60].timestamp_ns;
    empty.frame_index = 60;
    const FrameResult r = est.ProcessFrame(empty);
    CHECK(r.quality == PoseQuality::kDegraded);
    CHECK(est.health().degraded_frames == h0.degraded_frames + 1);
    CHECK(r.T_wc.Matrix().allFinite());
    CHECK((r.T_wc.translation() - seq.T_wc[60].translation()).norm() < 0.05);  // prediction
    const FrameResult next = est.ProcessFrame(seq.frames[61]);
    CHECK(next.quality == PoseQuality::kGood);
    CHECK((next.T_wc.translation() - seq.T_wc[61].translation()).norm() < 0.05);
  }
  SECTION("an all-outlier frame is rejected by the gate and falls back, then tracking resumes") {
    FrameObservations bad = seq.frames[60];
    for (StereoObservation& o : bad.observations) {
      o.u_left = std::fmod(o.u_left + 311.0, 700.0) + 20.0;  // every match wrong, still in image
      o.v_left = std::fmod(o.v_left + 157.0, 440.0) + 20.0;
      o.u_right = o.u_left - 3.0;
    }
    const FrameResult r = est.ProcessFrame(bad);
    CHECK(r.quality == PoseQuality::kDegraded);
    CHECK(est.health().tracking_outliers > h0.tracking_outliers + 50);
    CHECK(r.T_wc.Matrix().allFinite());
    CHECK((r.T_wc.translation() - seq.T_wc[60].translation()).norm() < 0.1);
    const FrameResult next = est.ProcessFrame(seq.frames[61]);
    CHECK(next.T_wc.Matrix().allFinite());
    CHECK((next.T_wc.translation() - seq.T_wc[61].translation()).norm() < 0.1);
  }
  SECTION("a landmark behind the camera: its observation is a tracking outlier, not a crash") {
    FrameObservations f = seq.frames[60];
    // Re-use a known track id for a point the camera left behind long ago.
    f.observations[0].track_id = seq.frames[0].observations[0].track_id;
    const FrameResult r = est.ProcessFrame(f);
    CHECK(r.T_wc.Matrix().allFinite());
    CHECK(r.quality == PoseQuality::kGood);
  }
}

// What the front-end hands over when it loses everything (the onset of a fast turn, a
// dropped frame inside one): every feature is re-detected with a new id, frame after frame,
// and a few old ids survive on the wrong texture (LK converged 6-20 px off).
TEST_CASE("GIVEN tracking WHEN every track is lost for 6 or 20 frames THEN those frames are degraded, the map restarts from the new tracks and tracking resumes") {
  synth::SequenceConfig sc;
  sc.frames = 200;
  const synth::Sequence seq = synth::MakeSequence(sc);
  constexpr int kLostFrom = 80;
  constexpr std::uint32_t kSpurious = 8;
  // Before the fix in ProcessFrame (re-gating a degraded frame at the prediction), a loss of
  // 4 frames or more left the marginalizing window 0.05 rad off in yaw: 0.26 m after 110 frames.
  for (const int lost : {6, 20}) {
    for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
      const int lost_to = kLostFrom + lost;  // [from, to): no track survives
      INFO("mode " << static_cast<int>(mode) << ", " << lost << " frames lost");
      Rig rig(Config(mode));
      SlidingWindowEstimator& est = *rig.est;
      est.Reset(seq.T_wc[0]);
      std::vector<FrameResult> res;
      for (int f = 0; f < sc.frames; ++f) {
        FrameObservations fr = seq.frames[static_cast<std::size_t>(f)];
        if (f >= kLostFrom) {
          // Ids of the epoch: a new one per lost frame, then the last one continues.
          const std::uint32_t epoch =
              static_cast<std::uint32_t>(std::min(f, lost_to - 1) - kLostFrom + 1);
          for (std::uint32_t k = 0; k < fr.observations.size(); ++k) {
            StereoObservation& o = fr.observations[k];
            if (f < lost_to && k < kSpurious) {
              const double du = 6.0 + static_cast<double>((k * 7u) % 15u),
                           dv = -8.0 + static_cast<double>((k * 5u) % 17u);
              o.u_left = std::clamp(o.u_left + du, 10.0, 740.0);
              o.v_left = std::clamp(o.v_left + dv, 10.0, 470.0);
              o.u_right = o.u_left - 4.0;
              continue;  // keeps its old id: a wrong match of an existing landmark
            }
            o.track_id += 1000000u * epoch;
          }
        }
        res.push_back(est.ProcessFrame(fr));
      }
      auto err = [&](int f) {
        return (res[static_cast<std::size_t>(f)].T_wc.translation() -
                seq.T_wc[static_cast<std::size_t>(f)].translation())
            .norm();
      };
      for (int f = kLostFrom; f < lost_to; ++f) {
        INFO("frame " << f);
        CHECK(res[static_cast<std::size_t>(f)].quality == PoseQuality::kDegraded);
      }
      int good_after = 0;
      for (int f = lost_to + 2; f < sc.frames; ++f) {
        good_after += res[static_cast<std::size_t>(f)].quality == PoseQuality::kGood &&
                      res[static_cast<std::size_t>(f)].tracked > 50;
      }
      std::printf(
          "lost %d frames (mode %d): position error %.4f m before, %.4f m at the end of the gap, "
          "%.4f m at the last frame; %d of %d frames after tracked well\n",
          lost_to - kLostFrom, static_cast<int>(mode), err(kLostFrom - 1), err(lost_to - 1),
          err(sc.frames - 1), good_after, sc.frames - lost_to - 2);
      CHECK(good_after == sc.frames - lost_to - 2);
      // The gap itself runs on the constant-velocity prediction: 1.5-1.7 mm per frame here.
      CHECK(err(lost_to - 1) < err(kLostFrom - 1) + 0.012 + 0.0015 * lost);
      CHECK(err(sc.frames - 1) < err(kLostFrom - 1) + 0.05);
    }
  }
}

// A kidnapping the images can follow: from frame 100 on, the estimator is fed the frames
// of 12 frames later (0.6 m on, same stamps), so every track is still there. The motion
// gate (window.max_motion_chi2) flags the jump frame degraded and keeps its tracked pose,
// and the next prediction carries the motion from before the jump, not the jump.
TEST_CASE("GIVEN tracking WHEN the camera jumps ahead THEN the jump frame is flagged, its pose kept, and the next frame tracks as before") {
  synth::SequenceConfig sc;
  sc.frames = 160;
  const synth::Sequence seq = synth::MakeSequence(sc);
  constexpr int kJumpAt = 100, kJump = 12, kEnd = 140;
  for (const double gate : {WindowConfig{}.max_motion_chi2, 0.0}) {
    INFO("max_motion_chi2 " << gate);
    WindowConfig cfg = Config(WindowMode::kMarginalize);
    cfg.max_motion_chi2 = gate;
    Rig rig(cfg);
    SlidingWindowEstimator& est = *rig.est;
    est.Reset(seq.T_wc[0]);
    std::vector<FrameResult> res;
    double max_chi2_before = 0.0;
    for (int f = 0; f < kEnd; ++f) {
      const int src = f < kJumpAt ? f : f + kJump;
      FrameObservations fr = seq.frames[static_cast<std::size_t>(src)];
      fr.timestamp_ns = seq.frames[static_cast<std::size_t>(f)].timestamp_ns;
      fr.frame_index = seq.frames[static_cast<std::size_t>(f)].frame_index;
      res.push_back(est.ProcessFrame(fr));
      if (f > 0 && f < kJumpAt) {
        CHECK(res.back().quality == PoseQuality::kGood);
        max_chi2_before = std::max(max_chi2_before, res.back().motion_chi2);
      }
    }
    auto err = [&](int f) {
      return (res[static_cast<std::size_t>(f)].T_wc.translation() -
              seq.T_wc[static_cast<std::size_t>(f < kJumpAt ? f : f + kJump)].translation())
          .norm();
    };
    const FrameResult& jump = res[kJumpAt];
    const FrameResult& next = res[kJumpAt + 1];
    std::printf("jump of %.2f m, gate %.0f: chi2 before <= %.1f, at the jump %.1f, next %.1f; error at the jump %.4f m, "
                "next %.4f m, last %.4f m\n",
                (seq.T_wc[kJumpAt + kJump].translation() - seq.T_wc[kJumpAt].translation()).norm(), gate,
                max_chi2_before, jump.motion_chi2, next.motion_chi2, err(kJumpAt), err(kJumpAt + 1), err(kEnd - 1));
    CHECK(max_chi2_before < 20.0);
    CHECK(jump.motion_chi2 > 100.0);
    CHECK(err(kJumpAt) < 0.05);  // the tracked pose is kept: it followed the jump
    CHECK(err(kEnd - 1) < 0.1);
    if (gate > 0.0) {
      CHECK(jump.quality == PoseQuality::kDegraded);
      CHECK(est.health().motion_gate_frames == 1);
      CHECK(next.quality == PoseQuality::kGood);
      CHECK(next.motion_chi2 < 20.0);  // predicted with the velocity from before the jump
    } else {
      CHECK(jump.quality == PoseQuality::kGood);  // off: the jump passes unflagged ...
      CHECK(est.health().motion_gate_frames == 0);
      CHECK(next.motion_chi2 > 100.0);  // ... and the next prediction repeats it
    }
  }
}

TEST_CASE("GIVEN tracking with the front-end's motion WHEN the camera jumps ahead THEN the retrack from that motion "
          "does not take the jump for a reversal: the frame is flagged") {
  // The front-end measures the jump as well (its tracks follow it, as they follow the copy
  // of a place where the world repeats): a step 12 frames long against a predicted one. A
  // retrack from it would make the gated frame good; the step bound refuses it.
  synth::SequenceConfig sc;
  sc.frames = 160;
  sc.loop_radius_m = 40.0;  // nearly straight: a jump of 12 frames turns by 0.015 rad, a
  sc.points = 20000;        // motion the retrack's rotation test lets through
  const synth::Sequence seq = synth::MakeSequence(sc);
  constexpr int kJumpAt = 100, kJump = 12, kEnd = 120;
  Rig rig(Config(WindowMode::kMarginalize));
  SlidingWindowEstimator& est = *rig.est;
  est.Reset(seq.T_wc[0]);
  std::vector<FrameResult> res;
  for (int f = 0; f < kEnd; ++f) {
    const int src = f < kJumpAt ? f : f + kJump;
    const int prev_src = f - 1 < kJumpAt ? f - 1 : f - 1 + kJump;
    FrameObservations fr = seq.frames[static_cast<std::size_t>(src)];
    fr.timestamp_ns = seq.frames[static_cast<std::size_t>(f)].timestamp_ns;
    fr.frame_index = seq.frames[static_cast<std::size_t>(f)].frame_index;
    if (f > 0) {  // X_this = R X_prev + t: the true motion, the jump included
      const SE3 T_this_prev = seq.T_wc[static_cast<std::size_t>(src)].Inverse() * seq.T_wc[static_cast<std::size_t>(prev_src)];
      fr.motion_valid = true;
      fr.motion_from_ns = seq.frames[static_cast<std::size_t>(f - 1)].timestamp_ns;
      fr.motion_R = T_this_prev.rotation().Matrix();
      fr.motion_t = T_this_prev.translation();
    }
    res.push_back(est.ProcessFrame(fr));
  }
  const double step = (seq.T_wc[kJumpAt - 1].translation() - seq.T_wc[kJumpAt - 2].translation()).norm();
  const double jump = (seq.T_wc[kJumpAt + kJump].translation() - seq.T_wc[kJumpAt - 1].translation()).norm();
  INFO("step " << step << " m, jump " << jump << " m, chi2 " << res[kJumpAt].motion_chi2);
  const double dt = static_cast<double>(seq.frames[kJumpAt].timestamp_ns - seq.frames[kJumpAt - 1].timestamp_ns) * 1e-9;
  REQUIRE(jump > 2.0 * step + 10.0 * WindowConfig{}.motion_sigma_t * dt);
  CHECK(res[kJumpAt].motion_chi2 > 100.0);
  CHECK(res[kJumpAt].quality == PoseQuality::kDegraded);
  CHECK(est.health().motion_gate_frames == 1);
  CHECK(est.health().frontend_motion_frames == 0);
  CHECK(res[kEnd - 1].quality == PoseQuality::kGood);
}

TEST_CASE("GIVEN a keyframe WHEN a tracked observation is a little outside the tracker's gate THEN it is attached and the window's gate decides, one far off is not attached") {
  // The tracker gates at its solved pose with the pixel noise alone; a landmark triangulated
  // from one stereo pair is not exact, so a good observation can fall outside that gate.
  // Below window.attach_chi2_scale (4) x the gate it is still attached to the keyframe and
  // the window solve, where the landmark moves too, and its gate after the solve decide.
  synth::SequenceConfig sc;
  sc.frames = 80;
  const synth::Sequence seq = synth::MakeSequence(sc);
  constexpr std::size_t kAt = 60;
  // Two observations of frame kAt whose tracks frame kAt - 1 had (landmarks of the window).
  std::vector<std::size_t> tracked;
  for (std::size_t i = 0; i < seq.frames[kAt].observations.size() && tracked.size() < 2; ++i) {
    const StereoObservation& o = seq.frames[kAt].observations[i];
    for (const StereoObservation& q : seq.frames[kAt - 1].observations) {
      if (q.track_id == o.track_id && o.stereo()) {
        tracked.push_back(i);
        break;
      }
    }
  }
  REQUIRE(tracked.size() == 2);
  FrameObservations bad = seq.frames[kAt];
  bad.observations[tracked[0]].u_left += 3.0;  // chi-square about 18 at 1 px: outside 7.8, inside 4 x 7.8
  bad.observations[tracked[0]].u_right += 3.0;
  bad.observations[tracked[1]].u_left += 20.0;  // about 800: a wrong match
  bad.observations[tracked[1]].u_right += 20.0;
  for (const double scale : {WindowConfig{}.attach_chi2_scale, 1.0}) {
    INFO("attach_chi2_scale " << scale);
    WindowConfig cfg = Config(WindowMode::kMarginalize);
    cfg.max_frame_gap = 1;  // every frame a keyframe
    cfg.attach_chi2_scale = scale;
    Rig clean(cfg), shifted(cfg);
    clean.est->Reset(seq.T_wc[0]);
    shifted.est->Reset(seq.T_wc[0]);
    for (std::size_t f = 0; f < kAt; ++f) {
      (void)clean.est->ProcessFrame(seq.frames[f]);
      (void)shifted.est->ProcessFrame(seq.frames[f]);
    }
    const FrameResult rc = clean.est->ProcessFrame(seq.frames[kAt]);
    const FrameResult rs = shifted.est->ProcessFrame(bad);
    REQUIRE(rc.keyframe);
    REQUIRE(rs.keyframe);
    CHECK(rs.quality == PoseQuality::kGood);
    const WindowHealth &hc = clean.est->health(), &hs = shifted.est->health();
    CHECK(hs.tracking_outliers == hc.tracking_outliers + 2);
    if (scale > 1.0) {
      CHECK(hs.tracking_outliers_attached == hc.tracking_outliers_attached + 1);  // the 3 px one only
      CHECK(hs.outliers_removed == hc.outliers_removed + 1);  // ... which the window's gate then removes
    } else {
      CHECK(hs.tracking_outliers_attached == 0);
      CHECK(hs.outliers_removed == hc.outliers_removed);
    }
    CHECK((rs.T_wc.translation() - seq.T_wc[kAt].translation()).norm() < 0.05);
  }
}

TEST_CASE("GIVEN a landmark behind the camera and a gross outlier beside it WHEN a pose is tracked THEN the solve still converges and flags only those two") {
  // Both once stopped the tracker (found in the default sim run: a track that slid onto another
  // point next to the passing camera, 2,800 px off, held the pose back; one landmark behind
  // the camera made it skip every iteration and gate the inliers at the prediction).
  const StereoPinhole cam = synth::Config::DefaultCamera();
  Vec6 xi;
  xi << 0.3, -0.2, 1.0, 0.05, -0.1, 0.02;
  const SE3 T_true_cw = SE3::Exp(xi);
  const SE3 T_true_wc = T_true_cw.Inverse();
  std::vector<TrackingObservation> obs;
  for (int k = 0; k < 120; ++k) {
    const Vec3 X_c(test::Uniform(-3.0, 3.0), test::Uniform(-2.0, 2.0), test::Uniform(2.0, 12.0));
    Vec3 uvu;
    if (!cam.Project(X_c, &uvu).ok() || uvu(0) < 0.0 || uvu(0) > 752.0 || uvu(1) < 0.0 || uvu(1) > 480.0) continue;
    TrackingObservation o;
    o.X = T_true_wc * X_c;
    o.z = uvu;
    obs.push_back(o);
  }
  const std::size_t n_good = obs.size();
  TrackingObservation beside;  // 1 cm in front of the camera plane, 0.5 m to the side
  beside.X = T_true_wc * Vec3(0.5, 0.0, 0.01);
  beside.z = Vec3(376.0, 240.0, 360.0);
  TrackingObservation behind;
  behind.X = T_true_wc * Vec3(0.2, 0.1, -1.0);
  behind.z = Vec3(300.0, 200.0, 290.0);
  obs.push_back(beside);
  obs.push_back(behind);
  Vec6 err;
  err << 0.05, -0.03, 0.04, 0.01, -0.015, 0.01;
  const SE3 T_pred = SE3::Exp(err) * T_true_cw;
  SE3 T_cw = T_pred;
  PoseTrackerOptions po;
  po.max_iterations = 20;
  const PoseTrackerResult r = TrackPose(cam, obs.data(), static_cast<std::uint32_t>(obs.size()), T_pred,
                                        Mat6::Identity() * 1e-3, po, &T_cw);
  CHECK(r.iterations > 0);
  CHECK((T_cw.translation() - T_true_cw.translation()).norm() < 1e-4);
  CHECK((T_cw * T_true_wc).Log().norm() < 1e-4);
  CHECK(r.inliers == n_good);
  CHECK_FALSE(obs[n_good].inlier);
  CHECK_FALSE(obs[n_good + 1].inlier);
}

TEST_CASE("Config out of range gives a Status naming the key") {
  std::vector<unsigned char> memory(SlidingWindowEstimator::ArenaBytes());
  Arena arena(memory.data(), memory.size());
  auto est = std::make_unique<SlidingWindowEstimator>();
  WindowConfig c;
  c.max_keyframes = 50;
  Status st = est->Init(c, synth::Config::DefaultCamera(), &arena);
  CHECK(st.code() == StatusCode::kOutOfRange);
  CHECK(std::string(st.key()) == "max_keyframes");
  c = WindowConfig{};
  c.sigma_px = -1.0;
  st = est->Init(c, synth::Config::DefaultCamera(), &arena);
  CHECK(std::string(st.key()) == "sigma_px");
  // Every field with a stated range is checked, also those the app's config bounds first.
  auto refused_key = [&](const WindowConfig& w) {
    const Status s = est->Init(w, synth::Config::DefaultCamera(), &arena);
    return std::string(s.ok() || s.key() == nullptr ? "" : s.key());
  };
  c = WindowConfig{};
  c.min_tracked = 2;
  CHECK(refused_key(c) == "min_tracked");
  c = WindowConfig{};
  c.min_inlier_fraction = 1.5;
  CHECK(refused_key(c) == "min_inlier_fraction");
  c = WindowConfig{};
  c.max_motion_chi2 = -1.0;
  CHECK(refused_key(c) == "max_motion_chi2");
  c = WindowConfig{};
  c.tracking_prior_scale = 0.0;
  CHECK(refused_key(c) == "tracking_prior_scale");
  c = WindowConfig{};
  c.tracking_iterations = 0;
  CHECK(refused_key(c) == "tracking_iterations");
  // A too-small arena is refused at Init, never later.
  Arena tiny(memory.data(), 1024);
  st = est->Init(WindowConfig{}, synth::Config::DefaultCamera(), &tiny);
  CHECK(st.code() == StatusCode::kCapacityExceeded);
}

TEST_CASE("Memory budget of the board configuration (printed for docs/estimator.md)") {
  const std::size_t arena = SlidingWindowEstimator::ArenaBytes();
  const std::size_t object = sizeof(SlidingWindowEstimator);
  std::printf("estimator memory budget (kMaxKeyframes=%zu, kMaxLandmarks=%zu, kMaxFeatures=%zu): "
              "object %zu bytes (landmark pool, keyframes, track map) + arena %zu bytes "
              "(solver scratch, problem arrays, prior) = %zu bytes\n",
              kMaxKeyframes, kMaxLandmarks, kMaxFeatures, object, arena, object + arena);
  CHECK(object + arena < 16u * 1024u * 1024u);
}

namespace {

struct PriorConsistency {
  double nees_ratio = 0.0;     // mean NEES of the whole prior / mean rank (expect 1)
  double oldest_nees = 0.0;    // mean NEES of the oldest prior pose's 6-dof marginal (expect 6)
  double oldest_pos_nees = 0.0;  // ... of its position alone (expect 3)
  double oldest_sigma_last = 0.0;  // that position's sigma [m] at the last marginalization
  double mean_dx_t = 0.0, mean_dx_r = 0.0;  // prior poses from their linearization points
  int priors = 0;
};

// Consistency of the marginalization prior against ground truth. After every marginalization
// the prior is a Gaussian on the remaining keyframes (world frame, the first pose the gauge):
// mean -H^+ b in the tangent at the linearization points T0, error e_k = Log(T_gt,k T0_k^-1).
// Its NEES (e - mu)^T H (e - mu) has expectation rank(H) if the information is right (more:
// overconfident). H is singular where a keyframe got no information (the newest: the
// landmarks it sees are kept), so the oldest prior pose (window index 0, which every prior
// touches through the motion factor) is also checked alone: the 6x6 marginal of the prior
// restricted to the poses it touches. The estimator weights pixels with sigma_px, the
// generator's noise is noise_px: the information is scaled by (sigma_px / noise_px)^2.
PriorConsistency MeasurePriorConsistency(const WindowConfig& cfg, int seeds) {
  Rig rig(cfg);
  PriorConsistency out;
  double sum_nees = 0.0, sum_rank = 0.0, sum_tr = 0.0, sum_rot = 0.0;
  int n_dx = 0, n0 = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    synth::SequenceConfig sc;
    sc.frames = 500;
    sc.seed = static_cast<std::uint64_t>(seed);
    const synth::Sequence seq = synth::MakeSequence(sc);
    const double scale = (cfg.sigma_px / sc.noise_px) * (cfg.sigma_px / sc.noise_px);
    SlidingWindowEstimator& est = *rig.est;
    est.Reset(seq.T_wc[0]);
    std::uint64_t margs = 0;
    for (std::size_t f = 0; f < seq.frames.size(); ++f) {
      const FrameResult fr = est.ProcessFrame(seq.frames[f]);
      if (fr.keyframe) {
        for (std::uint32_t k = 0; k < est.prior_poses(); ++k) {
          const SE3 T = est.KeyframePose(est.prior_pose_index(k)).Inverse();
          const Vec6 dx = (T * est.prior_linearization_point(k).Inverse()).Log();
          sum_tr += dx.head<3>().norm();
          sum_rot += dx.tail<3>().norm();
          ++n_dx;
        }
      }
      if (est.health().marginalizations == margs) continue;
      margs = est.health().marginalizations;
      // The prior was made before this keyframe's solve; its H, b, T0 are not changed by it.
      const int n = 6 * static_cast<int>(est.prior_poses());
      if (n == 0) continue;
      Eigen::Map<const Eigen::MatrixXd> H(est.prior_H(), n, n);
      Eigen::Map<const Eigen::VectorXd> b(est.prior_b(), n);
      Eigen::VectorXd e(n);
      for (std::uint32_t k = 0; k < est.prior_poses(); ++k) {
        const std::uint32_t w = est.prior_pose_index(k);
        const SE3 T_gt_cw = seq.T_wc[static_cast<std::size_t>(est.KeyframeFrameIndex(w))].Inverse();
        e.segment<6>(6 * static_cast<int>(k)) = (T_gt_cw * est.prior_linearization_point(k).Inverse()).Log();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
      const double tol = 1e-9 * es.eigenvalues().cwiseAbs().maxCoeff();
      Eigen::VectorXd inv = es.eigenvalues();
      int rank = 0;
      for (int d = 0; d < n; ++d) {
        inv(d) = inv(d) > tol ? 1.0 / inv(d) : 0.0;
        rank += inv(d) > 0.0 ? 1 : 0;
      }
      const Eigen::MatrixXd Hpinv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
      const Eigen::VectorXd d = e + Hpinv * b;
      sum_nees += scale * d.dot(H * d);
      sum_rank += rank;
      ++out.priors;
      // The oldest pose's marginal over the touched poses.
      std::vector<int> touched;
      for (int k = 0; k < n / 6; ++k) {
        if (H.block<6, 6>(6 * k, 6 * k).trace() > 0.0) touched.push_back(k);
      }
      if (touched.empty() || touched[0] != 0) continue;
      const int nt = 6 * static_cast<int>(touched.size());
      Eigen::MatrixXd Ht(nt, nt);
      Eigen::VectorXd et(nt), bt(nt);
      for (int a = 0; a < nt / 6; ++a) {
        const int ta = touched[static_cast<std::size_t>(a)];
        bt.segment<6>(6 * a) = b.segment<6>(6 * ta);
        et.segment<6>(6 * a) = e.segment<6>(6 * ta);
        for (int c = 0; c < nt / 6; ++c) {
          Ht.block<6, 6>(6 * a, 6 * c) = H.block<6, 6>(6 * ta, 6 * touched[static_cast<std::size_t>(c)]);
        }
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> et_es(Ht);
      if (!(et_es.eigenvalues().minCoeff() > 1e-9 * et_es.eigenvalues().maxCoeff())) continue;
      const Eigen::MatrixXd Pt = et_es.eigenvectors() * et_es.eigenvalues().cwiseInverse().asDiagonal() *
                                 et_es.eigenvectors().transpose();
      const Eigen::VectorXd dt = et + Pt * bt;
      const Eigen::Matrix<double, 6, 6> P0 = Pt.block<6, 6>(0, 0) / scale;
      const Eigen::Matrix<double, 6, 1> d0 = dt.head<6>();
      out.oldest_nees += d0.dot(P0.inverse() * d0);
      out.oldest_pos_nees += d0.head<3>().dot(P0.block<3, 3>(0, 0).inverse() * d0.head<3>());
      out.oldest_sigma_last = std::sqrt(P0.block<3, 3>(0, 0).trace());
      ++n0;
    }
  }
  out.nees_ratio = sum_nees / sum_rank;
  out.oldest_nees /= std::max(n0, 1);
  out.oldest_pos_nees /= std::max(n0, 1);
  out.mean_dx_t = sum_tr / std::max(n_dx, 1);
  out.mean_dx_r = sum_rot / std::max(n_dx, 1);
  return out;
}

}  // namespace

// The prior's information is right: measured over seeds 1..3 (docs/estimator.md,
// "Consistency of the prior"): NEES / rank 0.92, oldest pose 6.38 (expect 6), position
// 2.70 (expect 3), with the leaving keyframes' views carried (the default).
TEST_CASE("GIVEN a marginalizing window on corridor runs WHEN its prior is compared with ground truth THEN its information is consistent") {
  const int seeds = static_cast<int>(test::Frames(3, 1, 1));
  const PriorConsistency c = MeasurePriorConsistency(Config(WindowMode::kMarginalize), seeds);
  std::printf("default: %d priors, NEES / rank %.3f, oldest pose NEES %.2f (expect 6), position %.2f (expect 3), "
              "its sigma at the end %.4f m; prior poses from their linearization points %.2e m, %.2e rad\n",
              c.priors, c.nees_ratio, c.oldest_nees, c.oldest_pos_nees, c.oldest_sigma_last, c.mean_dx_t,
              c.mean_dx_r);
  CHECK(c.priors > 40 * seeds);
  CHECK(c.nees_ratio > 0.5);
  CHECK(c.nees_ratio < 2.0);
  CHECK(c.oldest_nees > 3.0);
  CHECK(c.oldest_nees < 12.0);
  CHECK(c.oldest_pos_nees < 6.0);
  CHECK(c.oldest_sigma_last > 1e-3);  // the absolute information decays with distance, but stays
}


TEST_CASE("GIVEN a window with a prior WHEN its world is re-anchored THEN it goes on as the same estimate in the new frame") {
  synth::SequenceConfig sc;
  sc.frames = static_cast<int>(test::Frames(160, 100));
  const synth::Sequence seq = synth::MakeSequence(sc);
  const SE3 G(SO3::Exp(Vec3(0.3, -0.2, 1.1)), Vec3(4.0, -2.5, 0.7));
  for (const WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    INFO("mode " << static_cast<int>(mode));
    Rig a(Config(mode)), b(Config(mode));
    a.est->Reset(seq.T_wc[0]);
    b.est->Reset(seq.T_wc[0]);
    double max_dt = 0.0, max_dr = 0.0;
    const std::size_t at = seq.frames.size() / 2;
    for (std::size_t f = 0; f < seq.frames.size(); ++f) {
      if (f == at) {
        if (mode == WindowMode::kMarginalize) REQUIRE(b.est->prior_poses() > 0);
        // A bad transform is refused and changes nothing: b stays bit-identical to a.
        const SE3 bad(G.rotation(), Vec3(4.0, std::numeric_limits<double>::quiet_NaN(), 0.7));
        CHECK(b.est->Reanchor(bad).code() == StatusCode::kInvalidArgument);
        CHECK(b.est->health().reanchors == 0);
        REQUIRE(b.est->num_keyframes() == a.est->num_keyframes());
        for (std::uint32_t k = 0; k < a.est->num_keyframes(); ++k) {
          CHECK(b.est->KeyframePose(k).Matrix() == a.est->KeyframePose(k).Matrix());
        }
        REQUIRE_OK(b.est->Reanchor(G));
        CHECK(b.est->health().reanchors == 1);
      }
      const FrameResult ra = a.est->ProcessFrame(seq.frames[f]);
      const FrameResult rb = b.est->ProcessFrame(seq.frames[f]);
      const SE3 expected = f >= at ? G * ra.T_wc : ra.T_wc;
      const SE3 d = expected.Inverse() * rb.T_wc;
      if (f < at) REQUIRE(d.translation().norm() == 0.0);
      max_dt = std::max(max_dt, d.translation().norm());
      max_dr = std::max(max_dr, d.rotation().Log().norm());
    }
    // Only rounding and the solver's iteration path differ (its damping is not rotation
    // invariant): 2.8e-6 m and 1.0e-6 rad over 160 frames. Leaving the prior's linearization points in
    // the old frame puts the marginalizing window 10 m off; the motion model, 171 m.
    INFO("max difference after re-anchoring: " << max_dt << " m, " << max_dr << " rad");
    CHECK(max_dt < 2e-5);
    CHECK(max_dr < 1e-5);
    CHECK(a.est->health().keyframes == b.est->health().keyframes);
  }
}
