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

#include "estimator/ba/marginalization.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/window/pose_tracker.hpp"
#include "estimator/window/sliding_window.hpp"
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
std::int64_t NowNs() noexcept { return g_wall_clock ? SteadyNs() : ThreadCpuNs(); }
double MsSince(std::int64_t t0) { return static_cast<double>(NowNs() - t0) * 1e-6; }

volatile double g_sink = 0.0;  // keeps the calibration kernels from being optimised away

// ---- machine rates ----------------------------------------------------------------------

// Sustained f64 rate: the in-place Cholesky of the reduced camera system at its full size
// (54x54: nine free keyframes), exactly the call the solver makes (Eigen::LLT on a Ref,
// upper triangle), n^3 / 3 FLOPs. Dense Eigen GEMM of the same size runs ~7x faster on
// this machine (43 GFLOP/s measured vs ~6), far above what the solver's small blocks
// sustain, so it would understate every bound. Median of repetitions, 20 factorizations each.
double MeasureFlopRate(int reps) {
  constexpr int kN = 6 * static_cast<int>(kMaxKeyframes - 1);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd A(kN + 10, kN);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  const Eigen::MatrixXd spd = A.transpose() * A + Eigen::MatrixXd::Identity(kN, kN);
  Eigen::MatrixXd S(kN, kN);
  constexpr int kInner = 20;
  const double flops = kInner * static_cast<double>(kN) * kN * kN / 3.0;
  std::vector<double> rates;
  for (int r = 0; r < reps; ++r) {
    double ns = 0;
    for (int k = 0; k < kInner; ++k) {
      S = spd;
      const std::int64_t t0 = NowNs();
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Upper> llt(S);
      ns += static_cast<double>(NowNs() - t0);
      g_sink = g_sink + S(kN - 1, kN - 1) + (llt.info() == Eigen::Success ? 1.0 : 0.0);
    }
    rates.push_back(flops / (ns * 1e-9));
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
}

// Sustained scalar pixel rate: 7x7 integer correlation sums (sum, sum of squares, cross)
// along image rows, the inner loop shape of the ZNCC matcher and the patch samplers;
// 5 ops per pixel pair. Median of repetitions.
double MeasurePixelRate(int reps) {
  constexpr int kW = 752, kH = 480, kFeatures = 300, kRange = 96;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(kW * kH));
  std::mt19937_64 rng(11);
  for (auto& p : img) p = static_cast<std::uint8_t>(rng() & 0xff);
  int pv[49];
  for (int i = 0; i < 49; ++i) pv[i] = static_cast<int>(rng() & 0xff);
  const double ops = static_cast<double>(kFeatures) * kRange * 49 * 5;
  std::vector<double> rates;
  for (int r = 0; r < reps; ++r) {
    const std::int64_t t0 = NowNs();
    long acc = 0;
    for (int f = 0; f < kFeatures; ++f) {
      const int y = 8 + (f * 37) % (kH - 16), x0 = 110 + (f * 53) % (kW - 230);
      for (int d = 0; d < kRange; ++d) {
        int sum = 0, sum_sq = 0, cross = 0;
        for (int rr = 0; rr < 7; ++rr) {
          const std::uint8_t* row = img.data() + static_cast<std::ptrdiff_t>((y - 3 + rr) * kW + x0 - d - 3);
          const int* p = pv + rr * 7;
          for (int c = 0; c < 7; ++c) {
            const int v = row[c];
            sum += v;
            sum_sq += v * v;
            cross += v * p[c];
          }
        }
        acc += sum + sum_sq + cross;
      }
    }
    const double ns = static_cast<double>(NowNs() - t0);
    g_sink = g_sink + static_cast<double>(acc);
    rates.push_back(ops / (ns * 1e-9));
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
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
}

// ---- front-end --------------------------------------------------------------------------

constexpr int kWidth = 752, kHeight = 480;
constexpr int kDisparityPx = 24;  // constant disparity of the synthetic pair [px]
constexpr int kMoveX = 24, kMoveY = 8;  // alternating image motion [px]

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

FrontendShape FrontendBoundShape(bool remap) {
  FrontendShape s;
  s.width = kWidth;
  s.height = kHeight;
  s.levels = 3;
  s.remap = remap;
  const double cells = std::ceil(kWidth / 32.0) * std::ceil(kHeight / 32.0);
  s.searched_pixels = static_cast<double>(kWidth) * kHeight;  // every cell empty (a reset)
  s.candidates = cells;
  s.lk_calls = 3.0 * static_cast<double>(kMaxFeatures);     // forward, retry, backward
  s.lk_iterations = 10;
  s.match_features = static_cast<double>(kMaxFeatures);
  s.match_probes = static_cast<double>(kMaxFeatures) * 2 * 96;  // d in [1, 96], both ways
  s.ransac_pairs = static_cast<double>(kMaxFeatures);
  s.other_tracks = 0;  // a pair costs more than an outside track: all-pairs is the worst
  return s;
}

struct FrontendSeries {
  StageResult rectify, pyramid, track, detect, match, reject, total;
  double tracked_max = 0, detected_max = 0, stereo_max = 0, output_max = 0;
};

void RunFrontend(const RunOptions& o, FrontendSeries* fs, std::vector<std::string>* notes) {
  const Texture tex(kWidth + 64 + kMoveX + kDisparityPx, kHeight + 32 + kMoveY, 5);
  frontend::FrontendConfig cfg;
  cfg.now_ns = &NowNs;
  cfg.lk.epsilon_px = 0.0f;  // every LK level runs to the iteration cap
  frontend::StereoFrontend fe_rect, fe_raw;
  const Status s1 = fe_rect.Init(test::RectifiedCalibration(kWidth, kHeight, 458.0, 0.11), cfg);
  const Status s2 = fe_raw.Init(test::RawCalibration(), cfg);
  if (!s1.ok() || !s2.ok()) {
    notes->push_back(std::string("front-end Init failed: ") + (s1.ok() ? s2 : s1).ToText().c_str);
    return;
  }
  FrameObservations out;
  const int frames = o.frontend_frames;
  for (int k = 0; k < frames; ++k) {
    // Every 8th frame starts over (all cells searched, 300 fresh features matched over
    // the full disparity range); between, the motion alternates so that the motion
    // prior's guess is wrong and LK retries from zero motion.
    const bool odd = (k % 2) == 1;
    const int x0 = 32 + (odd ? kMoveX : 0), y0 = 16 + (odd ? kMoveY : 0);
    const ImageView left = tex.Crop(x0, y0), right = tex.Crop(x0 + kDisparityPx, y0);
    frontend::StereoFrontend* fe = (k % 4 == 3) ? &fe_raw : &fe_rect;
    if (k % 8 == 0) fe->Reset();
    const Status st = fe->ProcessFrame(left, right, static_cast<std::int64_t>(k) * 50000000, &out);
    if (!st.ok()) {
      notes->push_back(std::string("front-end frame failed: ") + st.ToText().c_str);
      continue;
    }
    const frontend::FrameStats& last = fe->health().last;
    const frontend::StageTimes& t = last.times;
    fs->rectify.ms.push_back(static_cast<double>(t.rectify_ns) * 1e-6);
    fs->pyramid.ms.push_back(static_cast<double>(t.pyramid_ns) * 1e-6);
    fs->track.ms.push_back(static_cast<double>(t.track_ns) * 1e-6);
    fs->detect.ms.push_back(static_cast<double>(t.detect_ns) * 1e-6);
    fs->match.ms.push_back(static_cast<double>(t.match_ns) * 1e-6);
    fs->reject.ms.push_back(static_cast<double>(t.reject_ns) * 1e-6);
    fs->total.ms.push_back(static_cast<double>(t.total_ns) * 1e-6);
    fs->tracked_max = std::max(fs->tracked_max, static_cast<double>(last.tracked));
    fs->detected_max = std::max(fs->detected_max, static_cast<double>(last.detected));
    fs->stereo_max = std::max(fs->stereo_max, static_cast<double>(last.stereo));
    fs->output_max = std::max(fs->output_max, static_cast<double>(last.output));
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
void MakeBaCase(std::uint64_t seed, BaCase* c) {
  synth::Config cfg;
  cfg.num_poses = static_cast<int>(kMaxKeyframes);
  cfg.num_landmarks = static_cast<int>(kMaxFeatures);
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

double MsOf(double ops, double rate) { return rate > 0 ? ops / rate * 1e3 : 0.0; }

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
  rep.clock = o.wall_clock ? "steady_clock (wall)" : "thread CPU time";
  rep.budget_ms = o.budget_ms;
  rep.rate_hz = o.rate_hz;
  rep.emulated = o.emulated;
  const auto log = [&](const char* what) {
    if (o.verbose) std::fprintf(stderr, "swba_timing: %s\n", what);
  };

  log("measuring this machine's rates");
  const int cal_reps = o.quick ? 5 : 41;
  rep.host_flops_per_s = MeasureFlopRate(cal_reps);
  rep.host_pixel_ops_per_s = MeasurePixelRate(cal_reps);
  rep.target = o.target;
  if (rep.target.flops_per_s <= 0) rep.target.flops_per_s = rep.host_flops_per_s;
  if (rep.target.pixel_ops_per_s <= 0) rep.target.pixel_ops_per_s = rep.host_pixel_ops_per_s;
  const double hf = rep.host_flops_per_s, hp = rep.host_pixel_ops_per_s;

  // 1. Front-end.
  log("front-end");
  FrontendSeries fs;
  RunFrontend(o, &fs, &rep.notes);
  const FrontendShape fb_raw = FrontendBoundShape(true);
  struct FeRow {
    StageResult* s;
    const char* name;
    const char* unit;
    double ops;
  };
  const FeRow fe_rows[] = {
      {&fs.rectify, "fe_rectify", "pixop", RectifyOps(fb_raw)},
      {&fs.pyramid, "fe_pyramid", "pixop", PyramidOps(fb_raw)},
      {&fs.track, "fe_track", "pixop", TrackOps(fb_raw)},
      {&fs.detect, "fe_detect", "pixop", DetectOps(fb_raw)},
      {&fs.match, "fe_match", "pixop", MatchOps(fb_raw)},
      {&fs.reject, "fe_reject", "flop", RejectFlops(fb_raw)},
  };
  double fe_bound_ms = 0, fe_target_ms = 0;
  for (const FeRow& row : fe_rows) {
    StageResult& s = *row.s;
    s.name = row.name;
    s.unit = row.unit;
    s.bound_ops = row.ops;
    const bool flop = s.unit == "flop";
    s.bound_ms = MsOf(s.bound_ops, flop ? hf : hp);
    Summarize(&s);
    const double scale = flop ? hf / rep.target.flops_per_s : hp / rep.target.pixel_ops_per_s;
    s.target_ms = std::max(MsOf(s.bound_ops, flop ? rep.target.flops_per_s : rep.target.pixel_ops_per_s),
                           s.max_ms * scale);
    fe_bound_ms += s.bound_ms;
    fe_target_ms += s.target_ms;
  }
  fs.total.name = "fe_total";
  fs.total.unit = "mixed";
  fs.total.bound_ops = -1;
  fs.total.bound_ms = fe_bound_ms;
  Summarize(&fs.total);
  fs.total.target_ms = std::max(fe_target_ms, fs.total.max_ms * hp / rep.target.pixel_ops_per_s);
  for (const FeRow& row : fe_rows) rep.stages.push_back(*row.s);
  rep.stages.push_back(fs.total);
  {
    char b[200];
    std::snprintf(b, sizeof(b), "front-end: at most %.0f tracked, %.0f detected, %.0f stereo, %.0f out per frame",
                  fs.tracked_max, fs.detected_max, fs.stereo_max, fs.output_max);
    rep.notes.push_back(b);
  }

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
    int it_max = 0;
    for (int k = 0; k < o.tracking_solves; ++k) {
      TrackingCase& c = cases[static_cast<std::size_t>(k) % cases.size()];
      SE3 T = c.T_start;
      const std::int64_t t0 = NowNs();
      const PoseTrackerResult r =
          TrackPose(cam, c.obs.data(), static_cast<std::uint32_t>(c.obs.size()), c.T_pred, L, po, &T);
      tracking.ms.push_back(MsSince(t0));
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
      const std::int64_t t0 = NowNs();
      const SolverSummary sum = solver.Solve(&c.view, so);
      ba.ms.push_back(MsSince(t0));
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
    std::vector<double> b(kDim, 0.1), Hp(static_cast<std::size_t>(kDim * kDim)), bp(kDim);
    for (int k = 0; k < o.marginalizations; ++k) {
      const std::vector<double>& H = Hs[static_cast<std::size_t>(k) % Hs.size()];
      const std::int64_t t0 = NowNs();
      const MarginalizeResult r = MarginalizeLeading(H.data(), b.data(), kDim, 6, Hp.data(), bp.data());
      marg.ms.push_back(MsSince(t0));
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
    sc.frames = o.window_frames + static_cast<int>(kMaxKeyframes) + 2;
    sc.max_features = static_cast<int>(kMaxFeatures);
    sc.points = 12000;
    sc.speed_mps = 1.5;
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
    est.Reset(seq.T_wc.front());
    std::uint32_t pool_max = 0, features_max = 0;
    for (std::size_t f = 0; f < seq.frames.size() && st.ok(); ++f) {
      const bool full = est.num_keyframes() >= kMaxKeyframes;
      const std::int64_t t0 = NowNs();
      const FrameResult r = est.ProcessFrame(seq.frames[f]);
      const double ms = MsSince(t0);
      if (full && r.keyframe) kf.ms.push_back(ms);
      pool_max = std::max(pool_max, est.num_landmarks());
      features_max = std::max(features_max, static_cast<std::uint32_t>(seq.frames[f].observations.size()));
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

  for (StageResult* s : {&tracking, &ba, &marg, &kf}) {
    s->bound_ms = MsOf(s->bound_ops, hf);
    Summarize(s);
    s->target_ms = std::max(MsOf(s->bound_ops, rep.target.flops_per_s), s->max_ms * hf / rep.target.flops_per_s);
    rep.stages.push_back(*s);
  }

  // The worst-case frame: the front-end's worst plus the estimator's worst keyframe.
  rep.frame_measured_max_ms = fs.total.max_ms + kf.max_ms;
  rep.frame_bound_ms = fs.total.bound_ms + kf.bound_ms;
  rep.frame_target_ms = fs.total.target_ms + kf.target_ms;
  rep.margin_ms = rep.budget_ms - rep.frame_target_ms;
  rep.pass = !o.emulated && rep.margin_ms >= 0.0;

  for (const StageResult& s : rep.stages) {
    if (s.max_ms <= 0) continue;
    char b[200];
    if (!s.bound_holds()) {
      std::snprintf(b, sizeof(b), "%s: bound %.3f ms is BELOW the measured max %.3f ms (ratio %.2f)",
                    s.name.c_str(), s.bound_ms, s.max_ms, s.ratio());
      rep.notes.push_back(b);
    } else if (s.ratio() > 2.0) {
      std::snprintf(b, sizeof(b), "%s: bound %.3f ms is %.2fx the measured max %.3f ms (above 2x)",
                    s.name.c_str(), s.bound_ms, s.ratio(), s.max_ms);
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
     << ",\"host_flops_per_s\":" << Num(hf) << ",\"host_pixel_ops_per_s\":" << Num(hp)
     << ",\"target\":{\"name\":\"" << rep.target.name << "\",\"clock_hz\":" << Num(rep.target.clock_hz)
     << ",\"flops_per_s\":" << Num(rep.target.flops_per_s)
     << ",\"pixel_ops_per_s\":" << Num(rep.target.pixel_ops_per_s) << "}"
     << ",\"budget_ms\":" << Num(rep.budget_ms) << ",\"rate_hz\":" << Num(rep.rate_hz) << ",\"stages\":[";
  for (std::size_t i = 0; i < rep.stages.size(); ++i) {
    const StageResult& s = rep.stages[i];
    js << (i ? "," : "") << "{\"name\":\"" << s.name << "\",\"unit\":\"" << s.unit
       << "\",\"samples\":" << s.ms.size() << ",\"p50_ms\":" << Num(s.p50_ms)
       << ",\"p999_ms\":" << Num(s.p999_ms) << ",\"max_ms\":" << Num(s.max_ms)
       << ",\"bound_ops\":" << Num(s.bound_ops) << ",\"bound_ms\":" << Num(s.bound_ms)
       << ",\"bound_over_max\":" << Num(s.ratio()) << ",\"case_ops_max\":" << Num(s.case_ops_max)
       << ",\"target_ms\":" << Num(s.target_ms) << "}";
  }
  js << "],\"frame\":{\"measured_max_ms\":" << Num(rep.frame_measured_max_ms)
     << ",\"bound_ms\":" << Num(rep.frame_bound_ms) << ",\"target_ms\":" << Num(rep.frame_target_ms)
     << ",\"margin_ms\":" << Num(rep.margin_ms) << "},\"verdict\":\""
     << (o.emulated ? "N/A" : (rep.pass ? "PASS" : "FAIL")) << "\"}";
  rep.json = js.str();
  return rep;
}

std::string FormatReport(const Report& r) {
  std::ostringstream os;
  char b[400];
  std::snprintf(b, sizeof(b),
                "swba_timing: worst-case frame budget%s\n"
                "clock: %s\n"
                "this machine: %.3g FLOP/s (f64 small blocks), %.3g pixel op/s (scalar)\n"
                "target %s (%s): clock %.3g Hz, %.3g FLOP/s, %.3g pixel op/s\n\n",
                r.emulated ? " [EMULATED: timings meaningless]" : "", r.clock.c_str(), r.host_flops_per_s,
                r.host_pixel_ops_per_s, r.target.name.c_str(),
                r.target.source.empty() ? "measured" : r.target.source.c_str(), r.target.clock_hz,
                r.target.flops_per_s, r.target.pixel_ops_per_s);
  os << b;
  std::snprintf(b, sizeof(b), "%-19s %5s %7s %9s %9s %9s %11s %9s %7s %10s\n", "stage", "unit", "samples",
                "p50[ms]", "p99.9[ms]", "max[ms]", "bound[ops]", "bound[ms]", "b/max", "target[ms]");
  os << b;
  for (const StageResult& s : r.stages) {
    std::snprintf(b, sizeof(b), "%-19s %5s %7zu %9.3f %9.3f %9.3f %11.4g %9.3f %7.2f %10.3f%s\n",
                  s.name.c_str(), s.unit.c_str(), s.ms.size(), s.p50_ms, s.p999_ms, s.max_ms,
                  s.bound_ops, s.bound_ms, s.ratio(), s.target_ms,
                  s.max_ms <= 0 ? "" : (!s.bound_holds() ? "  bound < max" : (s.ratio() > 2.0 ? "  bound > 2x" : "")));
    os << b;
  }
  std::snprintf(b, sizeof(b),
                "\nworst-case frame (fe_total + estimator_keyframe): measured max %.3f ms, bound %.3f ms "
                "on this machine\nprojected to %s: %.3f ms against a budget of %.1f ms (%.0f Hz): ",
                r.frame_measured_max_ms, r.frame_bound_ms, r.target.name.c_str(), r.frame_target_ms,
                r.budget_ms, r.rate_hz);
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
