// swba_timing and the worst-case frame model: see timing_model.hpp.
#include "timing_model.hpp"

#include <cstdio>

#include "estimator/core/capacities.hpp"
#include "timing_internal.hpp"

namespace swba::timing {

WorkShape ToolShape() {
  const frontend::FrontendConfig cfg = internal::ToolFrontendConfig();
  WorkShape s;
  s.width = internal::kFrontendWidth;
  s.height = internal::kFrontendHeight;
  s.pyramid_levels = cfg.pyramid_levels;
  s.lk_iterations = cfg.lk.max_iterations;
  s.grid_cell_px = cfg.grid_cell_px;
  s.features = static_cast<int>(kMaxFeatures);
  s.keyframes = static_cast<int>(kMaxKeyframes);
  s.landmarks = static_cast<int>(kMaxLandmarks);
  s.max_disparity_px = cfg.stereo.max_disparity_px;
  s.rescue_max_shift_px = cfg.rescue_max_shift_px;
  s.relocalisation = cfg.relocalisation;
  s.solver_iterations = 10;    // WindowConfig::window_solver.max_iterations
  s.tracking_iterations = 10;  // WindowConfig::tracking_iterations
  s.lk_cap = cfg.max_lk_iterations;
  s.detect_cells_cap = cfg.max_detect_cells;
  s.zncc_cap = cfg.max_zncc_evaluations;
  s.ransac_cap = cfg.max_ransac_iterations;
  return s;
}

WorkShape Uncapped(WorkShape s) {
  s.lk_cap = s.detect_cells_cap = s.zncc_cap = s.ransac_cap = 0;
  return s;
}

UnitCosts HostCosts(const Report& r) {
  UnitCosts u;
  for (const KernelResult& k : r.kernels) {
    const double v = k.upper;
    if (k.name == "k_remap") u.remap_px = v;
    if (k.name == "k_pyramid") u.pyramid_px = v;
    if (k.name == "k_fast") u.fast_px = v;
    if (k.name == "k_lk") u.lk_call = v;
    if (k.name == "k_shift") u.shift_sample = v;
    if (k.name == "k_match") u.zncc_match = v;
    if (k.name == "k_ransac150") u.ransac_flop = v;
    if (k.name == "k_brief") u.reloc = v;
    if (k.name == "k_chol54x20") u.bookkeeping_flop = v;
    if (k.name == "k_track150") u.tracking_flop = v;
    if (k.name == "k_ba10x150") u.ba_flop = v;
    if (k.name == "k_marg48") u.marg_flop = v;
  }
  return u;
}

namespace {
Rates TargetRates(const Report& r, const Target& t) {
  Rates x;
  x.flops_per_s = t.flops_per_s > 0 ? t.flops_per_s : r.host_flops_per_s;
  x.pixel_ops_per_s = t.pixel_ops_per_s > 0 ? t.pixel_ops_per_s : r.host_pixel_ops_per_s;
  x.mem_bytes_per_s = t.mem_bytes_per_s > 0 ? t.mem_bytes_per_s : r.host_mem_bytes_per_s;
  return x;
}
}  // namespace

UnitCosts ProjectHostCosts(const Report& r, const UnitCosts& h, const Target& t) {
  Rates host;
  host.flops_per_s = r.host_flops_per_s;
  host.pixel_ops_per_s = r.host_pixel_ops_per_s;
  host.mem_bytes_per_s = r.host_mem_bytes_per_s;
  return ProjectCosts(h, host, TargetRates(r, t));
}

UnitCosts TargetCosts(const Report& r, const Target& t) { return ProjectHostCosts(r, HostCosts(r), t); }

bool FitHostCosts(const Report& r, UnitCosts* costs, std::vector<std::string>* notes) {
  *costs = HostCosts(r);
  bool trusted = true;
  for (const StageResult& s : r.stages) {
    if (s.worst_ms <= 0) continue;
    if (!s.bound_tight()) trusted = false;
    if (s.bound_holds()) continue;
    double* k = nullptr;
    if (s.name == "fe_rectify") k = &costs->remap_px;
    if (s.name == "fe_pyramid") k = &costs->pyramid_px;
    if (s.name == "fe_detect") k = &costs->fast_px;
    if (s.name == "fe_reject") k = &costs->ransac_flop;
    if (s.name == "tracking") k = &costs->tracking_flop;
    if (s.name == "window_ba") k = &costs->ba_flop;
    if (s.name == "marginalization") k = &costs->marg_flop;
    if (k == nullptr || s.bound_ms <= 0) {
      trusted = false;
      continue;
    }
    const double f = s.worst_ms / s.bound_ms;
    *k *= f;
    char b[200];
    std::snprintf(b, sizeof(b), "%s: bound %.3f ms below its worst case %.3f ms: its kernel's cost x %.4f for the fit",
                  s.name.c_str(), s.bound_ms, s.worst_ms, f);
    notes->push_back(b);
  }
  const double fr = r.frame_measured_max_ms > 0 ? r.frame_bound_ms / r.frame_measured_max_ms : 0;
  return trusted && fr >= 1.0 && fr <= 2.0;
}

double KindFactor(const Report& r, const Target& t, const std::string& kind) {
  const Rates x = TargetRates(r, t);
  if (kind == "f64") return r.host_flops_per_s / x.flops_per_s;
  if (kind == "mem") return r.host_mem_bytes_per_s / x.mem_bytes_per_s;
  return r.host_pixel_ops_per_s / x.pixel_ops_per_s;
}

double StageMs(const StageBounds& b, const std::string& s) {
  if (s == "fe_rectify") return b.rectify;
  if (s == "fe_pyramid") return b.pyramid;
  if (s == "fe_track") return b.track;
  if (s == "fe_detect") return b.detect;
  if (s == "fe_match") return b.match;
  if (s == "fe_reject") return b.reject;
  if (s == "fe_total") return b.fe_total;
  if (s == "tracking") return b.tracking;
  if (s == "window_ba") return b.window_ba;
  if (s == "marginalization") return b.marginalization;
  if (s == "estimator_keyframe") return b.keyframe;
  return 0.0;
}

std::string SecondCoreText(const Report& r, const Target& t) {
  char b[900];
  if (!r.second_core.enabled) {
    std::snprintf(b, sizeof(b), "second core: not accounted (--second-core-share 0)\n");
    return b;
  }
  const double slow = MemSlowdown(r.second_core.dram_share);
  const StageBounds base = WorstCase(ToolShape(), TargetCosts(r, t), 1.0);
  const double used = t.dram_bytes_per_s * r.second_core.dram_share;
  std::snprintf(b, sizeof(b),
                "second core: global-correction thread (pose graph + loop detector) on core %d, below the loop's "
                "priority (SCHED_OTHER or a lower SCHED_FIFO): no CPU time of core 0\n"
                "  DRAM: it uses %.0f%% of the bandwidth (%s%.3g B/s of %.3g B/s published for %s); the loop's "
                "memory-bound stage gets the rest: fe_pyramid x %.2f (+%.3f ms on %s)\n",
                r.second_core.core, 100.0 * r.second_core.dram_share, t.dram_bytes_per_s > 0 ? "" : "unknown: ",
                used, t.dram_bytes_per_s, t.name.c_str(), slow, base.pyramid * (slow - 1.0),
                t.name.c_str());
  return b;
}

}  // namespace swba::timing
