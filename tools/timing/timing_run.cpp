// swba_timing's engine (see timing_run.hpp and docs/timing_budget.md): Run drives the
// stages (timing_stages.cpp), then sets each stage's bound (its work at the capacities x
// the worst measured cost per unit of the kernel of that loop, op_model.hpp), projects
// measurement and bound onto the target, checks the bounds and gives the verdict.
#include "timing_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "estimator/core/capacities.hpp"
#include "icount_model.hpp"
#include "timing_internal.hpp"
#include "timing_model.hpp"

namespace swba::timing {

using internal::CalibrationKernels;
using internal::CpuNow;
using internal::FrontendBoundCapacity;
using internal::FrontendUncappedMs;
using internal::FrontendSeries;
using internal::MedianRate;
using internal::SummarizeKernel;
using internal::ToolFrontendConfig;

namespace {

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

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}



void SetStage(StageResult* s, const char* name, const char* unit, const char* kind) {
  s->name = name;
  s->unit = unit;
  s->kind = kind;
}

// Reference rates of this machine (the target files' units), medians of back-to-back runs;
// a target rate left at 0 is the host's.
void MeasureReferenceRates(const RunOptions& o, Report* rep) {
  const int cal_reps = o.quick ? 5 : 41;
  std::vector<std::uint8_t> copy_a, copy_b;
  rep->host_flops_per_s = MedianRate(cal_reps, [] { return CholeskyRef(&CpuNow); });
  rep->host_pixel_ops_per_s = MedianRate(cal_reps, [] { return CorrelationRef(&CpuNow, 300); });
  rep->host_mem_bytes_per_s = MedianRate(cal_reps, [&] { return CopyRef(&CpuNow, &copy_a, &copy_b); });
  rep->target = o.target;
  if (rep->target.flops_per_s <= 0) rep->target.flops_per_s = rep->host_flops_per_s;
  if (rep->target.pixel_ops_per_s <= 0) rep->target.pixel_ops_per_s = rep->host_pixel_ops_per_s;
  if (rep->target.mem_bytes_per_s <= 0) rep->target.mem_bytes_per_s = rep->host_mem_bytes_per_s;
}


// Every stage's bound is the worst-case frame model's (firmware_like/timing/worst_case.hpp)
// at the tool's shape with this run's unit costs (the kernels' upper quartiles): the
// front-end's work at the capacities, limited by its per-frame work caps
// (FrontendConfig::max_*); the estimator's FLOPs at the capacities x the cost per FLOP of
// each stage's own code on a smaller shape. The same model at the capacities alone (no
// caps) is kept for the comparison in the report (StageResult::uncapped_bound_ms).
void SetFrontendBounds(const UnitCosts& u, FrontendSeries* fs) {
  const WorkShape shape = ToolShape();
  const StageBounds b = WorstCase(shape, u);
  const StageBounds nb = WorstCase(Uncapped(shape), u);
  char t[400];
  SetStage(&fs->rectify, "fe_rectify", "px", "int");
  fs->rectify.bound_ops = b.rectify / (u.remap_px * 1e-6);
  fs->rectify.bound_ms = b.rectify;
  fs->rectify.uncapped_bound_ms = nb.rectify;
  std::snprintf(t, sizeof(t), "%.0f remapped px x %.3f ns", fs->rectify.bound_ops, u.remap_px);
  fs->rectify.model = t;
  SetStage(&fs->pyramid, "fe_pyramid", "px", "mem");
  fs->pyramid.bound_ops = b.pyramid / (u.pyramid_px * 1e-6);
  fs->pyramid.bound_ms = b.pyramid;
  fs->pyramid.uncapped_bound_ms = nb.pyramid;
  std::snprintf(t, sizeof(t), "%.0f output px x %.3f ns", fs->pyramid.bound_ops, u.pyramid_px);
  fs->pyramid.model = t;
  // TrackPrevious also runs the relocalisation (FAST over the half cells: every pixel once;
  // its descriptors; its full-range matches) and the motion passes' RANSAC fits and stereo
  // searches: any of the frame's ZNCC evaluations may run there, so the ZNCC bound enters
  // both fe_track and fe_match, and fe_total once.
  SetStage(&fs->track, "fe_track", "call", "int");
  fs->track.bound_ops = b.lk_calls;
  fs->track.bound_ms = b.track;
  fs->track.uncapped_bound_ms = nb.track;
  std::snprintf(t, sizeof(t),
                "min(cap %.0f, %.0f) LK iterations = %.0f full-depth calls x %.0f ns + %.0f shift samples x %.3f ns "
                "+ relocalisation %.3f ms (FAST px, k_brief) + motion fits %.3g FLOP + the ZNCC bound",
                shape.lk_cap, nb.lk_units, b.lk_calls, u.lk_call, b.shift_samples, u.shift_sample, b.reloc,
                b.motion_flops);
  fs->track.model = t;
  SetStage(&fs->detect, "fe_detect", "px", "int");
  fs->detect.bound_ops = b.detect_px;
  fs->detect.bound_ms = b.detect;
  fs->detect.uncapped_bound_ms = nb.detect;
  std::snprintf(t, sizeof(t), "%.0f FAST px (cell cap %.0f) x %.3f ns + map search %.3f ms (k_brief)", b.detect_px,
                shape.detect_cells_cap, u.fast_px, b.map_search);
  fs->detect.model = t;
  SetStage(&fs->match, "fe_match", "match", "int");
  fs->match.bound_ops = b.match_calls;
  fs->match.bound_ms = b.match;
  fs->match.uncapped_bound_ms = nb.match;
  std::snprintf(t, sizeof(t), "ZNCC cap %.0f = %.1f full-range matches (%.0f ZNCC probes each) x %.0f ns", shape.zncc_cap,
                b.match_calls, 2.0 * shape.max_disparity_px, u.zncc_match);
  fs->match.model = t;
  SetStage(&fs->reject, "fe_reject", "flop", "f64");
  fs->reject.bound_ops = b.reject_flops;
  fs->reject.bound_ms = b.reject;
  fs->reject.uncapped_bound_ms = nb.reject;
  std::snprintf(t, sizeof(t), "%.3g FLOP (%.0f hypotheses) x %.4f ns (k_ransac150)", b.reject_flops,
                RejectHypotheses(FrontendBoundCapacity(ToolFrontendConfig())), u.ransac_flop);
  fs->reject.model = t;
  SetStage(&fs->total, "fe_total", "sum", "int");
  fs->total.bound_ops = -1;
  fs->total.bound_ms = b.fe_total;
  fs->total.uncapped_bound_ms = nb.fe_total;
  fs->total.model = "sum of the front-end stages, the ZNCC bound (in fe_track and fe_match) once";
}

void SetEstimatorBounds(const UnitCosts& u, StageResult* tracking, StageResult* ba, StageResult* marg,
                        StageResult* kf) {
  char t[400];
  const StageBounds b = WorstCase(ToolShape(), u);
  tracking->bound_ops = b.tracking_flops;
  ba->bound_ops = b.ba_flops;
  marg->bound_ops = b.marg_flops;
  kf->bound_ops = b.bookkeeping_flops + b.tracking_flops + b.marg_flops + b.ba_flops;
  tracking->bound_ms = b.tracking;
  ba->bound_ms = b.window_ba;
  marg->bound_ms = b.marginalization;
  kf->bound_ms = b.keyframe;
  const auto flop_model = [&](StageResult* s, double ns, const char* kernel) {
    s->kind = "f64";
    std::snprintf(t, sizeof(t), "%.3g FLOP x %.4f ns (%s)", s->bound_ops, ns, kernel);
    s->model = t;
  };
  flop_model(tracking, u.tracking_flop, "k_track150");
  flop_model(ba, u.ba_flop, "k_ba10x150");
  flop_model(marg, u.marg_flop, "k_marg48");
  kf->kind = "f64";
  std::snprintf(t, sizeof(t), "bookkeeping %.3g FLOP x %.4f ns (k_chol54x20) + the tracking, marginalization and window_ba bounds",
                b.bookkeeping_flops, u.bookkeeping_flop);
  kf->model = t;
}

// Every stage's statistics and projection onto the target, in the report's order, and the
// front-end's counts as a note.
void FinishStages(const RunOptions& o, FrontendSeries* fs, StageResult* tracking, StageResult* ba,
                  StageResult* marg, StageResult* kf, Report* rep) {
  std::vector<StageResult*> all = {&fs->rectify, &fs->pyramid, &fs->track, &fs->detect, &fs->match,
                                   &fs->reject, &fs->total, tracking, ba, marg, kf};
  for (StageResult* s : all) {
    if (o.wall_clock) std::swap(s->ms, s->wall_ms);  // check against wall time (on the board)
    Summarize(s);
    rep->stages.push_back(*s);
  }
  // The projection: the model with the target's unit costs (and the second core's DRAM
  // share on the memory-bound stages), at least the measured worst case scaled alike.
  const Projection p = ProjectOnto(*rep, rep->target);
  for (std::size_t i = 0; i < all.size(); ++i) {
    all[i]->target_ms = p.stage_ms[i];
    rep->stages[i].target_ms = p.stage_ms[i];
  }
  char b[400];
  std::snprintf(b, sizeof(b),
                "front-end: at most %.0f tracked, %.0f detected, %.0f stereo, %.0f out per frame; "
                "%llu rescue runs recovering %llu tracks, %llu LK divergences, %llu round-trip rejections",
                fs->tracked_max, fs->detected_max, fs->stereo_max, fs->output_max,
                static_cast<unsigned long long>(fs->rescue_runs), static_cast<unsigned long long>(fs->rescue_recovered),
                static_cast<unsigned long long>(fs->lk_diverged), static_cast<unsigned long long>(fs->fb_rejected));
  rep->notes.push_back(b);
  std::snprintf(b, sizeof(b),
                "front-end work caps: at most %.0f LK iterations and %.0f ZNCC evaluations per frame; "
                "%llu relocalisation runs; LK cap bound in %llu frames (%llu retries not run, %llu tracks "
                "without an attempt); ZNCC cap bound in %llu frames",
                fs->lk_iterations_max, fs->zncc_max, static_cast<unsigned long long>(fs->relocalisation_runs),
                static_cast<unsigned long long>(fs->lk_cap_frames), static_cast<unsigned long long>(fs->lk_cap_retries),
                static_cast<unsigned long long>(fs->lk_cap_dropped), static_cast<unsigned long long>(fs->zncc_cap_frames));
  rep->notes.push_back(b);
}

// The worst-case frame (the front-end's worst plus the estimator's worst keyframe), its
// margin and verdict, and the check of every bound against its measured worst case.
void SetFrameVerdict(const RunOptions& o, const FrontendSeries& fs, const StageResult& kf, Report* rep) {
  char b[400];
  rep->frame_measured_max_ms = fs.total.worst_ms + kf.worst_ms;
  rep->frame_raw_max_ms = fs.total.max_ms + kf.max_ms;
  rep->frame_bound_ms = fs.total.bound_ms + kf.bound_ms;
  rep->frame_target_ms = fs.total.target_ms + kf.target_ms;
  rep->margin_ms = rep->budget_ms - rep->frame_target_ms;
  rep->pass = !o.emulated && rep->margin_ms >= 0.0;
  rep->bounds_valid = true;
  for (const StageResult& s : rep->stages) {
    if (s.worst_ms <= 0) continue;
    if (!s.bound_holds()) {
      rep->bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: %s: bound %.3f ms is below the measured worst case %.3f ms (ratio %.2f)",
                    s.name.c_str(), s.bound_ms, s.worst_ms, s.ratio());
      rep->notes.push_back(b);
    } else if (!s.bound_tight()) {
      rep->bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: %s: bound %.3f ms is %.2fx the measured worst case %.3f ms (more than 2x)",
                    s.name.c_str(), s.bound_ms, s.ratio(), s.worst_ms);
      rep->notes.push_back(b);
    }
  }
  {
    const double fr = rep->frame_measured_max_ms > 0 ? rep->frame_bound_ms / rep->frame_measured_max_ms : 0;
    if (fr < 1.0 || fr > 2.0) {
      rep->bounds_valid = false;
      std::snprintf(b, sizeof(b), "BOUND VIOLATED: frame: bound %.3f ms against the measured worst case %.3f ms (ratio %.2f)",
                    rep->frame_bound_ms, rep->frame_measured_max_ms, fr);
      rep->notes.push_back(b);
    }
  }
}

std::string ReportJson(const RunOptions& o, const Report& rep) {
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
       << ",\"uncapped_bound_ms\":" << Num(s.uncapped_bound_ms)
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
  js << "],\"second_core\":{\"enabled\":" << (rep.second_core.enabled ? "true" : "false")
     << ",\"core\":" << rep.second_core.core << ",\"dram_share\":" << Num(rep.second_core.dram_share)
     << ",\"mem_slowdown\":" << Num(rep.second_core.enabled ? MemSlowdown(rep.second_core.dram_share) : 1.0)
     << ",\"dram_bytes_per_s\":" << Num(rep.target.dram_bytes_per_s) << "}";
  js << ",\"bounds_valid\":" << (rep.bounds_valid ? "true" : "false") << ",\"frame\":{\"measured_max_ms\":" << Num(rep.frame_measured_max_ms) << ",\"raw_max_ms\":" << Num(rep.frame_raw_max_ms)
     << ",\"bound_ms\":" << Num(rep.frame_bound_ms) << ",\"target_ms\":" << Num(rep.frame_target_ms)
     << ",\"uncapped_fe_bound_ms\":" << Num(FrontendUncappedMs(rep))
     << ",\"margin_ms\":" << Num(rep.margin_ms) << "},\"verdict\":\""
     << (o.emulated ? "N/A" : (rep.pass ? "PASS" : "FAIL")) << "\"}";
  return js.str();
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
    } else if (key == "dram_bytes_per_s") {
      ok = number(&r.dram_bytes_per_s);
    } else if (key == "fit_rate_hz") {
      ok = number(&r.fit_rate_hz);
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
  Report rep;
  rep.clock = o.wall_clock ? "wall clock (steady_clock)" : "thread CPU time (CLOCK_THREAD_CPUTIME_ID)";
  rep.budget_ms = o.budget_ms;
  rep.rate_hz = o.rate_hz;
  rep.emulated = o.emulated;
  rep.second_core = o.second_core;
  const auto log = [&](const char* what) {
    if (o.verbose) std::fprintf(stderr, "swba_timing: %s\n", what);
  };
  log("measuring this machine's reference rates");
  MeasureReferenceRates(o, &rep);
  CalibrationKernels kc;  // repeated between the estimator stages' samples

  log("front-end");
  FrontendSeries fs;
  internal::RunFrontend(o, &fs, &rep.notes);
  for (KernelResult* k : {&fs.remap, &fs.pyr, &fs.fast, &fs.lk, &fs.shift, &fs.zncc, &fs.ransac, &fs.brief}) {
    SummarizeKernel(k);
  }
  log("pose-only tracking");
  StageResult tracking = internal::RunTrackingStage(o, &kc, &rep.notes);
  log("window bundle adjustment");
  StageResult ba = internal::RunWindowBaStage(o, &kc, &rep.notes);
  log("dense marginalization");
  StageResult marg = internal::RunMarginalizationStage(o, &kc);
  log("sliding-window keyframe frames");
  StageResult kf = internal::RunKeyframeStage(o, &kc, &rep.notes);

  for (KernelResult* k : {&kc.chol, &kc.chol_big, &kc.trk_cal, &kc.ba_cal, &kc.marg_cal}) SummarizeKernel(k);
  rep.kernels = {fs.remap, fs.pyr, fs.fast, fs.lk, fs.shift, fs.zncc, fs.ransac, fs.brief,
                 kc.chol, kc.chol_big, kc.trk_cal, kc.ba_cal, kc.marg_cal};
  const UnitCosts costs = HostCosts(rep);
  SetFrontendBounds(costs, &fs);
  SetEstimatorBounds(costs, &tracking, &ba, &marg, &kf);
  FinishStages(o, &fs, &tracking, &ba, &marg, &kf, &rep);
  SetFrameVerdict(o, fs, kf, &rep);
  if (o.emulated) {
    rep.notes.push_back("EMULATED (qemu): the timings are meaningless; correctness run only, no verdict");
  }
  rep.json = ReportJson(o, rep);
  return rep;
}

Projection ProjectOnto(const Report& r, const Target& t) {
  const double slow = r.second_core.enabled ? MemSlowdown(r.second_core.dram_share) : 1.0;
  const UnitCosts tc = TargetCosts(r, t);
  const StageBounds b = WorstCase(ToolShape(), tc, slow);
  const StageBounds nb = WorstCase(Uncapped(ToolShape()), tc, slow);
  const auto measured = [&](const StageResult& s) {
    return s.worst_ms * KindFactor(r, t, s.kind) * (s.kind == "mem" ? slow : 1.0);
  };
  Projection p;
  double fe = b.fe_total, fe_uncapped = nb.fe_total, fe_total_max = 0, kf = 0;
  for (const StageResult& s : r.stages) {
    const double v = std::max(StageMs(b, s.name), measured(s));
    p.stage_ms.push_back(v);
    if (s.name == "fe_total") {
      fe_total_max = measured(s);
    } else if (s.name == "estimator_keyframe") {
      kf = v;
    }
  }
  for (std::size_t i = 0; i < r.stages.size(); ++i) {
    if (r.stages[i].name == "fe_total") p.stage_ms[i] = std::max(fe, fe_total_max);
  }
  p.name = t.name;
  p.frame_ms = std::max(fe, fe_total_max) + kf;
  p.uncapped_frame_ms = std::max(fe_uncapped, fe_total_max) + kf;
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
  const Projection self = ProjectOnto(r, r.target);
  std::snprintf(b, sizeof(b),
                "  (the front-end bound at the capacities alone, without the work caps: %.3f ms on this machine, "
                "%.3f ms projected: the caps make it %.2fx)\n",
                FrontendUncappedMs(r), self.uncapped_frame_ms,
                self.uncapped_frame_ms > 0 ? self.frame_ms / self.uncapped_frame_ms : 0.0);
  os << b;
  os << SecondCoreText(r, r.target);
  for (const std::string& n : r.notes) os << "  note: " << n << "\n";
  return os.str();
}

}  // namespace swba::timing

// The bound formulas for icount_model.cpp, which feeds them other per-unit costs.
namespace swba::timing::internal {
void ApplyFrontendBounds(const UnitCosts& u, FrontendSeries* fs) { SetFrontendBounds(u, fs); }
void ApplyEstimatorBounds(const UnitCosts& u, StageResult* tracking, StageResult* ba, StageResult* marg,
                          StageResult* kf) {
  SetEstimatorBounds(u, tracking, ba, marg, kf);
}
}  // namespace swba::timing::internal
