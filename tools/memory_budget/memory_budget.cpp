#include "memory_budget.hpp"

#include <cstdio>
#include <vector>

#include "drivers/record/png_encoder.hpp"
#include "drivers/support/frame_pool.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/core/observation.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/window/sliding_window.hpp"
#include "test_frontend_synthetic.hpp"

namespace swba::memory_budget {

namespace {
constexpr int kWidth = 752, kHeight = 480;
constexpr int kBuffersPerSide = 6;  // drivers/sim SimRig default (hal::CameraConfig)
constexpr int kRecordSlots = 16;    // record.queue_slots default (firmware_like/app/config.hpp)

std::string Thousands(std::size_t v) {
  std::string s = std::to_string(v);
  for (int i = static_cast<int>(s.size()) - 3; i > 0; i -= 3) s.insert(static_cast<std::size_t>(i), ",");
  return s;
}

// The front-end's Init-time bytes for a 752x480 raw (EuRoC) pair, from a real Init:
// pyramids, right image, masks, remap tables, grid and the object (MemoryBytes()).
std::size_t FrontendBytes() {
  static frontend::StereoFrontend fe;
  if (!fe.Init(test::RawCalibration()).ok()) return 0;
  return fe.MemoryBytes();
}
}  // namespace

std::string MarkdownTable() {
  SolverCapacity cap;
  cap.max_poses = kMaxKeyframes;
  cap.max_landmarks = kMaxLandmarks;
  cap.max_observations = static_cast<std::uint32_t>(SlidingWindowEstimator::kMaxObservations);
  cap.max_relative = 2 * kMaxKeyframes;
  const std::size_t frame = static_cast<std::size_t>(kWidth) * kHeight;
  struct Row {
    const char* object;
    const char* sized_by;
    std::size_t bytes;
    bool in_total;
  };
  const std::size_t arena = SlidingWindowEstimator::ArenaBytes();
  const std::size_t solver = BaSolver::BytesNeeded(cap);
  const Row rows[] = {
      {"`SlidingWindowEstimator` object (landmark pool, keyframes, track map)",
       "kMaxKeyframes, kMaxLandmarks", sizeof(SlidingWindowEstimator), true},
      {"estimator arena `SlidingWindowEstimator::ArenaBytes()`",
       "kMaxKeyframes, kMaxLandmarks, kMaxFeatures", arena, true},
      {"&nbsp;&nbsp;of which `BaSolver` scratch `BytesNeeded` (10 poses, 1024 landmarks, 10240 obs)",
       "solver capacity", solver, false},
      {"`StereoFrontend` object + Init buffers (752x480 raw pair: pyramids, masks, remap)",
       "image size, pyramid levels, grid", FrontendBytes(), true},
      {"&nbsp;&nbsp;of which the `StereoFrontend` object", "kMaxFeatures", sizeof(frontend::StereoFrontend), false},
      {"`FrameObservations` (one frame's features)", "kMaxFeatures", sizeof(FrameObservations), true},
      {"driver `FramePool`, 752x480, 6 buffers per side", "image size, buffers", 2 * kBuffersPerSide * frame, true},
      {"&nbsp;&nbsp;per additional buffer pair", "image size", 2 * frame, false},
      {"recorder queue, 16 pairs (only with `record.directory`; not in the total)", "image size, record.queue_slots",
       static_cast<std::size_t>(kRecordSlots) * 2 * frame, false},
      {"recorder PNG encoder: arena + worst-case output (only with `record.directory`)", "image size",
       drivers::PngEncoder::kDefaultArenaBytes + drivers::PngEncoder::WorstCaseBytes(kWidth, kHeight), false},
  };
  std::string out;
  out += "| object | sized by | bytes |\n";
  out += "|---|---|---:|\n";
  std::size_t total = 0;
  for (const Row& r : rows) {
    out += std::string("| ") + r.object + " | " + r.sized_by + " | " + Thousands(r.bytes) + " |\n";
    if (r.in_total) total += r.bytes;
  }
  char mb[64];
  std::snprintf(mb, sizeof(mb), "%.2f MB", static_cast<double>(total) / 1e6);
  out += std::string("| **total** (rows without \"of which\") | | **") + Thousands(total) + "** (" + mb + ") |\n";
  return out;
}

std::string ExtractTable(const std::string& doc) {
  const std::size_t b = doc.find(kBeginMarker), e = doc.find(kEndMarker);
  if (b == std::string::npos || e == std::string::npos || e < b) return "";
  const std::size_t start = doc.find('\n', b);
  if (start == std::string::npos || start + 1 > e) return "";
  return doc.substr(start + 1, e - start - 1);
}

bool ReplaceTable(std::string* doc, const std::string& table) {
  const std::size_t b = doc->find(kBeginMarker), e = doc->find(kEndMarker);
  if (b == std::string::npos || e == std::string::npos || e < b) return false;
  const std::size_t start = doc->find('\n', b);
  if (start == std::string::npos || start + 1 > e) return false;
  doc->replace(start + 1, e - start - 1, table);
  return true;
}

}  // namespace swba::memory_budget
