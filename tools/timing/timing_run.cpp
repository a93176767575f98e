// swba_timing's engine (see timing_run.hpp and docs/timing_budget.md).
#include "timing_run.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <ctime>
#include <sys/resource.h>

#include "estimator/ba/marginalization.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/ransac.hpp"
#include "estimator/window/pose_tracker.hpp"
#include "estimator/window/sliding_window.hpp"
#include "kernels.hpp"
#include "op_model.hpp"
#include "sequence.hpp"
#include "synthetic_ba.hpp"
#include "test_frontend_synthetic.hpp"

namespace swba::timing {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t SteadyNs() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}
// CPU time of this thread: excludes the time other processes hold the core. On a shared
// host the wall-clock maximum is the longest preemption, not the code (measured: a 0.07 ms
// pyramid stage with a 16 ms wall-clock max); on the board the core is the estimator's.
std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
bool g_wall_clock = false;
std::int64_t CpuNow() noexcept { return ThreadCpuNs(); }

// Context switches of this thread so far (voluntary + involuntary).
long Switches() noexcept {
  rusage ru{};
  getrusage(RUSAGE_THREAD, &ru);
  return ru.ru_nvcsw + ru.ru_nivcsw;
}

// Both clocks and the switch count at one instant.
struct Mark {
  std::int64_t cpu = 0, wall = 0;
  long sw = 0;
};
Mark MarkNow() noexcept { return Mark{ThreadCpuNs(), SteadyNs(), Switches()}; }
// Adds the interval [a, b] to a stage.
void AddSample(StageResult* s, const Mark& a, const Mark& b, int work_id) {
  s->Add(static_cast<double>(b.cpu - a.cpu) * 1e-6, static_cast<double>(b.wall - a.wall) * 1e-6, b.sw != a.sw, work_id);
}

// The front-end's clock hook: records both clocks at each of its stage boundaries (eight
// calls per frame, t0..t7) and returns the CPU time.
Mark g_marks[16];
int g_num_marks = 0;
std::int64_t FrontendHook() noexcept {
  const Mark m = MarkNow();
  g_marks[g_num_marks & 15] = m;
  ++g_num_marks;
  return m.cpu;
}

volatile double g_sink = 0.0;  // keeps the calibration kernels from being optimised away

// Runs a kernel repetition and records its cost per unit.
template <typename F>
void Rep(KernelResult* k, F&& f) {
  const KernelRep r = f();
  if (r.units > 0) k->ns_per_unit.push_back(r.ns / r.units);
}
void SummarizeKernel(KernelResult* k) {
  std::vector<double> v = k->ns_per_unit;
  k->reps = static_cast<int>(v.size());
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  k->median = v[v.size() / 2];
  k->upper = v[(v.size() * 3) / 4];
  k->worst = v.back();
}
// Median rate [units/s] of a reference kernel run `reps` times back to back.
template <typename F>
double MedianRate(int reps, F&& f) {
  std::vector<double> rates;
  for (int r = 0; r < reps; ++r) {
    const KernelRep k = f();
    if (k.ns > 0) rates.push_back(k.units / (k.ns * 1e-9));
  }
  std::sort(rates.begin(), rates.end());
  return rates.empty() ? 0.0 : rates[rates.size() / 2];
}

// ---- statistics -------------------------------------------------------------------------

void Summarize(StageResult* s) {
  std::vector<double> v = s->ms;
  std::sort(v.begin(), v.end());
  if (v.empty()) return;
  const auto at = [&](double q) {
    const std::size_t n = v.size();
    std::size_t k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
    k = k == 0 ? 0 : k - 1;
    return v[std::min(k, n - 1)];
  };
  s->p50_ms = at(0.5);
  s->p999_ms = at(0.999);
  s->max_ms = v.back();
  std::vector<double> w = s->wall_ms;
  std::sort(w.begin(), w.end());
  if (!w.empty()) {
    const std::size_t n = w.size();
    const auto wat = [&](double q) {
      std::size_t k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
      k = k == 0 ? 0 : k - 1;
      return w[std::min(k, n - 1)];
    };
    s->wall_p50_ms = wat(0.5);
    s->wall_p999_ms = wat(0.999);
    s->wall_max_ms = w.back();
  }
  {
    int classes = 0;
    for (int id : s->work) classes = std::max(classes, id + 1);
    s->worst_ms = 0;
    s->repeats_min = 0;
    int nonempty = 0;
    for (int c = 0; c < classes; ++c) {
      std::vector<double> rep;
      for (std::size_t i = 0; i < s->ms.size(); ++i) {
        if (s->work[i] == c) rep.push_back(s->ms[i]);
      }
      if (rep.empty()) continue;
      ++nonempty;
      std::sort(rep.begin(), rep.end());
      const double med = rep[(rep.size() - 1) / 2];  // the lower median: with 2 repeats, the smaller
      s->worst_ms = std::max(s->worst_ms, med);
      s->repeats_min = s->repeats_min == 0 ? static_cast<int>(rep.size())
                                           : std::min(s->repeats_min, static_cast<int>(rep.size()));
    }
    s->work_classes = nonempty;
  }
  s->clean_max_ms = 0;
  s->switched_samples = 0;
  for (std::size_t i = 0; i < s->ms.size(); ++i) {
    if (i < s->switched.size() && s->switched[i]) {
      ++s->switched_samples;
    } else {
      s->clean_max_ms = std::max(s->clean_max_ms, s->ms[i]);
    }
  }
}

// ---- front-end --------------------------------------------------------------------------

constexpr int kWidth = 752, kHeight = 480;
constexpr int kDisparityPx = 24;  // constant disparity of the synthetic pair [px]
constexpr int kJumpX = 64, kJumpY = 16;  // image jump between consecutive frames [px]

// A texture that keeps every stage on its long path: random 2x2 blocks (FAST's early
// rejections rarely fire, so nearly every pixel takes the full 16-pixel test) plus a
// little per-pixel noise; the right image is the same texture shifted by the disparity
// (every ZNCC search succeeds and runs its left-right search too).
struct Texture {
  int w = 0, h = 0;
  std::vector<std::uint8_t> px;
  Texture(int width, int height, std::uint64_t seed) : w(width), h(height) {
    px.resize(static_cast<std::size_t>(w * h));
    std::mt19937_64 rng(seed);
    std::vector<int> blocks(static_cast<std::size_t>((w / 2 + 1) * (h / 2 + 1)));
    for (int& b : blocks) b = static_cast<int>(rng() % 256);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int b = blocks[static_cast<std::size_t>((y / 2) * (w / 2 + 1) + x / 2)];
        const int n = static_cast<int>(rng() % 33) - 16;
        px[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(std::clamp(b + n, 0, 255));
      }
    }
  }
  ImageView Crop(int x0, int y0) const {
    return ImageView{px.data() + static_cast<std::ptrdiff_t>(y0 * w + x0), kWidth, kHeight, w};
  }
};

// The capacities of the front-end as the tool configures it (FrontendConfig defaults,
// lk.epsilon_px = 0), for the bound.
FrontendCapacity FrontendBoundCapacity(const frontend::FrontendConfig& cfg) {
  FrontendCapacity c;
  c.width = kWidth;
  c.height = kHeight;
  c.levels = cfg.pyramid_levels;
  c.remap = true;
  c.cell_px = cfg.grid_cell_px;
  c.features = static_cast<double>(kMaxFeatures);
  c.lk_calls_per_track = 5;
  c.max_disparity = cfg.stereo.max_disparity_px;
  return c;
}

// StereoFrontend::TrackPrevious' search radius and stride of the rescue (same formulas).
void RescueSearch(const frontend::FrontendConfig& cfg, int* r, int* stride, int* top_w, int* top_h) {
  const int top = cfg.pyramid_levels - 1, scale = 1 << top;
  *top_w = kWidth >> top;
  *top_h = kHeight >> top;
  *r = std::clamp(std::min((cfg.rescue_max_shift_px + scale - 1) / scale, (std::min(*top_w, *top_h) - 8) / 4), 1,
                  frontend::kMaxGlobalShift);
  *stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(*top_w * *top_h) / 3000.0)));
}

struct FrontendSeries {
  StageResult rectify, pyramid, track, detect, match, reject, total;
  double tracked_max = 0, detected_max = 0, stereo_max = 0, output_max = 0;
  std::uint64_t rescue_runs = 0, rescue_recovered = 0, lk_diverged = 0, fb_rejected = 0;
  KernelResult remap, pyr, fast, lk, shift, zncc, ransac;
};

frontend::FrontendConfig ToolFrontendConfig() {
  frontend::FrontendConfig cfg;
  cfg.now_ns = &FrontendHook;
  cfg.lk.epsilon_px = 0.0f;  // every LK level runs to the iteration cap
  return cfg;
}

// The driver. Cycles of 8 frames, alternately through an instance with a rectified
// calibration and one with the raw EuRoC calibration (remap rectification of both images):
//   - frame 0 of a cycle: Reset, so every cell is searched (all pixels through FAST) and
//     300 new features are matched over the full disparity range with the left-right search;
//   - frames 1..7: the image jumps by (64, 16) px, alternating in sign. The motion prior
//     predicts the previous jump (128 px wrong) and the zero-motion retry is 64 px off (LK at
//     4 levels converges from about 24 px): both diverge after every level's 10 iterations;
//     more than a quarter fail, so the rescue's global-shift search runs and the retry from
//     the shift tracks them (forward and backward). 4 of the 5 possible LK calls per track.
//   - frame 4 shows an unrelated scene and frame 5 the first one again: total losses, where
//     the tracking work of every track is followed by a full detection and full-range
//     matching in the same frame (the frame-total worst case).
// Between frames, one repetition of each front-end kernel (kernels.hpp), so the per-unit
// costs are measured under the same load as the stages.
void RunFrontend(const RunOptions& o, FrontendSeries* fs, std::vector<std::string>* notes) {
  const Texture tex(kWidth + kJumpX + kDisparityPx + 16, kHeight + kJumpY + 16, 5);
  const Texture other(kWidth + kJumpX + kDisparityPx + 16, kHeight + kJumpY + 16, 6);  // unrelated
  const frontend::FrontendConfig cfg = ToolFrontendConfig();
  frontend::StereoFrontend fe_rect, fe_raw;
  const Status s1 = fe_rect.Init(test::RectifiedCalibration(kWidth, kHeight, 458.0, 0.11), cfg);
  const Status s2 = fe_raw.Init(test::RawCalibration(), cfg);
  if (!s1.ok() || !s2.ok()) {
    notes->push_back(std::string("front-end Init failed: ") + (s1.ok() ? s2 : s1).ToText().c_str);
    return;
  }
  int r = 0, stride = 0, top_w = 0, top_h = 0;
  RescueSearch(cfg, &r, &stride, &top_w, &top_h);
  FrontendKernels kern;
  const Status sk = kern.Init(test::RawCalibration(), cfg, kWidth, kHeight);
  if (!sk.ok()) notes->push_back(std::string("kernel Init failed: ") + sk.ToText().c_str);
  fs->remap = {"k_remap", "px", {}, 0, 0, 0};
  fs->pyr = {"k_pyramid", "px", {}, 0, 0, 0};
  fs->fast = {"k_fast", "px", {}, 0, 0, 0};
  fs->lk = {"k_lk", "call", {}, 0, 0, 0};
  fs->shift = {"k_shift", "sample", {}, 0, 0, 0};
  fs->zncc = {"k_match", "match", {}, 0, 0, 0};
  fs->ransac = {"k_ransac150", "flop", {}, 0, 0, 0, 0};
  // RANSAC calibration: RansacRigid itself on 150 pairs (10% outliers), FLOPs from the op model.
  const StereoPinhole rcam = synth::Config::DefaultCamera();
  StaticVector<frontend::PointPair, kMaxFeatures> rpairs;
  std::vector<Vec3> rdst;
  {
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const SE3 T = SE3::Exp((Vec6() << 0.05, -0.02, 0.1, 0.01, 0.02, -0.01).finished());
    for (std::size_t i = 0; i < kMaxFeatures / 2; ++i) {
      const double z = 2.0 + 10.0 * uni(rng);
      const Vec3 p((uni(rng) - 0.5) * z, (uni(rng) - 0.5) * 0.6 * z, z);
      Vec3 q = T * p;
      if (i % 10 == 0) q += Vec3(0.3, -0.2, 0.5);  // outliers
      Vec3 uvu;
      (void)rcam.Project(q, &uvu);
      frontend::PointPair pp;
      pp.p_prev = p;
      pp.uvu_cur = uvu;
      (void)rpairs.push_back(pp);
      rdst.push_back(q);
    }
  }
  bool rinlier[kMaxFeatures];
  // Each repetition does the work of the stage at its capacity (the same duration, so the
  // same exposure to interference per repetition as per stage sample).
  const int lk_calls = static_cast<int>(TrackCalls(FrontendBoundCapacity(cfg)));
  FrameObservations out;
  const int frames = o.frontend_frames;
  for (int k = 0; k < frames; ++k) {
    const int cycle = k / 8, in_cycle = k % 8;
    const bool odd = (k % 2) == 1;
    const int x0 = 8 + (odd ? kJumpX : 0), y0 = 8 + (odd ? kJumpY : 0);
    // Frame 4 of a cycle shows an unrelated scene (a total loss: every track diverges after
    // its full LK work, the rescue finds no shift, every cell is searched again and 300 new
    // features are matched over the full range); frame 5 returns (the same again).
    const Texture& scene = in_cycle == 4 ? other : tex;
    const ImageView left = scene.Crop(x0, y0), right = scene.Crop(x0 + kDisparityPx, y0);
    frontend::StereoFrontend* fe = (cycle % 2 == 1) ? &fe_raw : &fe_rect;
    if (in_cycle == 0) fe->Reset();
    g_num_marks = 0;
    const Status st = fe->ProcessFrame(left, right, static_cast<std::int64_t>(k) * 50000000, &out);
    if (!st.ok()) {
      notes->push_back(std::string("front-end frame failed: ") + st.ToText().c_str);
      continue;
    }
    if (g_num_marks == 8) {
      const Mark* m = g_marks;
      // The same work repeats every second cycle: instance and position in the cycle.
      const int work = (cycle % 2) * 8 + in_cycle;
      AddSample(&fs->rectify, m[0], m[1], work);
      AddSample(&fs->pyramid, m[1], m[2], work);
      AddSample(&fs->track, m[2], m[3], work);
      AddSample(&fs->detect, m[3], m[4], work);
      AddSample(&fs->match, m[4], m[5], work);
      AddSample(&fs->reject, m[5], m[6], work);
      AddSample(&fs->total, m[0], m[7], work);
    } else {
      notes->push_back("front-end: unexpected number of clock reads per frame");
    }
    const frontend::FrameStats& last = fe->health().last;
    fs->tracked_max = std::max(fs->tracked_max, static_cast<double>(last.tracked));
    fs->detected_max = std::max(fs->detected_max, static_cast<double>(last.detected));
    fs->stereo_max = std::max(fs->stereo_max, static_cast<double>(last.stereo));
    fs->output_max = std::max(fs->output_max, static_cast<double>(last.output));
    // One repetition of each kernel every other frame (CPU time, like the stages).
    if (k % 2 == 1 && !o.quick) continue;
    Rep(&fs->remap, [&] { return kern.Remap(&CpuNow); });
    Rep(&fs->pyr, [&] { return kern.Pyramid(&CpuNow); });
    Rep(&fs->fast, [&] { return kern.Fast(&CpuNow); });
    Rep(&fs->lk, [&] { return kern.Lk(&CpuNow, lk_calls); });
    Rep(&fs->shift, [&] { return kern.Shift(&CpuNow); });
    Rep(&fs->zncc, [&] { return kern.Match(&CpuNow, static_cast<int>(kMaxFeatures)); });
    Rep(&fs->ransac, [&] {  // two half-size runs: about one stage sample's duration
      KernelRep kr;
      for (int h = 0; h < 2; ++h) {
        const std::int64_t c0 = CpuNow();
        const frontend::RansacResult rr =
            frontend::RansacRigid(rcam, rpairs, rdst.data(), 2.0, static_cast<std::uint32_t>(k * 2 + h + 1), rinlier);
        const std::int64_t c1 = CpuNow();
        g_sink = g_sink + rr.inliers;
        kr.ns += static_cast<double>(c1 - c0);
        kr.units += RejectFlops(static_cast<double>(rpairs.size()), 0);
      }
      return kr;
    });
  }
  for (const frontend::StereoFrontend* fe : {&fe_rect, &fe_raw}) {
    fs->rescue_runs += fe->health().totals.rescue_runs;
    fs->rescue_recovered += fe->health().totals.rescue_recovered;
    fs->lk_diverged += fe->health().totals.lk_diverged;
    fs->fb_rejected += fe->health().totals.fb_rejected;
  }
}

// ---- pose-only tracking -----------------------------------------------------------------

struct TrackingCase {
  std::vector<TrackingObservation> obs;
  SE3 T_true, T_pred, T_start;
};

TrackingCase MakeTrackingCase(std::mt19937_64& rng, const StereoPinhole& cam) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  TrackingCase c;
  Vec6 xi;
  for (int k = 0; k < 6; ++k) xi(k) = 0.3 * gauss(rng);
  c.T_true = SE3::Exp(xi);  // T_cw
  const SE3 T_wc = c.T_true.Inverse();
  for (std::size_t i = 0; i < kMaxFeatures; ++i) {
    const double z = 2.0 + 13.0 * uni(rng);
    const double u = 10.0 + uni(rng) * (cam.width - 20.0), v = 10.0 + uni(rng) * (cam.height - 20.0);
    const Vec3 p_c((u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z);
    TrackingObservation t;
    t.X = T_wc * p_c;
    Vec3 uvu;
    (void)cam.Project(p_c, &uvu);
    for (int k = 0; k < 3; ++k) uvu(k) += 0.5 * gauss(rng);
    if (uni(rng) < 0.05) uvu += Vec3(20.0, -15.0, 20.0);  // outliers for the robust loss
    t.z = uvu;
    t.stereo = true;
    c.obs.push_back(t);
  }
  Vec6 d;
  for (int k = 0; k < 3; ++k) d(k) = 0.08 * gauss(rng);
  for (int k = 3; k < 6; ++k) d(k) = 0.03 * gauss(rng);
  c.T_pred = SE3::Exp(d) * c.T_true;
  c.T_start = c.T_pred;
  return c;
}

// ---- window BA --------------------------------------------------------------------------

struct BaCase {
  synth::Problem p;
  std::vector<SE3> poses0;
  std::vector<Vec3> landmarks0;
  std::vector<std::uint32_t> prior_index;
  std::vector<SE3> prior_T0;
  std::vector<double> prior_H, prior_b;
  BaProblem view;
  BaShape shape;
};

// The window at its worst for the Schur complement: 10 keyframes (the oldest the gauge),
// 300 landmarks each seen by every keyframe (3000 observations: the frame capacity times
// the window, the most 6x6 block pairs), motion and odometry factors between every
// consecutive pair, and a dense prior over the nine free keyframes.
void MakeBaCase(std::uint64_t seed, BaCase* c, int landmarks = static_cast<int>(kMaxFeatures)) {
  synth::Config cfg;
  cfg.num_poses = static_cast<int>(kMaxKeyframes);
  cfg.num_landmarks = landmarks;
  cfg.min_track = cfg.max_track = static_cast<int>(kMaxKeyframes);
  cfg.spacing_m = 0.05;
  cfg.min_depth_m = 4.0;
  cfg.seed = seed;
  c->p = synth::Make(cfg);
  std::mt19937_64 rng(seed * 31 + 1);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const std::size_t n = c->p.poses.size();
  for (std::size_t k = 1; k < n; ++k) {
    for (int rep = 0; rep < 2; ++rep) {  // motion model and odometry
      RelativePoseFactor f;
      f.a = static_cast<std::uint32_t>(k - 1);
      f.b = static_cast<std::uint32_t>(k);
      Vec6 d;
      for (int i = 0; i < 6; ++i) d(i) = 0.005 * gauss(rng);
      f.T_ab = SE3::Exp(d) * (c->p.poses_gt[k - 1] * c->p.poses_gt[k].Inverse());
      f.sqrt_info = SqrtInfoFromSigmas(0.05, 0.05);
      c->p.relative.push_back(f);
    }
  }
  const int np = static_cast<int>(n) - 1, dim = 6 * np;
  Eigen::MatrixXd A(dim + 12, dim);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = gauss(rng);
  const Eigen::MatrixXd H = 10.0 * (A.transpose() * A);
  c->prior_H.assign(H.data(), H.data() + H.size());
  c->prior_b.assign(static_cast<std::size_t>(dim), 0.0);
  for (double& b : c->prior_b) b = 0.1 * gauss(rng);
  for (int k = 0; k < np; ++k) {
    c->prior_index.push_back(static_cast<std::uint32_t>(k + 1));
    c->prior_T0.push_back(c->p.poses_gt[static_cast<std::size_t>(k + 1)]);
  }
  c->poses0 = c->p.poses;
  c->landmarks0 = c->p.landmarks;
  c->view = c->p.View();
  c->view.sigma_px = 0.5;
  c->view.loss = RobustLoss{LossType::kHuber, 1.0};
  c->view.prior.num_poses = static_cast<std::uint32_t>(np);
  c->view.prior.pose_index = c->prior_index.data();
  c->view.prior.linearization_point = c->prior_T0.data();
  c->view.prior.H = c->prior_H.data();
  c->view.prior.b = c->prior_b.data();
  // Its shape for the op model.
  BaShape& s = c->shape;
  s.poses = static_cast<double>(n);
  s.free_poses = static_cast<double>(n - 1);
  s.landmarks = static_cast<double>(c->p.landmarks.size());
  s.observations = static_cast<double>(c->p.observations.size());
  s.relative = static_cast<double>(c->p.relative.size());
  s.prior_poses = np;
  for (std::size_t j = 0; j + 1 < c->p.landmark_begin.size(); ++j) {
    double k = 0;
    for (std::uint32_t a = c->p.landmark_begin[j]; a < c->p.landmark_begin[j + 1]; ++a) {
      k += c->p.fixed[c->p.observations[a].pose] == 0 ? 1.0 : 0.0;
    }
    s.free_observations += k;
    s.pairs += k * (k - 1) / 2;
  }
}

BaShape BaBoundShape() {
  BaShape s;
  s.poses = kMaxKeyframes;
  s.free_poses = kMaxKeyframes - 1;
  s.landmarks = kMaxLandmarks;
  // A keyframe attaches at most one frame's observations: O <= K * kMaxFeatures.
  s.observations = static_cast<double>(kMaxKeyframes * kMaxFeatures);
  s.free_observations = static_cast<double>((kMaxKeyframes - 1) * kMaxFeatures);
  // sum_j k_j (k_j - 1) / 2 with sum_j k_j = O_f and k_j <= N_f is largest when every
  // landmark is seen by every free keyframe: O_f (N_f - 1) / 2.
  s.pairs = s.free_observations * (s.free_poses - 1) / 2;
  s.relative = 2.0 * (kMaxKeyframes - 1);  // motion model + odometry per consecutive pair
  s.prior_poses = kMaxKeyframes - 1;
  s.iterations = 10;  // WindowConfig::window_solver.max_iterations (the cap)
  s.accepted = 10;    // every step accepted: each one relinearizes (the costlier case)
  return s;
}

TrackShape TrackBoundShape() {
  TrackShape t;
  t.observations = kMaxFeatures;
  t.iterations = 10;  // WindowConfig::tracking_iterations
  // Initial cost (twice when the start is invalid), up to 8 attempts per iteration, the gate.
  t.cost_evals = 2 + 8 * 10 + 1;
  return t;
}

KeyframeShape KeyframeBoundShape() {
  KeyframeShape k;
  k.features = kMaxFeatures;
  k.pool = kMaxLandmarks;
  k.window_obs = static_cast<double>(kMaxKeyframes * kMaxFeatures);
  // Folded with keyframe 0: at most the landmarks it sees (kMaxFeatures), each with at
  // most K - 1 observations (one the newest keyframe does not have, or it would be kept).
  const double m = kMaxKeyframes - 1;
  k.folded_obs = static_cast<double>(kMaxFeatures) * m;
  k.folded_pairs = static_cast<double>(kMaxFeatures) * m * m;
  k.new_landmarks = kMaxFeatures;
  k.keyframes = kMaxKeyframes;
  return k;
}


std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}

}  // namespace

bool LoadTarget(const std::string& path, Target* t, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = "cannot open target file " + path;
    return false;
  }
  Target r;
  r.source = path;
  std::string line;
  int n = 0;
  bool have_flops = false;
  while (std::getline(in, line)) {
    ++n;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string key, value;
    if (!(ls >> key)) continue;
    if (!(ls >> value)) {
      *error = path + ":" + std::to_string(n) + ": key without value: " + key;
      return false;
    }
    const auto number = [&](double* out) {
      if (value == "measured") {
        *out = 0.0;
        return true;
      }
      char* end = nullptr;
      *out = std::strtod(value.c_str(), &end);
      return end != nullptr && *end == '\0' && *out >= 0.0;
    };
    bool ok = true;
    if (key == "name") {
      r.name = value;
    } else if (key == "clock_hz") {
      ok = number(&r.clock_hz);
    } else if (key == "flops_per_s") {
      ok = number(&r.flops_per_s);
      have_flops = true;
    } else if (key == "pixel_ops_per_s") {
      ok = number(&r.pixel_ops_per_s);
    } else if (key == "mem_bytes_per_s") {
      ok = number(&r.mem_bytes_per_s);
    } else {
      *error = path + ":" + std::to_string(n) + ": unknown key " + key;
      return false;
    }
    if (!ok) {
      *error = path + ":" + std::to_string(n) + ": bad number for " + key + ": " + value;
      return false;
    }
  }
  if (!have_flops) {
    *error = path + ": missing flops_per_s";
    return false;
  }
  *t = r;
  return true;
}

Report Run(const RunOptions& o) {
  g_wall_clock = o.wall_clock;
  Report rep;
  rep.clock = o.wall_clock ? "wall clock (steady_clock)" : "thread CPU time (CLOCK_THREAD_CPUTIME_ID)";
  rep.budget_ms = o.budget_ms;
  rep.rate_hz = o.rate_hz;
  rep.emulated = o.emulated;
  const auto log = [&](const char* what) {
    if (o.verbose) std::fprintf(stderr, "swba_timing: %s\n", what);
  };

  // Reference rates of this machine (the target files' units), medians of back-to-back runs.
  log("measuring this machine's reference rates");
  const int cal_reps = o.quick ? 5 : 41;
  std::vector<std::uint8_t> copy_a, copy_b;
  rep.host_flops_per_s = MedianRate(cal_reps, [] { return CholeskyRef(&CpuNow); });
  rep.host_pixel_ops_per_s = MedianRate(cal_reps, [] { return CorrelationRef(&CpuNow, 300); });
  rep.host_mem_bytes_per_s = MedianRate(cal_reps, [&] { return CopyRef(&CpuNow, &copy_a, &copy_b); });
  rep.target = o.target;
  if (rep.target.flops_per_s <= 0) rep.target.flops_per_s = rep.host_flops_per_s;
  if (rep.target.pixel_ops_per_s <= 0) rep.target.pixel_ops_per_s = rep.host_pixel_ops_per_s;
  if (rep.target.mem_bytes_per_s <= 0) rep.target.mem_bytes_per_s = rep.host_mem_bytes_per_s;
  const auto target_factor = [&](const std::string& kind) {
    if (kind == "f64") return rep.host_flops_per_s / rep.target.flops_per_s;
    if (kind == "mem") return rep.host_mem_bytes_per_s / rep.target.mem_bytes_per_s;
    return rep.host_pixel_ops_per_s / rep.target.pixel_ops_per_s;
  };
  // The f64 kernel interleaved with the estimator's samples: worst cost per FLOP.
  // Two repetition sizes: 20 factorizations (~ a tracking solve or a marginalization) and
  // 300 (~ a window solve or a keyframe frame).
  KernelResult chol{"k_chol54x20", "flop", {}, 0, 0, 0};
  KernelResult chol_big{"k_chol54x300", "flop", {}, 0, 0, 0};
  // The estimator stages' own code on smaller shapes (FLOPs from op_model.hpp): the bound
  // extrapolates the cost per FLOP to the capacities through the op model.
  KernelResult trk_cal{"k_track150", "flop", {}, 0, 0, 0};
  KernelResult ba_cal{"k_ba10x150", "flop", {}, 0, 0, 0};
  KernelResult marg_cal{"k_marg48", "flop", {}, 0, 0, 0};

  // 1. Front-end.
  log("front-end");
  FrontendSeries fs;
  RunFrontend(o, &fs, &rep.notes);
  for (KernelResult* k : {&fs.remap, &fs.pyr, &fs.fast, &fs.lk, &fs.shift, &fs.zncc, &fs.ransac}) SummarizeKernel(k);

  // 2. Pose-only tracking, 300 observations.
  log("pose-only tracking");
  StageResult tracking;
  tracking.name = "tracking";
  tracking.unit = "flop";
  {
    const StereoPinhole cam = synth::Config::DefaultCamera();
    std::mt19937_64 rng(21);
    std::vector<TrackingCase> cases;
    for (int i = 0; i < 32; ++i) cases.push_back(MakeTrackingCase(rng, cam));
    PoseTrackerOptions po;
    po.max_iterations = 10;
    po.sigma_px = 0.5;
    const Mat6 L = SqrtInfoFromSigmas(0.5 * 0.05, 0.5 * 0.05);
    const std::uint32_t kHalf = static_cast<std::uint32_t>(kMaxFeatures / 2);
    int it_max = 0;
    for (int k = 0; k < o.tracking_solves; ++k) {
      TrackingCase& c = cases[static_cast<std::size_t>(k) % cases.size()];
      SE3 T = c.T_start;
      const Mark m0 = MarkNow();
      const PoseTrackerResult r =
          TrackPose(cam, c.obs.data(), static_cast<std::uint32_t>(c.obs.size()), c.T_pred, L, po, &T);
      AddSample(&tracking, m0, MarkNow(), k % static_cast<int>(cases.size()));
      if (k % 8 == 0) Rep(&chol, [&] { return CholeskyRef(&CpuNow); });
      // Calibration: the same solver on half the observations of another case; its FLOPs
      // counted with the lower count (accepted attempts only), so the cost per FLOP is
      // over- rather than underestimated.
      Rep(&trk_cal, [&] {
        // Two half-size solves per repetition: about one stage sample's duration, so the
        // same exposure to interference per repetition as per sample.
        KernelRep kr;
        for (int h = 0; h < 2; ++h) {
          TrackingCase& cc = cases[static_cast<std::size_t>(k + 7 + h) % cases.size()];
          SE3 Tc = cc.T_start;
          const std::int64_t c0 = CpuNow();
          const PoseTrackerResult rc = TrackPose(cam, cc.obs.data(), kHalf, cc.T_pred, L, po, &Tc);
          const std::int64_t c1 = CpuNow();
          TrackShape cs;
          cs.observations = kHalf;
          cs.iterations = std::min(10.0, rc.iterations + 1.0);
          cs.cost_evals = 2.0 + rc.iterations;
          kr.ns += static_cast<double>(c1 - c0);
          kr.units += TrackFlops(cs);
        }
        return kr;
      });
      it_max = std::max(it_max, r.iterations);
      TrackShape ts;
      ts.observations = static_cast<double>(c.obs.size());
      ts.iterations = std::min(10.0, r.iterations + 1.0);
      ts.cost_evals = 2.0 + r.iterations;  // the attempts that were accepted (a lower count)
      tracking.case_ops_max = std::max(tracking.case_ops_max, TrackFlops(ts));
    }
    char b[160];
    std::snprintf(b, sizeof(b), "tracking: 300 observations, at most %d accepted LM iterations of 10", it_max);
    rep.notes.push_back(b);
  }
  tracking.bound_ops = TrackFlops(TrackBoundShape());

  // 3. Window BA, iteration cap.
  log("window bundle adjustment");
  StageResult ba;
  ba.name = "window_ba";
  ba.unit = "flop";
  {
    SolverCapacity cap;
    cap.max_poses = kMaxKeyframes;
    cap.max_landmarks = kMaxLandmarks;
    cap.max_observations = static_cast<std::uint32_t>(SlidingWindowEstimator::kMaxObservations);
    cap.max_relative = 2 * kMaxKeyframes;
    std::vector<unsigned char> mem(BaSolver::BytesNeeded(cap));
    Arena arena(mem.data(), mem.size());
    BaSolver solver;
    const Status st = solver.Init(cap, &arena);
    if (!st.ok()) rep.notes.push_back(std::string("BaSolver::Init: ") + st.ToText().c_str);
    std::vector<BaCase> cases(o.quick ? 2 : 8);
    for (std::size_t i = 0; i < cases.size(); ++i) MakeBaCase(100 + i, &cases[i]);
    std::vector<BaCase> cal(2);  // 150 landmarks x 10 keyframes: the calibration shape
    for (std::size_t i = 0; i < cal.size(); ++i) MakeBaCase(200 + i, &cal[i], static_cast<int>(kMaxFeatures / 2));
    SolverOptions so;
    so.max_iterations = 10;
    so.gradient_tolerance = 0.0;  // no early termination: the cap is the worst case
    so.step_tolerance = 0.0;
    so.cost_tolerance = 0.0;
    int capped = 0, obs_max = 0, lm_max = 0;
    double pairs_max = 0;
    for (int k = 0; k < o.ba_solves && st.ok(); ++k) {
      BaCase& c = cases[static_cast<std::size_t>(k) % cases.size()];
      std::copy(c.poses0.begin(), c.poses0.end(), c.p.poses.begin());
      std::copy(c.landmarks0.begin(), c.landmarks0.end(), c.p.landmarks.begin());
      const Mark m0 = MarkNow();
      const SolverSummary sum = solver.Solve(&c.view, so);
      AddSample(&ba, m0, MarkNow(), k % static_cast<int>(cases.size()));
      Rep(&chol_big, [&] { return CholeskyRef(&CpuNow, 300); });
      Rep(&ba_cal, [&] {
        KernelRep kr;  // two half-size solves: about one stage sample's duration
        for (std::size_t h = 0; h < cal.size(); ++h) {
          BaCase& cc = cal[h];
          std::copy(cc.poses0.begin(), cc.poses0.end(), cc.p.poses.begin());
          std::copy(cc.landmarks0.begin(), cc.landmarks0.end(), cc.p.landmarks.begin());
          const std::int64_t c0 = CpuNow();
          const SolverSummary cs = solver.Solve(&cc.view, so);
          const std::int64_t c1 = CpuNow();
          BaShape sh = cc.shape;
          sh.iterations = cs.iterations;
          sh.accepted = cs.accepted;
          kr.ns += static_cast<double>(c1 - c0);
          kr.units += SolveFlops(sh);
        }
        return kr;
      });
      capped += sum.termination == Termination::kIterationCap ? 1 : 0;
      BaShape s = c.shape;
      s.iterations = sum.iterations;
      s.accepted = sum.accepted;
      ba.case_ops_max = std::max(ba.case_ops_max, SolveFlops(s));
      obs_max = std::max(obs_max, static_cast<int>(s.observations));
      lm_max = std::max(lm_max, static_cast<int>(s.landmarks));
      pairs_max = std::max(pairs_max, s.pairs);
    }
    char b[240];
    std::snprintf(b, sizeof(b),
                  "window_ba: 10 poses, up to %d landmarks, %d observations, %.0f block pairs; "
                  "%d of %d solves hit the iteration cap",
                  lm_max, obs_max, pairs_max, capped, o.ba_solves);
    rep.notes.push_back(b);
  }
  ba.bound_ops = SolveFlops(BaBoundShape());

  // 4. Dense marginalization of keyframe 0 from the 60x60 window system.
  log("dense marginalization");
  StageResult marg;
  marg.name = "marginalization";
  marg.unit = "flop";
  {
    constexpr int kDim = 6 * static_cast<int>(kMaxKeyframes);
    std::mt19937_64 rng(33);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::vector<std::vector<double>> Hs;
    for (int i = 0; i < 16; ++i) {
      Eigen::MatrixXd A(kDim + 6, kDim);
      for (Eigen::Index j = 0; j < A.size(); ++j) A.data()[j] = gauss(rng);
      // Rank-deficient in places, as real priors are: some rounding may need the repair.
      const Eigen::MatrixXd H = A.transpose() * A;
      Hs.emplace_back(H.data(), H.data() + H.size());
    }
    constexpr int kCal = 48;
    std::vector<std::vector<double>> Hs_cal;
    for (int i = 0; i < 4; ++i) {
      Eigen::MatrixXd A(kCal + 6, kCal);
      for (Eigen::Index j = 0; j < A.size(); ++j) A.data()[j] = gauss(rng);
      const Eigen::MatrixXd H = A.transpose() * A;
      Hs_cal.emplace_back(H.data(), H.data() + H.size());
    }
    std::vector<double> b(kDim, 0.1), Hp(static_cast<std::size_t>(kDim * kDim)), bp(kDim);
    for (int k = 0; k < o.marginalizations; ++k) {
      const std::vector<double>& H = Hs[static_cast<std::size_t>(k) % Hs.size()];
      const Mark m0 = MarkNow();
      const MarginalizeResult r = MarginalizeLeading(H.data(), b.data(), kDim, 6, Hp.data(), bp.data());
      AddSample(&marg, m0, MarkNow(), k % static_cast<int>(Hs.size()));
      if (k % 8 == 0) Rep(&chol, [&] { return CholeskyRef(&CpuNow); });
      // Calibration: the same function on the 48x48 system of an 8-keyframe window.
      Rep(&marg_cal, [&] {
        KernelRep kr;  // two smaller systems: about one stage sample's duration
        for (int h = 0; h < 2; ++h) {
          const std::vector<double>& Hc = Hs_cal[static_cast<std::size_t>(k + h) % Hs_cal.size()];
          const std::int64_t c0 = CpuNow();
          const MarginalizeResult rc = MarginalizeLeading(Hc.data(), b.data(), kCal, 6, Hp.data(), bp.data());
          const std::int64_t c1 = CpuNow();
          g_sink = g_sink + rc.min_eigenvalue;
          kr.ns += static_cast<double>(c1 - c0);
          kr.units += MarginalizeDenseFlops(kCal, 6);
        }
        return kr;
      });
      g_sink = g_sink + r.min_eigenvalue;
    }
    marg.case_ops_max = MarginalizeDenseFlops(kDim, 6);
  }
  marg.bound_ops = MarginalizeDenseFlops(6.0 * kMaxKeyframes, 6);

  // 5. The estimator's keyframe frame: the whole SlidingWindowEstimator::ProcessFrame in
  //    marginalize mode with every frame a keyframe and the window full.
  log("sliding-window keyframe frames");
  StageResult kf;
  kf.name = "estimator_keyframe";
  kf.unit = "flop";
  {
    synth::SequenceConfig sc;
    // Three passes over the same sequence (Reset between them, the estimator is
    // deterministic): every keyframe frame's work repeats three times.
    constexpr int kPasses = 3;
    sc.frames = o.window_frames / kPasses + static_cast<int>(kMaxKeyframes) + 2;
    sc.max_features = static_cast<int>(kMaxFeatures);
    sc.points = 12000;
    sc.speed_mps = 0.3;  // slow: landmarks stay in view, seen by every keyframe of the window
    sc.outlier_fraction = 0.02;
    const synth::Sequence seq = synth::MakeSequence(sc);
    WindowConfig wc;
    wc.mode = WindowMode::kMarginalize;
    wc.max_frame_gap = 1;  // every frame a keyframe: marginalization on every frame
    wc.window_solver.gradient_tolerance = 0.0;
    wc.window_solver.step_tolerance = 0.0;
    wc.window_solver.cost_tolerance = 0.0;
    std::vector<unsigned char> mem(SlidingWindowEstimator::ArenaBytes());
    Arena arena(mem.data(), mem.size());
    static SlidingWindowEstimator est;  // 0.5 MB: not on the stack
    const Status st = est.Init(wc, sc.camera, &arena);
    if (!st.ok()) rep.notes.push_back(std::string("window Init: ") + st.ToText().c_str);
    std::uint32_t pool_max = 0, features_max = 0;
    for (int pass = 0; pass < kPasses; ++pass) {
     est.Reset(seq.T_wc.front());
     for (std::size_t f = 0; f < seq.frames.size() && st.ok(); ++f) {
      const bool full = est.num_keyframes() >= kMaxKeyframes;
      FrameObservations frame = seq.frames[f];
      frame.timestamp_ns += static_cast<std::int64_t>(pass) * 3600 * 1000000000LL;  // later each pass
      const Mark m0 = MarkNow();
      const FrameResult r = est.ProcessFrame(frame);
      const Mark m1 = MarkNow();
      if (full && r.keyframe) {
        AddSample(&kf, m0, m1, static_cast<int>(f));
        Rep(&chol_big, [&] { return CholeskyRef(&CpuNow, 300); });
      }
      pool_max = std::max(pool_max, est.num_landmarks());
      features_max = std::max(features_max, static_cast<std::uint32_t>(seq.frames[f].observations.size()));
     }
    }
    const WindowHealth& h = est.health();
    char b[320];
    std::snprintf(b, sizeof(b),
                  "estimator_keyframe: %zu full-window keyframes, up to %u features per frame, pool up "
                  "to %u of %zu landmarks; %llu marginalizations, %llu evictions, solves: %llu at the "
                  "iteration cap, %llu converged, %llu failed",
                  kf.ms.size(), features_max, pool_max, kMaxLandmarks,
                  static_cast<unsigned long long>(h.marginalizations),
                  static_cast<unsigned long long>(h.landmarks_evicted),
                  static_cast<unsigned long long>(h.solver_iteration_cap),
                  static_cast<unsigned long long>(h.solver_converged),
                  static_cast<unsigned long long>(h.solver_failures));
    rep.notes.push_back(b);
  }
  kf.bound_ops = KeyframeBookkeepingFlops(KeyframeBoundShape()) + tracking.bound_ops +
                 marg.bound_ops + ba.bound_ops;


  for (KernelResult* k : {&chol, &chol_big, &trk_cal, &ba_cal, &marg_cal}) SummarizeKernel(k);
  const double ns_per_flop = chol.upper;
  rep.kernels = {fs.remap, fs.pyr, fs.fast, fs.lk, fs.shift, fs.zncc, fs.ransac, chol, chol_big, trk_cal, ba_cal, marg_cal};

  // Bounds: work at the capacities x the worst per-unit cost of the kernel of that loop.
  const frontend::FrontendConfig fcfg = ToolFrontendConfig();
  const FrontendCapacity cap = FrontendBoundCapacity(fcfg);
  int sr = 0, sstride = 0, top_w = 0, top_h = 0;
  RescueSearch(fcfg, &sr, &sstride, &top_w, &top_h);
  const double shift_samples = ShiftSamples(top_w, top_h, sr, sstride);
  const auto ms_of = [](double units, double ns_per_unit) { return units * ns_per_unit * 1e-6; };
  const auto set = [](StageResult* s, const char* name, const char* unit, const char* kind) {
    s->name = name;
    s->unit = unit;
    s->kind = kind;
  };
  char b[400];
  set(&fs.rectify, "fe_rectify", "px", "mem");
  fs.rectify.bound_ops = RectifyUnits(cap);
  fs.rectify.bound_ms = ms_of(fs.rectify.bound_ops, fs.remap.upper);
  std::snprintf(b, sizeof(b), "%.0f remapped px x %.3f ns", fs.rectify.bound_ops, fs.remap.upper);
  fs.rectify.model = b;
  set(&fs.pyramid, "fe_pyramid", "px", "mem");
  fs.pyramid.bound_ops = PyramidUnits(cap);
  fs.pyramid.bound_ms = ms_of(fs.pyramid.bound_ops, fs.pyr.upper);
  std::snprintf(b, sizeof(b), "%.0f output px x %.3f ns", fs.pyramid.bound_ops, fs.pyr.upper);
  fs.pyramid.model = b;
  set(&fs.track, "fe_track", "call", "int");
  fs.track.bound_ops = TrackCalls(cap);
  fs.track.bound_ms = ms_of(fs.track.bound_ops, fs.lk.upper) + ms_of(shift_samples, fs.shift.upper);
  std::snprintf(b, sizeof(b), "%.0f full-depth LK calls x %.0f ns + %.0f shift samples x %.3f ns",
                fs.track.bound_ops, fs.lk.upper, shift_samples, fs.shift.upper);
  fs.track.model = b;
  set(&fs.detect, "fe_detect", "px", "int");
  fs.detect.bound_ops = DetectUnits(cap);
  fs.detect.bound_ms = ms_of(fs.detect.bound_ops, fs.fast.upper);
  std::snprintf(b, sizeof(b), "%.0f FAST px x %.3f ns", fs.detect.bound_ops, fs.fast.upper);
  fs.detect.model = b;
  set(&fs.match, "fe_match", "match", "int");
  fs.match.bound_ops = MatchCalls(cap);
  fs.match.bound_ms = ms_of(fs.match.bound_ops, fs.zncc.upper);
  std::snprintf(b, sizeof(b), "%.0f full-range matches (%.0f ZNCC probes each) x %.0f ns", fs.match.bound_ops,
                2 * cap.max_disparity, fs.zncc.upper);
  fs.match.model = b;
  set(&fs.reject, "fe_reject", "flop", "f64");
  fs.reject.bound_ops = RejectFlops(cap.features, 0);
  fs.reject.bound_ms = ms_of(fs.reject.bound_ops, fs.ransac.upper);
  std::snprintf(b, sizeof(b), "%.3g FLOP x %.4f ns (k_ransac150)", fs.reject.bound_ops, fs.ransac.upper);
  fs.reject.model = b;
  StageResult* fe_rows[] = {&fs.rectify, &fs.pyramid, &fs.track, &fs.detect, &fs.match, &fs.reject};
  double fe_bound_ms = 0, fe_target_ms = 0;
  for (StageResult* s : fe_rows) {
    fe_bound_ms += s->bound_ms;
  }
  set(&fs.total, "fe_total", "sum", "int");
  fs.total.bound_ops = -1;
  fs.total.bound_ms = fe_bound_ms;
  fs.total.model = "sum of the front-end stages";

  tracking.bound_ms = ms_of(tracking.bound_ops, trk_cal.upper);
  ba.bound_ms = ms_of(ba.bound_ops, ba_cal.upper);
  marg.bound_ms = ms_of(marg.bound_ops, marg_cal.upper);
  const double bookkeeping = KeyframeBookkeepingFlops(KeyframeBoundShape());
  kf.bound_ms = ms_of(bookkeeping, ns_per_flop) + tracking.bound_ms + marg.bound_ms + ba.bound_ms;
  const auto flop_model = [&](StageResult* s, const KernelResult& k) {
    s->kind = "f64";
    std::snprintf(b, sizeof(b), "%.3g FLOP x %.4f ns (%s)", s->bound_ops, k.upper, k.name.c_str());
    s->model = b;
  };
  flop_model(&tracking, trk_cal);
  flop_model(&ba, ba_cal);
  flop_model(&marg, marg_cal);
  kf.kind = "f64";
  std::snprintf(b, sizeof(b), "bookkeeping %.3g FLOP x %.4f ns (k_chol54x20) + the tracking, marginalization and window_ba bounds",
                bookkeeping, ns_per_flop);
  kf.model = b;

  std::vector<StageResult*> all = {&fs.rectify, &fs.pyramid, &fs.track, &fs.detect, &fs.match,
                                   &fs.reject, &fs.total, &tracking, &ba, &marg, &kf};
  for (StageResult* s : all) {
    if (o.wall_clock) std::swap(s->ms, s->wall_ms);  // check against wall time (on the board)
    Summarize(s);
    s->target_ms = std::max(s->bound_ms, s->worst_ms) * target_factor(s->kind);
  }
  for (StageResult* s : fe_rows) fe_target_ms += s->target_ms;
  fs.total.target_ms = std::max(fe_target_ms, fs.total.worst_ms * target_factor("int"));
  for (StageResult* s : all) rep.stages.push_back(*s);
  {
    std::snprintf(b, sizeof(b),
                  "front-end: at most %.0f tracked, %.0f detected, %.0f stereo, %.0f out per frame; "
                  "%llu rescue runs recovering %llu tracks, %llu LK divergences, %llu round-trip rejections",
                  fs.tracked_max, fs.detected_max, fs.stereo_max, fs.output_max,
                  static_cast<unsigned long long>(fs.rescue_runs), static_cast<unsigned long long>(fs.rescue_recovered),
                  static_cast<unsigned long long>(fs.lk_diverged), static_cast<unsigned long long>(fs.fb_rejected));
    rep.notes.push_back(b);
  }

  // The worst-case frame: the front-end's worst plus the estimator's worst keyframe.
  rep.frame_measured_max_ms = fs.total.worst_ms + kf.worst_ms;
  rep.frame_raw_max_ms = fs.total.max_ms + kf.max_ms;
  rep.frame_bound_ms = fs.total.bound_ms + kf.bound_ms;
  rep.frame_target_ms = fs.total.target_ms + kf.target_ms;
  rep.margin_ms = rep.budget_ms - rep.frame_target_ms;
  rep.pass = !o.emulated && rep.margin_ms >= 0.0;
  rep.bounds_valid = true;
  for (const StageResult& s : rep.stages) {
    if (s.worst_ms <= 0) continue;
    if (!s.bound_holds()) {
      rep.bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: %s: bound %.3f ms is below the measured worst case %.3f ms (ratio %.2f)",
                    s.name.c_str(), s.bound_ms, s.worst_ms, s.ratio());
      rep.notes.push_back(b);
    } else if (!s.bound_tight()) {
      rep.bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: %s: bound %.3f ms is %.2fx the measured worst case %.3f ms (more than 2x)",
                    s.name.c_str(), s.bound_ms, s.ratio(), s.worst_ms);
      rep.notes.push_back(b);
    }
  }
  {
    const double fr = rep.frame_measured_max_ms > 0 ? rep.frame_bound_ms / rep.frame_measured_max_ms : 0;
    if (fr < 1.0 || fr > 2.0) {
      rep.bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: frame: bound %.3f ms against the measured worst case %.3f ms (ratio %.2f)",
                    rep.frame_bound_ms, rep.frame_measured_max_ms, fr);
      rep.notes.push_back(b);
    }
  }
  if (o.emulated) {
    rep.notes.push_back("EMULATED (qemu): the timings are meaningless; correctness run only, no verdict");
  }

  // JSON: one line.
  std::ostringstream js;
  js << "{\"tool\":\"swba_timing\",\"quick\":" << (o.quick ? "true" : "false")
     << ",\"emulated\":" << (o.emulated ? "true" : "false") << ",\"clock\":\"" << rep.clock << "\""
     << ",\"host_flops_per_s\":" << Num(rep.host_flops_per_s)
     << ",\"host_pixel_ops_per_s\":" << Num(rep.host_pixel_ops_per_s)
     << ",\"host_mem_bytes_per_s\":" << Num(rep.host_mem_bytes_per_s)
     << ",\"target\":{\"name\":\"" << rep.target.name << "\",\"clock_hz\":" << Num(rep.target.clock_hz)
     << ",\"flops_per_s\":" << Num(rep.target.flops_per_s)
     << ",\"pixel_ops_per_s\":" << Num(rep.target.pixel_ops_per_s)
     << ",\"mem_bytes_per_s\":" << Num(rep.target.mem_bytes_per_s) << "}"
     << ",\"budget_ms\":" << Num(rep.budget_ms) << ",\"rate_hz\":" << Num(rep.rate_hz) << ",\"stages\":[";
  for (std::size_t i = 0; i < rep.stages.size(); ++i) {
    const StageResult& s = rep.stages[i];
    js << (i ? "," : "") << "{\"name\":\"" << s.name << "\",\"unit\":\"" << s.unit
       << "\",\"samples\":" << s.ms.size() << ",\"p50_ms\":" << Num(s.p50_ms)
       << ",\"kind\":\"" << s.kind << "\""
       << ",\"p999_ms\":" << Num(s.p999_ms) << ",\"max_ms\":" << Num(s.max_ms)
       << ",\"wall_p50_ms\":" << Num(s.wall_p50_ms) << ",\"wall_p999_ms\":" << Num(s.wall_p999_ms)
       << ",\"wall_max_ms\":" << Num(s.wall_max_ms) << ",\"clean_max_ms\":" << Num(s.clean_max_ms)
       << ",\"switched_samples\":" << s.switched_samples << ",\"worst_ms\":" << Num(s.worst_ms)
       << ",\"work_classes\":" << s.work_classes << ",\"repeats_min\":" << s.repeats_min
       << ",\"bound_ops\":" << Num(s.bound_ops) << ",\"bound_ms\":" << Num(s.bound_ms)
       << ",\"bound_over_max\":" << Num(s.ratio()) << ",\"case_ops_max\":" << Num(s.case_ops_max)
       << ",\"target_ms\":" << Num(s.target_ms) << "}";
  }
  js << "],\"kernels\":[";
  for (std::size_t i = 0; i < rep.kernels.size(); ++i) {
    const KernelResult& k = rep.kernels[i];
    js << (i ? "," : "") << "{\"name\":\"" << k.name << "\",\"unit\":\"" << k.unit << "\",\"reps\":" << k.reps
       << ",\"median_ns\":" << Num(k.median) << ",\"upper_quartile_ns\":" << Num(k.upper)
       << ",\"worst_ns\":" << Num(k.worst) << "}";
  }
  js << "],\"bounds_valid\":" << (rep.bounds_valid ? "true" : "false") << ",\"frame\":{\"measured_max_ms\":" << Num(rep.frame_measured_max_ms) << ",\"raw_max_ms\":" << Num(rep.frame_raw_max_ms)
     << ",\"bound_ms\":" << Num(rep.frame_bound_ms) << ",\"target_ms\":" << Num(rep.frame_target_ms)
     << ",\"margin_ms\":" << Num(rep.margin_ms) << "},\"verdict\":\""
     << (o.emulated ? "N/A" : (rep.pass ? "PASS" : "FAIL")) << "\"}";
  rep.json = js.str();
  return rep;
}

Projection ProjectOnto(const Report& r, const Target& t) {
  const double fl = t.flops_per_s > 0 ? t.flops_per_s : r.host_flops_per_s;
  const double px = t.pixel_ops_per_s > 0 ? t.pixel_ops_per_s : r.host_pixel_ops_per_s;
  const double mem = t.mem_bytes_per_s > 0 ? t.mem_bytes_per_s : r.host_mem_bytes_per_s;
  const auto factor = [&](const std::string& kind) {
    if (kind == "f64") return r.host_flops_per_s / fl;
    if (kind == "mem") return r.host_mem_bytes_per_s / mem;
    return r.host_pixel_ops_per_s / px;
  };
  double fe = 0, fe_total_max = 0, kf = 0;
  for (const StageResult& s : r.stages) {
    const double v = std::max(s.bound_ms, s.worst_ms) * factor(s.kind);
    if (s.name == "fe_total") {
      fe_total_max = s.worst_ms * factor("int");
    } else if (s.name.rfind("fe_", 0) == 0) {
      fe += v;
    } else if (s.name == "estimator_keyframe") {
      kf = v;
    }
  }
  Projection p;
  p.name = t.name;
  p.frame_ms = std::max(fe, fe_total_max) + kf;
  p.margin_ms = r.budget_ms - p.frame_ms;
  p.pass = !r.emulated && p.margin_ms >= 0.0;
  return p;
}

std::string FormatReport(const Report& r) {
  std::ostringstream os;
  char b[600];
  std::snprintf(b, sizeof(b),
                "swba_timing: worst-case frame budget%s\n"
                "samples: thread CPU time and wall clock; bounds checked against: %s\n"
                "this machine (reference kernels): %.3g FLOP/s (f64 Cholesky 54), %.3g pixel op/s (int 7x7 "
                "correlation), %.3g B/s (image copy)\n"
                "target %s (%s): clock %.3g Hz, %.3g FLOP/s, %.3g pixel op/s, %.3g B/s\n\n",
                r.emulated ? " [EMULATED: timings meaningless]" : "", r.clock.c_str(), r.host_flops_per_s,
                r.host_pixel_ops_per_s, r.host_mem_bytes_per_s, r.target.name.c_str(),
                r.target.source.empty() ? "measured" : r.target.source.c_str(), r.target.clock_hz,
                r.target.flops_per_s, r.target.pixel_ops_per_s, r.target.mem_bytes_per_s);
  os << b;
  os << "calibration kernels (cost per unit, repetitions interleaved with the stages; the bound uses p75):\n";
  for (const KernelResult& k : r.kernels) {
    std::snprintf(b, sizeof(b), "  %-13s %-7s reps %5d  median %10.3f  p75 %10.3f  worst %10.3f ns/unit\n",
                  k.name.c_str(), k.unit.c_str(), k.reps, k.median, k.upper, k.worst);
    os << b;
  }
  os << "\n";
  std::snprintf(b, sizeof(b), "%-19s %4s %7s %8s %9s %8s %8s %8s %9s %6s %6s %10s\n", "stage", "kind", "samples",
                "p50[ms]", "p99.9[ms]", "max[ms]", "wall_max", "worst", "bound[ms]", "b/wc", "b/max", "target[ms]");
  os << b;
  for (const StageResult& s : r.stages) {
    std::snprintf(b, sizeof(b), "%-19s %4s %7zu %8.3f %9.3f %8.3f %8.3f %8.3f %9.3f %6.2f %6.2f %10.3f%s\n",
                  s.name.c_str(), s.kind.c_str(), s.ms.size(), s.p50_ms, s.p999_ms, s.max_ms, s.wall_max_ms,
                  s.worst_ms, s.bound_ms, s.ratio(), s.raw_ratio(), s.target_ms,
                  s.worst_ms <= 0 ? "" : (!s.bound_holds() ? "  BOUND < WORST" : (!s.bound_tight() ? "  BOUND > 2x" : "  ok")));
    os << b;
  }
  os << "(times: thread CPU time; worst = the largest over the repeated pieces of work of the median of\n"
        " their repeats; b/wc = bound / worst is checked (1..2); b/max = bound / raw CPU-time max, for information)\n";
  for (const StageResult& s : r.stages) {
    std::snprintf(b, sizeof(b), "  %-19s %d pieces of work x >= %d repeats; %d of %zu samples context-switched (max of the others %.3f ms)\n",
                  s.name.c_str(), s.work_classes, s.repeats_min, s.switched_samples, s.ms.size(), s.clean_max_ms);
    os << b;
  }
  os << "\nbounds (work at the capacities x the kernel's upper-quartile cost per unit):\n";
  for (const StageResult& s : r.stages) {
    std::snprintf(b, sizeof(b), "  %-19s %s\n", s.name.c_str(), s.model.c_str());
    os << b;
  }
  std::snprintf(b, sizeof(b),
                "\nworst-case frame (fe_total + estimator_keyframe): measured worst case %.3f ms (raw max %.3f ms), "
                "bound %.3f ms (ratio %.2f) on this machine\n",
                r.frame_measured_max_ms, r.frame_raw_max_ms, r.frame_bound_ms,
                r.frame_measured_max_ms > 0 ? r.frame_bound_ms / r.frame_measured_max_ms : 0.0);
  os << b;
  os << (r.bounds_valid ? "bounds: VALID (worst <= bound <= 2 worst for every stage and the frame)\n"
                        : "bounds: INVALID (see the BOUND VIOLATED notes): the projection below is not trustworthy\n");
  std::snprintf(b, sizeof(b), "projected to %s: %.3f ms against a budget of %.1f ms (%.0f Hz, wall time): ",
                r.target.name.c_str(), r.frame_target_ms, r.budget_ms, r.rate_hz);
  os << b;
  if (r.emulated) {
    os << "N/A (emulated)\n";
  } else {
    std::snprintf(b, sizeof(b), "%s, margin %.3f ms (%.0f%% of the budget)\n", r.pass ? "PASS" : "FAIL",
                  r.margin_ms, 100.0 * r.margin_ms / r.budget_ms);
    os << b;
  }
  for (const std::string& n : r.notes) os << "  note: " << n << "\n";
  return os.str();
}

}  // namespace swba::timing
