// The worst-case frame model (worst_case.hpp): the shapes of the estimator's stages at a
// configuration's capacities, the front-end's work at its caps, times the unit costs.
#include "firmware_like/timing/worst_case.hpp"

#include <algorithm>
#include <cmath>

#include "estimator/frontend/image_ops.hpp"
#include "firmware_like/timing/op_model.hpp"

namespace swba::timing {
namespace {

double Ms(double units, double ns_per_unit) { return units * ns_per_unit * 1e-6; }

BaShape BaBoundShape(const WorkShape& w) {
  const double k = w.keyframes, f = w.features;
  BaShape s;
  s.poses = k;
  s.free_poses = k - 1;
  s.landmarks = w.landmarks;
  // A keyframe attaches at most one frame's observations: O <= K * features.
  s.observations = k * f;
  s.free_observations = (k - 1) * f;
  // sum_j k_j (k_j - 1) / 2 with sum_j k_j = O_f and k_j <= N_f is largest when every
  // landmark is seen by every free keyframe: O_f (N_f - 1) / 2.
  s.pairs = s.free_observations * (s.free_poses - 1) / 2;
  s.relative = 2.0 * (k - 1);  // motion model + odometry per consecutive pair
  s.prior_poses = k - 1;
  s.iterations = w.solver_iterations;  // the cap
  s.accepted = w.solver_iterations;    // every step accepted: each one relinearizes
  return s;
}

TrackShape TrackBoundShape(const WorkShape& w) {
  TrackShape t;
  t.observations = w.features;
  t.iterations = w.tracking_iterations;
  // Initial cost (twice when the start is invalid), up to 8 attempts per iteration, the gate.
  t.cost_evals = 2 + 8.0 * w.tracking_iterations + 1;
  return t;
}

KeyframeShape KeyframeBoundShape(const WorkShape& w) {
  const double k = w.keyframes, f = w.features, m = k - 1;
  KeyframeShape s;
  s.features = f;
  s.pool = w.landmarks;
  s.window_obs = k * f;
  // Folded with keyframe 0: at most the landmarks it sees, each with at most K - 1
  // observations (one the newest keyframe does not have, or it would be kept).
  s.folded_obs = f * m;
  s.folded_pairs = f * m * m;
  s.new_landmarks = f;
  s.keyframes = k;
  return s;
}

FrontendCapacity Capacity(const WorkShape& w) {
  FrontendCapacity c;
  c.width = w.width;
  c.height = w.height;
  c.levels = w.pyramid_levels;
  c.remap = true;  // the pass-through copy is cheaper per pixel: the remap is the bound
  c.cell_px = w.grid_cell_px;
  c.features = w.features;
  c.lk_calls_per_track = 5;
  c.max_disparity = w.max_disparity_px;
  c.lk_iterations = w.lk_iterations;
  c.relocalisation = w.relocalisation;
  c.map_tracking = w.map_tracking;
  c.lk_cap = w.lk_cap;
  c.detect_cells_cap = w.detect_cells_cap;
  c.zncc_cap = w.zncc_cap;
  c.ransac_cap = w.ransac_cap;
  return c;
}

}  // namespace

UnitCosts ProjectCosts(const UnitCosts& h, const Rates& host, const Rates& target) {
  const auto f = [&](CostKind k) {
    switch (k) {
      case CostKind::kMem: return target.mem_bytes_per_s > 0 ? host.mem_bytes_per_s / target.mem_bytes_per_s : 1.0;
      case CostKind::kInt: return target.pixel_ops_per_s > 0 ? host.pixel_ops_per_s / target.pixel_ops_per_s : 1.0;
      case CostKind::kF64: return target.flops_per_s > 0 ? host.flops_per_s / target.flops_per_s : 1.0;
    }
    return 1.0;
  };
  UnitCosts t;
  t.remap_px = h.remap_px * f(CostKind::kInt);  // compact-map remap: instruction-bound
  t.pyramid_px = h.pyramid_px * f(CostKind::kMem);
  t.fast_px = h.fast_px * f(CostKind::kInt);
  t.lk_call = h.lk_call * f(CostKind::kInt);
  t.shift_sample = h.shift_sample * f(CostKind::kInt);
  t.zncc_match = h.zncc_match * f(CostKind::kInt);
  t.reloc = h.reloc * f(CostKind::kInt);
  t.ransac_flop = h.ransac_flop * f(CostKind::kF64);
  t.bookkeeping_flop = h.bookkeeping_flop * f(CostKind::kF64);
  t.tracking_flop = h.tracking_flop * f(CostKind::kF64);
  t.ba_flop = h.ba_flop * f(CostKind::kF64);
  t.marg_flop = h.marg_flop * f(CostKind::kF64);
  return t;
}

double MemSlowdown(double dram_share) {
  const double u = std::clamp(dram_share, 0.0, kMaxDramShare);
  return 1.0 / (1.0 - u);
}

void RescueSearch(int width, int height, int levels, int max_shift_px, int* r, int* stride, int* top_w,
                  int* top_h) {
  const int top = std::max(levels, 1) - 1, scale = 1 << top;
  *top_w = width >> top;
  *top_h = height >> top;
  *r = std::clamp(std::min((max_shift_px + scale - 1) / scale, (std::min(*top_w, *top_h) - 8) / 4), 1,
                  frontend::kMaxGlobalShift);
  *stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(*top_w * *top_h) / 3000.0)));
}

StageBounds WorstCase(const WorkShape& w, const UnitCosts& u, double mem_slowdown) {
  const FrontendCapacity c = Capacity(w);
  StageBounds b;
  b.rectify = Ms(RectifyUnits(c), u.remap_px);  // reads the images only (rectifier.hpp)
  b.pyramid = Ms(PyramidUnits(c), u.pyramid_px) * mem_slowdown;
  // LK: the capacities' count in the cap's unit (an iteration, + 1 per level template), or
  // the cap when lower; a unit costs what one of the reference call's 44 costs (the patch
  // is 9x9 on every level, so an iteration costs the same on each).
  b.lk_units = Capped(TrackCalls(c) * LkCallUnits(c), c.lk_cap);
  b.lk_calls = b.lk_units / kLkReferenceUnits;
  b.lk = Ms(b.lk_calls, u.lk_call);
  int r = 0, stride = 0, top_w = 0, top_h = 0;
  RescueSearch(static_cast<int>(w.width), static_cast<int>(w.height), w.pyramid_levels, w.rescue_max_shift_px, &r,
               &stride, &top_w, &top_h);
  b.shift_samples = ShiftSamples(top_w, top_h, r, stride);
  b.shift = Ms(b.shift_samples, u.shift_sample);
  // Relocalisation: FAST over every pixel for its query set, its descriptors and matching.
  b.reloc = c.relocalisation ? Ms(c.width * c.height, u.fast_px) + Ms(1, u.reloc) : 0.0;
  // Stereo: the ZNCC cap's full-range matches (any of them may run inside the tracking);
  // uncapped, the new features' and the relocalisation's.
  b.match_calls = c.zncc_cap > 0 ? MatchCalls(c) : MatchCalls(c) * (c.relocalisation ? 2 : 1);
  b.zncc = Ms(b.match_calls, u.zncc_match);
  b.motion_flops = RejectFlops(c.features, 0, MotionHypotheses(c)) + RejectFlops(c.features, 0, 0);
  b.motion = Ms(b.motion_flops, u.ransac_flop);
  b.track = b.lk + b.shift + b.reloc + b.motion + b.zncc;
  b.detect_px = DetectUnits(c);
  // DetectNew also runs map tracking's search: at most one k_brief unit (op_model.hpp).
  b.map_search = c.map_tracking ? Ms(1, u.reloc) : 0.0;
  b.detect = Ms(b.detect_px, u.fast_px) + b.map_search;
  b.match = b.zncc;
  b.reject_flops = RejectFlops(c.features, 0, RejectHypotheses(c));
  b.reject = Ms(b.reject_flops, u.ransac_flop);
  b.fe_total = b.rectify + b.pyramid + b.track + b.detect + b.match + b.reject - b.zncc;  // the ZNCC bound once
  b.tracking_flops = TrackFlops(TrackBoundShape(w));
  b.ba_flops = SolveFlops(BaBoundShape(w));
  b.marg_flops = MarginalizeDenseFlops(6.0 * w.keyframes, 6);
  b.bookkeeping_flops = KeyframeBookkeepingFlops(KeyframeBoundShape(w));
  b.tracking = Ms(b.tracking_flops, u.tracking_flop);
  b.window_ba = Ms(b.ba_flops, u.ba_flop);
  b.marginalization = Ms(b.marg_flops, u.marg_flop);
  b.bookkeeping = Ms(b.bookkeeping_flops, u.bookkeeping_flop);
  b.keyframe = b.bookkeeping + b.tracking + b.marginalization + b.window_ba;
  b.frame = b.fe_total + b.keyframe;
  return b;
}

}  // namespace swba::timing
