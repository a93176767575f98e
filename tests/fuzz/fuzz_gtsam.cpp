// Fuzz target: the GTSAM VO stereo problem reader that tools/solve/swba_solve.cpp uses
// (tools/synth/gtsam_io: ReadGtsam), then a short solve of what it accepted. Input: three
// sections separated by "@@@" lines: calibration, camera poses, stereo factors.
// Invariants: an accepted problem is well formed (a valid camera, finite rigid poses, the
// first one fixed, observations grouped by landmark with indices in range, one pose id per
// pose); a refusal names its file; the solver, given at most 5 iterations, returns a
// status, stays within its caps and keeps the poses finite.
#include <cmath>
#include <vector>

#include "estimator/ba/solver.hpp"
#include "fuzz_util.hpp"
#include "gtsam_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string calib = swba::fuzz::TempPath("VO_calibration.txt");
  static const std::string poses = swba::fuzz::TempPath("VO_camera_poses.txt");
  static const std::string factors = swba::fuzz::TempPath("VO_stereo_factors.txt");
  const std::vector<std::string> f = swba::fuzz::SplitSections(data, size, 3);
  swba::fuzz::WriteFile(calib, f[0]);
  swba::fuzz::WriteFile(poses, f[1]);
  swba::fuzz::WriteFile(factors, f[2]);

  swba::synth::Problem p;
  const swba::synth::GtsamReadReport rep = swba::synth::ReadGtsam(calib, poses, factors, &p);
  if (!rep.status.ok()) {
    swba::fuzz::Note("refused: %s: %s", rep.file, rep.status.message());
    FUZZ_CHECK(rep.file != nullptr && rep.file[0] != '\0', "a refusal must name its file");
    FUZZ_CHECK(p.poses.empty() && p.observations.empty(), "a refused problem was written");
    return 0;
  }
  FUZZ_CHECK(p.camera.Validate().ok(), "camera");
  FUZZ_CHECK(!p.poses.empty() && p.poses.size() == rep.pose_ids.size() && p.fixed.size() == p.poses.size() &&
                 p.fixed[0] == 1,
             "poses / ids / fixed flags");
  for (const swba::SE3& T : p.poses) {
    const swba::Mat3 R = T.rotation().Matrix();
    FUZZ_CHECK(T.Matrix().allFinite() && (R.transpose() * R - swba::Mat3::Identity()).norm() < 1e-6,
               "a pose is not a finite rigid transform");
  }
  FUZZ_CHECK(p.landmark_begin.size() == p.landmarks.size() + 1 && p.landmark_begin.front() == 0 &&
                 p.landmark_begin.back() == p.observations.size(),
             "landmark index");
  for (std::size_t l = 0; l < p.landmarks.size(); ++l) {
    FUZZ_CHECK(p.landmark_begin[l] < p.landmark_begin[l + 1], "landmark %zu has no observation", l);
    for (std::uint32_t k = p.landmark_begin[l]; k < p.landmark_begin[l + 1]; ++k) {
      const swba::BaObservation& o = p.observations[k];
      FUZZ_CHECK(o.landmark == l && o.pose < p.poses.size(), "observation %u out of range", k);
      FUZZ_CHECK(k == p.landmark_begin[l] || p.observations[k - 1].pose <= o.pose, "not sorted by pose");
      FUZZ_CHECK(o.z.allFinite(), "a non-finite measurement was kept");
    }
  }
  if (p.poses.size() > 16 || p.landmarks.size() > 256 || p.observations.empty()) return 0;

  // A short solve of what was accepted: it must end with a status, not an assert.
  swba::SolverCapacity cap;
  cap.max_poses = static_cast<std::uint32_t>(p.poses.size());
  cap.max_landmarks = static_cast<std::uint32_t>(p.landmarks.size());
  cap.max_observations = static_cast<std::uint32_t>(p.observations.size());
  cap.max_relative = 0;
  std::vector<unsigned char> memory(swba::BaSolver::BytesNeeded(cap));
  swba::Arena arena(memory.data(), memory.size());
  swba::BaSolver solver;
  if (!solver.Init(cap, &arena).ok()) return 0;
  swba::BaProblem view = p.View();
  swba::SolverOptions o;
  o.max_iterations = 5;
  const swba::SolverSummary sum = solver.Solve(&view, o);
  swba::fuzz::Note("solved %zu poses, %zu landmarks: cost %g -> %g (%s)", p.poses.size(), p.landmarks.size(),
                   sum.initial_cost, sum.final_cost, sum.status.ok() ? "ok" : sum.status.message());
  // Not "the cost never rises": an observation behind its camera at the start is skipped
  // (skipped_observations) and the relinearized cost after a step that brings it in front
  // includes it (found by this target; see docs/fuzzing.md). The solver keeps its states
  // finite, its counts bounded and stops within its iteration cap.
  if (sum.status.ok()) {
    FUZZ_CHECK(sum.iterations <= o.max_iterations && sum.accepted <= sum.iterations, "iterations %d/%d",
               sum.accepted, sum.iterations);
    FUZZ_CHECK(sum.skipped_observations <= p.observations.size(), "skipped %u", sum.skipped_observations);
    if (std::isfinite(sum.initial_cost) && sum.accepted > 0) {
      for (const swba::SE3& T : p.poses) FUZZ_CHECK(T.Matrix().allFinite(), "a solved pose is not finite");
    }
  }
  return 0;
}
