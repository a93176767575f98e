// FindRevisits: the ground-truth revisits of a pose sequence (sim_revisits.hpp).
#include "drivers/sim/sim_revisits.hpp"

#include <cmath>

namespace swba::drivers {
namespace {

// Appends an event, or counts it when `out` is full.
void Emit(const RevisitEvent& e, RevisitEvent* out, std::size_t capacity, RevisitResult* result) noexcept {
  if (result->events < capacity) out[result->events++] = e;
  else ++result->overflow;
}

}  // namespace

RevisitResult FindRevisits(const RigPose* poses, std::size_t n, const RevisitCriteria& criteria,
                           RevisitEvent* out, std::size_t capacity) noexcept {
  RevisitResult result;
  if (poses == nullptr || criteria.min_gap_frames == 0) return result;
  const double max_d2 = criteria.max_distance_m * criteria.max_distance_m;
  for (std::size_t j = criteria.min_gap_frames; j < n; ++j) {
    const std::size_t before = result.events + result.overflow;
    bool in_run = false;
    RevisitEvent best;
    for (std::size_t i = 0; i + criteria.min_gap_frames <= j; ++i) {
      const double d2 = (poses[j].position_w - poses[i].position_w).squaredNorm();
      double angle = 0.0;
      bool hit = false;
      if (d2 < max_d2) {
        angle = poses[j].rotation_wc.angularDistance(poses[i].rotation_wc);
        hit = angle < criteria.max_angle_rad;
      }
      if (hit && (!in_run || std::sqrt(d2) < best.distance_m)) {
        best.query_frame = static_cast<std::uint32_t>(j);
        best.match_frame = static_cast<std::uint32_t>(i);
        best.distance_m = std::sqrt(d2);
        best.angle_rad = angle;
      }
      if (in_run && !hit) Emit(best, out, capacity, &result);  // the run ended at i - 1
      in_run = hit;
    }
    if (in_run) Emit(best, out, capacity, &result);
    if (result.events + result.overflow > before) ++result.query_frames;
  }
  return result;
}

}  // namespace swba::drivers
