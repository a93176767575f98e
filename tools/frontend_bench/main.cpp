// swba_frontend_bench: the front-end on the 95 EuRoC V1_01 pairs, one core.
// Prints per-stage median / max time per 752x480 pair, allocations per frame, feature
// counts and the median track length, for both corner detectors (the measurement behind
// the default choice). All images are decoded before the timed loop. Then the remap
// alone against its floating-point and previous dense-table references (remap_compare.hpp) on
// the EuRoC pairs and on the KITTI seq 1 pairs seen through a distorted, rotated stereo
// calibration (KITTI's own images are rectified already: the front-end copies them).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sched.h>
#include <string>
#include <vector>

#include "common/alloc_guard.hpp"
#include "estimator/frontend/frontend.hpp"
#include "png_reader.hpp"
#include "remap_compare.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

std::int64_t SteadyNowNs() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// CPU time of this thread: excludes the time other processes hold the core (the machine
// is shared with other builds), still includes their cache pollution.
std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct Series {
  std::vector<double> v;
  double Median() const {
    auto s = v;
    std::sort(s.begin(), s.end());
    return s.empty() ? 0.0 : s[s.size() / 2];
  }
  double Max() const { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }
};

struct RunResult {
  Series rectify, pyramid, track, detect, match, reject, total;
  std::uint64_t allocations = 0;
  std::size_t frames = 0;
  double first_frame_detect_ms = 0.0;
  double median_track_length = 0.0;
  double per_frame_output = 0.0, per_frame_stereo = 0.0;
  FrontendCounters totals;
};

RunResult RunOnce(const StereoCalibration& calib, const std::vector<test::StereoPairImages>& pairs,
                  DetectorKind detector, NowNsFn clock) {
  StereoFrontend fe;
  FrontendConfig cfg;
  cfg.detector = detector;
  cfg.now_ns = clock;
  const Status st = fe.Init(calib, cfg);
  if (!st.ok()) {
    std::fprintf(stderr, "Init: %s\n", st.ToText().c_str);
    std::exit(1);
  }
  RunResult r;
  r.frames = pairs.size();
  for (Series* s : {&r.rectify, &r.pyramid, &r.track, &r.detect, &r.match, &r.reject, &r.total}) {
    s->v.reserve(pairs.size());
  }
  FrameObservations obs;
  std::size_t out = 0, stereo = 0;
  const std::uint64_t alloc_before = alloc_guard::AllocationCount();
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Status s = fe.ProcessFrame(pairs[k].left.View(), pairs[k].right.View(),
                                     pairs[k].timestamp_ns, &obs);
    if (!s.ok()) {
      std::fprintf(stderr, "frame %zu: %s\n", k, s.ToText().c_str);
      std::exit(1);
    }
    const StageTimes& t = fe.health().last.times;
    // The Series vectors were reserved: push_back does not allocate.
    r.rectify.v.push_back(static_cast<double>(t.rectify_ns) * 1e-6);
    r.pyramid.v.push_back(static_cast<double>(t.pyramid_ns) * 1e-6);
    r.track.v.push_back(static_cast<double>(t.track_ns) * 1e-6);
    r.detect.v.push_back(static_cast<double>(t.detect_ns) * 1e-6);
    r.match.v.push_back(static_cast<double>(t.match_ns) * 1e-6);
    r.reject.v.push_back(static_cast<double>(t.reject_ns) * 1e-6);
    r.total.v.push_back(static_cast<double>(t.total_ns) * 1e-6);
    out += static_cast<std::size_t>(fe.health().last.output);
    stereo += static_cast<std::size_t>(fe.health().last.stereo);
  }
  r.allocations = alloc_guard::AllocationCount() - alloc_before;
  r.first_frame_detect_ms = r.detect.v.front();
  r.median_track_length = fe.MedianTrackLength(true);
  r.per_frame_output = static_cast<double>(out) / static_cast<double>(pairs.size());
  r.per_frame_stereo = static_cast<double>(stereo) / static_cast<double>(pairs.size());
  r.totals = fe.health().totals;
  return r;
}

void Print(const char* name, const RunResult& r) {
  std::printf("--- detector %s: %zu EuRoC pairs 752x480, times per pair [ms]\n", name, r.frames);
  std::printf("  %-10s %8s %8s\n", "stage", "median", "max");
  const std::pair<const char*, const Series*> rows[] = {
      {"rectify", &r.rectify}, {"pyramid", &r.pyramid}, {"track", &r.track}, {"detect", &r.detect},
      {"match", &r.match},     {"reject", &r.reject},   {"total", &r.total}};
  for (const auto& row : rows) {
    std::printf("  %-10s %8.3f %8.3f\n", row.first, row.second->Median(), row.second->Max());
  }
  const FrontendCounters& c = r.totals;
  std::printf("  allocations per frame: %.3f (%llu in %zu frames)\n",
              static_cast<double>(r.allocations) / static_cast<double>(r.frames),
              static_cast<unsigned long long>(r.allocations), r.frames);
  std::printf("  features: detected %llu, tracked %llu, stereo matched %llu, mono %llu, "
              "per frame %.1f out (%.1f stereo)\n",
              static_cast<unsigned long long>(c.detected), static_cast<unsigned long long>(c.tracked),
              static_cast<unsigned long long>(c.stereo_matched), static_cast<unsigned long long>(c.mono),
              r.per_frame_output, r.per_frame_stereo);
  std::printf("  rejected: LK %llu (out %llu, texture %llu, diverged %llu), forward-backward %llu, "
              "invalid area %llu, stereo (score %llu, ambiguous %llu, left-right %llu, range %llu), "
              "RANSAC %llu, reprojection %llu, epipolar %llu; NMS suppressed %llu, cap drops %llu\n",
              static_cast<unsigned long long>(c.lk_out_of_image + c.lk_low_texture + c.lk_diverged),
              static_cast<unsigned long long>(c.lk_out_of_image), static_cast<unsigned long long>(c.lk_low_texture),
              static_cast<unsigned long long>(c.lk_diverged), static_cast<unsigned long long>(c.fb_rejected),
              static_cast<unsigned long long>(c.left_valid_area), static_cast<unsigned long long>(c.stereo_low_score),
              static_cast<unsigned long long>(c.stereo_ambiguous), static_cast<unsigned long long>(c.stereo_left_right),
              static_cast<unsigned long long>(c.stereo_out_of_range), static_cast<unsigned long long>(c.ransac_rejected),
              static_cast<unsigned long long>(c.reprojection_rejected), static_cast<unsigned long long>(c.epipolar_rejected),
              static_cast<unsigned long long>(c.nms_suppressed), static_cast<unsigned long long>(c.detect_cap_drops));
  using U = unsigned long long;
  std::printf("  work caps (docs/frontend.md): most per frame LK %llu iterations, ZNCC %llu, cells %llu, "
              "RANSAC %llu; frames capped: tracks %llu, LK %llu (%llu retries, %llu tracks), cells %llu, "
              "ZNCC %llu, RANSAC %llu\n",
              static_cast<U>(c.lk_iterations_max), static_cast<U>(c.zncc_evaluations_max),
              static_cast<U>(c.detect_cells_max), static_cast<U>(c.ransac_iterations_max),
              static_cast<U>(c.tracks_cap_frames), static_cast<U>(c.lk_cap_frames), static_cast<U>(c.lk_cap_retries),
              static_cast<U>(c.lk_cap_dropped), static_cast<U>(c.detect_cap_frames), static_cast<U>(c.zncc_cap_frames),
              static_cast<U>(c.ransac_cap_frames));
  std::printf("  map tracking: stored %llu, searched %llu, matched %llu, re-found %llu, rejected %llu, "
              "evicted %llu, dropped %llu; frames capped %llu\n",
              static_cast<U>(c.map_stored), static_cast<U>(c.map_searched), static_cast<U>(c.map_matched),
              static_cast<U>(c.map_refound), static_cast<U>(c.map_rejected), static_cast<U>(c.map_evicted),
              static_cast<U>(c.map_dropped), static_cast<U>(c.map_cap_frames));
  std::printf("  median track length: %.0f frames (ended and live tracks)\n", r.median_track_length);
  std::printf("  detection on the first frame (every grid cell empty): %.3f ms\n", r.first_frame_detect_ms);
  std::size_t worst = 0;
  for (std::size_t k = 0; k < r.total.v.size(); ++k) worst = r.total.v[k] > r.total.v[worst] ? k : worst;
  std::printf("  slowest frame %zu: rectify %.3f, pyramid %.3f, track %.3f, detect %.3f, match %.3f, "
              "reject %.3f, total %.3f ms; frame 1: total %.3f ms\n",
              worst, r.rectify.v[worst], r.pyramid.v[worst], r.track.v[worst], r.detect.v[worst],
              r.match.v[worst], r.reject.v[worst], r.total.v[worst], r.total.v.size() > 1 ? r.total.v[1] : 0.0);
}

// KITTI's left intrinsics with EuRoC-like radial-tangential distortion on both cameras and
// a 1-degree rotation of the right camera: a raw pair that needs the full remap.
StereoCalibration DistortedKitti(const StereoCalibration& k) {
  StereoCalibration c = k;
  c.rectified = false;
  c.source = StereoCalibration::Source::kNone;
  for (PinholeCamera* cam : {&c.left, &c.right}) {
    cam->k1 = -0.28;
    cam->k2 = 0.07;
    cam->p1 = 2e-4;
    cam->p2 = 2e-5;
  }
  const double a = 1.0 * 3.14159265358979323846 / 180.0;
  const SO3 R = SO3::Exp(Vec3(0.3 * a, a, 0.2 * a));
  c.T_right_left = SE3(R, k.T_right_left.translation());
  return c;
}

void RemapSection(const StereoCalibration& euroc, const std::vector<test::StereoPairImages>& pairs,
                  const std::string& kitti_root) {
  constexpr int kPasses = 5;
  std::string error;
  frontend::StereoRectification rect;
  bench::RemapCompareResult r;
  if (ComputeStereoRectification(euroc, &rect).ok() &&
      bench::CompareRemaps(rect, euroc, pairs, kPasses, &r, &error)) {
    bench::PrintRemapComparison("EuRoC V1_01, both cameras", r);
  } else {
    std::printf("--- remap, EuRoC: %s\n", error.c_str());
  }
  std::vector<test::StereoPairImages> kitti;
  if (!test::LoadKittiPairs(kitti_root, 0, &kitti, &error) || kitti.empty()) {
    std::printf("--- remap, KITTI seq 1: data not found (%s): skipped\n", error.c_str());
    return;
  }
  StereoCalibration kc;
  const Status st = LoadKittiCalibration((kitti_root + "/calib.txt").c_str(), kitti[0].left.width,
                                         kitti[0].left.height, &kc);
  frontend::StereoRectification krect;
  const StereoCalibration raw = DistortedKitti(kc);
  if (st.ok() && ComputeStereoRectification(raw, &krect).ok() &&
      bench::CompareRemaps(krect, raw, kitti, kPasses, &r, &error)) {
    bench::PrintRemapComparison("KITTI seq 1 through a distorted calibration, both cameras", r);
  } else {
    std::printf("--- remap, KITTI seq 1: %s %s\n", st.ToText().c_str, error.c_str());
  }
}

}  // namespace

int main() {
  const char* env = std::getenv("SWBA_DATA_DIR");
  const std::string root = std::string(env ? env : SWBA_SHARED_DATA_DIR) + "/euroc_v101_micro";
  // One core: the estimator's budget is for a single core of the board.
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  const bool pinned = sched_setaffinity(0, sizeof(set), &set) == 0;
  std::vector<test::StereoPairImages> pairs;
  int skipped = 0;
  std::string error;
  if (!test::LoadEurocPairs(root, 0, &pairs, &skipped, &error)) {
    std::printf("swba_frontend_bench: EuRoC data not found (%s): skipped\n", error.c_str());
    return 0;
  }
  StereoCalibration calib;
  const Status st = LoadEurocStereoCalibration((root + "/mav0/cam0/sensor.yaml").c_str(),
                                               (root + "/mav0/cam1/sensor.yaml").c_str(), &calib);
  if (!st.ok()) {
    std::fprintf(stderr, "calibration: %s\n", st.ToText().c_str);
    return 1;
  }
  {
    StereoFrontend fe;
    if (fe.Init(calib).ok()) {
      const StereoPinhole& m = fe.model();
      std::printf("rectified model: fx %.3f fy %.3f cx %.3f cy %.3f baseline %.5f m; "
                  "front-end memory %.2f MB (allocated at Init)\n",
                  m.fx, m.fy, m.cx, m.cy, m.baseline, static_cast<double>(fe.MemoryBytes()) / 1e6);
    }
  }
  std::printf("swba_frontend_bench: %zu EuRoC pairs loaded (%d listed rows skipped), %s\n",
              pairs.size(), skipped, pinned ? "pinned to CPU 0" : "not pinned");
  (void)RunOnce(calib, pairs, DetectorKind::kFast, &SteadyNowNs);  // warm-up: caches, page faults
  const RunResult fast = RunOnce(calib, pairs, DetectorKind::kFast, &SteadyNowNs);
  // The machine is shared: more passes, and per frame the fastest of three (the front-end
  // is deterministic, so every pass does identical work); wall clock and thread CPU time.
  const auto best_of_3 = [&](NowNsFn clock, const RunResult& first) {
    RunResult best = first;
    for (int pass = 0; pass < 2; ++pass) {
      const RunResult again = RunOnce(calib, pairs, DetectorKind::kFast, clock);
      Series* b[] = {&best.rectify, &best.pyramid, &best.track, &best.detect, &best.match, &best.reject, &best.total};
      const Series* a[] = {&again.rectify, &again.pyramid, &again.track, &again.detect, &again.match, &again.reject, &again.total};
      for (int i = 0; i < 7; ++i) {
        for (std::size_t k = 0; k < b[i]->v.size(); ++k) b[i]->v[k] = std::min(b[i]->v[k], a[i]->v[k]);
      }
      best.allocations += again.allocations;
    }
    best.frames = 3 * first.frames;
    return best;
  };
  const RunResult best = best_of_3(&SteadyNowNs, fast);
  const RunResult cpu_first = RunOnce(calib, pairs, DetectorKind::kFast, &ThreadCpuNs);
  const RunResult cpu = best_of_3(&ThreadCpuNs, cpu_first);
  const RunResult shi = RunOnce(calib, pairs, DetectorKind::kShiTomasi, &ThreadCpuNs);
  const RunResult fast_cpu_single = cpu_first;
  Print("FAST-9 (default), one pass", fast);
  const std::pair<const char*, const RunResult*> tables[] = {
      {"wall clock", &best}, {"thread CPU time", &cpu}};
  for (const auto& tab : tables) {
    const RunResult& b = *tab.second;
    std::printf("--- FAST-9, %s, per frame the fastest of 3 passes [ms]\n", tab.first);
    std::printf("  %-10s %8s %8s\n", "stage", "median", "max");
    const std::pair<const char*, const Series*> rows[] = {
        {"rectify", &b.rectify}, {"pyramid", &b.pyramid}, {"track", &b.track},
        {"detect", &b.detect},   {"match", &b.match},     {"reject", &b.reject},
        {"total", &b.total}};
    for (const auto& row : rows) {
      std::printf("  %-10s %8.3f %8.3f\n", row.first, row.second->Median(), row.second->Max());
    }
    std::size_t worst = 0;
    for (std::size_t k = 0; k < b.total.v.size(); ++k) worst = b.total.v[k] > b.total.v[worst] ? k : worst;
    std::printf("  slowest frame %zu: %.3f ms; allocations in the 3 passes: %llu\n", worst,
                b.total.v[worst], static_cast<unsigned long long>(b.allocations));
  }
  Print("FAST-9, thread CPU time, one pass", fast_cpu_single);
  Print("Shi-Tomasi, thread CPU time, one pass", shi);
  std::printf("detector choice (thread CPU time): FAST-9 full-frame detection %.3f ms vs "
              "Shi-Tomasi %.3f ms, median detect %.3f vs %.3f ms, median total %.3f vs %.3f ms; "
              "median track length %.0f vs %.0f frames\n",
              fast_cpu_single.first_frame_detect_ms, shi.first_frame_detect_ms,
              fast_cpu_single.detect.Median(), shi.detect.Median(), fast_cpu_single.total.Median(),
              shi.total.Median(), fast_cpu_single.median_track_length, shi.median_track_length);
  const std::pair<const char*, const RunResult*> runs[] = {
      {"wall clock, one pass", &fast}, {"wall clock, fastest of 3", &best},
      {"thread CPU time, fastest of 3", &cpu}};
  for (const auto& run : runs) {
    const double med = run.second->total.Median(), mx = run.second->total.Max();
    std::printf("targets (FAST-9, %s): median %.3f ms (< 4 ms: %s), max %.3f ms (< 8 ms: %s), "
                "allocations per frame %.3f (0: %s)\n",
                run.first, med, med < 4.0 ? "met" : "MISSED", mx, mx < 8.0 ? "met" : "MISSED",
                static_cast<double>(run.second->allocations) / static_cast<double>(run.second->frames),
                run.second->allocations == 0 ? "met" : "MISSED");
  }
  RemapSection(calib, pairs, std::string(env ? env : SWBA_SHARED_DATA_DIR) + "/kitti_seq1");
  return 0;
}
