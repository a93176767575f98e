// Levenberg-Marquardt on the Schur complement, in fixed memory.
//
// Each iteration: linearize every factor; eliminate each landmark's 3x3 block into the
// dense reduced camera system S (6n x 6n over the n free poses); factor S by Cholesky;
// back-substitute the landmarks; evaluate the true robust cost of the candidate and
// accept or reject it by the gain ratio (Nielsen's damping update). The derivation is in
// docs/estimator.md; the memory is carved once from an Arena by Init.
#pragma once

#include <cstdint>

#include "common/status.hpp"
#include "estimator/ba/problem.hpp"
#include "estimator/core/arena.hpp"

namespace swba {

enum class Termination : std::uint8_t {
  kNotRun,
  kConverged,         // gradient, step or cost tolerance met
  kIterationCap,      // max_iterations reached
  kDeadline,          // the wall-clock deadline passed (checked between phases)
  kNumericalFailure,  // the damped system could not be factored at the maximum damping
  kNoProgress,        // damping ran away: no step decreases the cost
  kRefused,           // the problem was not attempted (see the status): state untouched
};
const char* TerminationName(Termination t) noexcept;

// Monotonic clock for deadlines, injected (the estimator has no OS clock of its own).
using NowFn = std::int64_t (*)(void* ctx);

struct SolverOptions {
  int max_iterations = 10;
  double gradient_tolerance = 1e-10;   // max |g| (Ceres' default)
  double step_tolerance = 1e-8;        // |dx| <= tol (|x| + tol)
  double cost_tolerance = 1e-6;        // |dcost| / cost
  double initial_radius = 1e4;         // trust radius; damping mu = 1 / radius (as Ceres)
  double max_radius = 1e16;
  double min_radius = 1e-32;
  double min_diagonal = 1e-6;          // lower clamp of the LM diagonal D = diag(J^T J) (> 0)
  double max_diagonal = 1e32;          // upper clamp of D (>= min_diagonal)
  double min_relative_decrease = 1e-3; // accept a step when gain ratio > this
  // Deadline: absolute time in the clock's units [ns]; ignored when now == nullptr.
  NowFn now = nullptr;
  void* now_ctx = nullptr;
  std::int64_t deadline_ns = 0;
};

struct SolverSummary {
  Status status;  // non-ok: the problem was refused (gauge not fixed, over capacity)
  Termination termination = Termination::kNotRun;
  int iterations = 0;             // linear solves (accepted + rejected), as Ceres counts
  int accepted = 0;
  double initial_cost = 0.0;      // 0.5 sum rho(|r|^2) + prior, at the start
  double final_cost = 0.0;        // of the returned (best accepted) state
  std::uint32_t skipped_observations = 0;  // inactive, or behind the camera at linearization
  std::uint32_t cholesky_failures = 0;
};

struct SolverCapacity {
  std::uint32_t max_poses = 0;
  std::uint32_t max_landmarks = 0;
  std::uint32_t max_observations = 0;
  std::uint32_t max_relative = 0;  // relative-pose factors (motion model, odometry)
};

class BaSolver {
 public:
  // Carves all scratch memory for problems up to `cap` from `arena`.
  Status Init(const SolverCapacity& cap, Arena* arena) noexcept;
  // Bytes Init needs for `cap` (the memory budget).
  static std::size_t BytesNeeded(const SolverCapacity& cap) noexcept;

  // Solves in place. Poses and landmarks are only ever overwritten by an accepted step, so
  // on every termination they hold the best state found (finite by construction).
  SolverSummary Solve(BaProblem* problem, const SolverOptions& options) noexcept;

  // Total cost of the problem's current state; false if a point is behind a camera or a
  // value is not finite. Used by the window and tests.
  bool Cost(const BaProblem& problem, double* cost) noexcept;

  // For tests and diagnostics: linearizes at the current state and computes the damped
  // step for damping mu, without applying it. False if refused or not factorable.
  bool ComputeStep(BaProblem* problem, double mu) noexcept;
  const Vec6& pose_step(std::uint32_t i) const noexcept { return dp_[i]; }

  // The marginal covariance of free pose `pose` at the problem's current state: the
  // (pose, pose) block of the inverse of the reduced camera system (the landmarks and the
  // other free poses marginalized out, the prior and the relative factors in it), in the
  // tangent of the left update T <- Exp(d) T (covariance.cpp). False if the pose is fixed,
  // the problem refused or the system not positive definite. Costs one linearization and
  // one factorization; no allocation.
  bool PoseCovariance(BaProblem* problem, std::uint32_t pose, Mat6* cov) noexcept;
  // The joint marginal covariance of poses a and b (a != b): the (a, b) blocks of the
  // inverse of the reduced camera system, rows/columns [a; b], in the same tangent; a fixed
  // pose's rows and columns are zero. False if both are fixed, the problem is refused or the
  // system is not positive definite. One linearization and one factorization; no allocation.
  bool PosePairCovariance(BaProblem* problem, std::uint32_t pose_a, std::uint32_t pose_b,
                          Mat12* cov) noexcept;
  const Vec3& landmark_step(std::uint32_t j) const noexcept { return dl_[j]; }

  const SolverCapacity& capacity() const noexcept { return cap_; }

 private:
  // Cost of (poses, landmarks). Observations with use[a] == 0 are skipped; without a mask
  // (use == null) a point behind its camera is skipped, with one it makes the state invalid.
  bool CostOf(const BaProblem& p, const SE3* poses, const Vec3* landmarks,
              const std::uint8_t* use, double* cost) noexcept;
  // CostOf with use = obs_used_, vectorized over the slots of OrderByPose (Solve only).
  bool CandidateCost(const BaProblem& p, const SE3* poses, const Vec3* landmarks,
                     double* cost) noexcept;
  double PoseFactorCost(const BaProblem& p, const SE3* poses) const noexcept;
  double PointPriorCost(const BaProblem& p, const SE3* poses, const Vec3* landmarks) const noexcept;
  // Linearize, in the order it runs: the normal equations cleared, each pose's
  // reprojections on lanes, the lower triangle of the V blocks, the point priors
  // (LinearizePointPriors), relative-pose factors and the pose prior.
  // Each adds its cost to `cost` and returns the sum.
  bool Linearize(const BaProblem& p, double* cost) noexcept;
  void ClearNormalEquations(const BaProblem& p) noexcept;
  double LinearizePoseObservations(const BaProblem& p, std::uint32_t pose, double cost) noexcept;
  void MirrorLandmarkBlocks(const BaProblem& p) noexcept;
  double LinearizeRelativePoses(const BaProblem& p, double cost) noexcept;
  double LinearizePosePrior(const BaProblem& p, double cost) noexcept;
  // Adds the problem's camera-frame point priors to the normal equations (after the
  // reprojection terms of Linearize); returns their cost.
  double LinearizePointPriors(const BaProblem& p) noexcept;
  // BuildReducedSystem, in the order it runs: S and rhs from the damped pose blocks, the
  // landmarks eliminated (each: its blocks gathered, its damped 3x3 block inverted, its Y
  // stacked, its Schur terms added alone or in a group), the relative-pose and the prior's
  // off-diagonal blocks.
  void BuildReducedSystem(const BaProblem& p, double mu) noexcept;
  void InitReducedSystem(const BaProblem& p, double mu) noexcept;
  void EliminateLandmarks(const BaProblem& p, double mu) noexcept;
  // The pose blocks that see one landmark: [lo, hi] (hi < 0: none free), how many, and
  // whether one of them sees it twice (its W summed in wsum_).
  struct LandmarkSpan {
    int lo = 0, hi = -1, blocks = 0;
    bool twice = false;
  };
  // The per-landmark steps of EliminateLandmarks. Inline (defined in reduced_system.cpp,
  // called only there) so that they compile into its loop, without a call per landmark.
  // GatherLandmarkBlocks fills present_/wblock_ for landmark j; false if none of its
  // observations is used.
  inline bool GatherLandmarkBlocks(const BaProblem& p, std::uint32_t j, LandmarkSpan* span) noexcept;
  inline bool InvertDampedLandmark(std::uint32_t j, double mu) noexcept;
  inline void StackLandmarkY(std::uint32_t j, int lo, int span, double* ys) noexcept;
  inline void AddLandmarkSchur(int lo, int span) noexcept;
  void AddRelativePoseBlocks(const BaProblem& p) noexcept;
  void AddPosePriorBlocks(const BaProblem& p) noexcept;
  // Sorts the landmarks by the span of pose blocks that see them (lm_order_).
  void OrderLandmarks(const BaProblem& p) noexcept;
  // Adds the Schur terms of the g landmarks waiting in group_y_ / group_w_ to S.
  void FlushGroup(int g, int lo, int hi) noexcept;
  bool SolveReducedSystem(const BaProblem& p) noexcept;
  double ModelDecrease(const BaProblem& p, double mu) const noexcept;
  bool StepSmall(const BaProblem& p, double tol) const noexcept;
  double GradientMaxNorm(const BaProblem& p) const noexcept;
  Status AssignBlocks(const BaProblem& p) noexcept;
  Status OrderByPose(const BaProblem& p) noexcept;
  bool DeadlinePassed(const SolverOptions& o) const noexcept {
    return o.now != nullptr && o.now(o.now_ctx) >= o.deadline_ns;
  }

  SolverCapacity cap_;
  bool initialized_ = false;
  double min_diagonal_ = 1e-6;  // SolverOptions::min_diagonal / max_diagonal of this Solve
  double max_diagonal_ = 1e32;

  // Observations are linearized pose by pose, kLanes at a time (one per SIMD lane). Slots
  // order them by pose, each pose's run padded to a multiple of kLanes with kNoObservation.
  static constexpr std::uint32_t kLanes = 4;
  static constexpr std::uint32_t kNoObservation = 0xFFFFFFFFu;
  std::uint32_t* slot_begin_ = nullptr;     // per pose, + 1: its first slot
  std::uint32_t* slot_obs_ = nullptr;       // per slot: observation index or kNoObservation
  std::uint32_t* slot_landmark_ = nullptr;  // per slot: landmark (from landmark_begin)
  std::uint32_t* slot_fill_ = nullptr;      // per pose: next slot to fill (OrderByPose)
  // Per observation: W = F^T E (6x3), where F, E are the weighted 3x6 / 3x3 Jacobians.
  Eigen::Matrix<double, 6, 3>* W_ = nullptr;
  std::uint8_t* obs_used_ = nullptr;  // linearized this iteration
  // Per landmark: V = sum E^T E, g_l = sum E^T r, the damped inverse, the step, candidate.
  Mat3* V_ = nullptr;
  Vec3* g_l_ = nullptr;
  Mat3* V_inv_ = nullptr;
  Vec3* dl_ = nullptr;
  std::uint8_t* lm_ok_ = nullptr;  // damped block invertible this iteration
  Vec3* cand_landmarks_ = nullptr;
  // Per pose: U = sum F^T F (+ factors), g_p, column block (-1: fixed), step, candidate.
  Mat6* U_ = nullptr;
  Vec6* g_p_ = nullptr;
  std::int32_t* block_ = nullptr;
  Vec6* dp_ = nullptr;
  Eigen::Array<double, 18, 1>* dp3_ = nullptr;  // the step repeated per column of W (back-substitution)
  SE3* cand_poses_ = nullptr;
  Mat3* R_ = nullptr;  // rotation matrices of the poses being evaluated
  // Per relative factor: the off-diagonal block J_a^T J_b.
  Mat6* rel_cross_ = nullptr;
  // Reduced camera system S dx = rhs, dense, up to (6 max_poses)^2.
  double* S_ = nullptr;
  double* rhs_ = nullptr;
  // Per landmark, reused: -W V^-1 per pose block, stacked over the landmark's span of blocks
  // (6 max_poses x 3, column-major); the W of each block (pointer into W_, or the sum in
  // wsum_ when a pose sees the point twice); which blocks of the span see it, and the runs
  // of consecutive such blocks.
  double* ys_ = nullptr;
  const double** wblock_ = nullptr;
  Eigen::Matrix<double, 6, 3>* wsum_ = nullptr;
  std::uint8_t* present_ = nullptr;
  std::int32_t* run_begin_ = nullptr;
  std::int32_t* run_end_ = nullptr;
  // Landmarks ordered by span (OrderLandmarks, once per Solve) and the pending group of
  // BuildReducedSystem: the members' stacked Y (6 max_poses x 3 kGroup, column-major) and,
  // per block of the span, each member's W.
  static constexpr std::size_t kGroup = 4;
  std::uint32_t* lm_order_ = nullptr;
  std::uint32_t* lm_tmp_ = nullptr;
  std::uint32_t* lm_count_ = nullptr;
  double* group_y_ = nullptr;
  const double** group_w_ = nullptr;
  std::int32_t n_blocks_ = 0;
};

}  // namespace swba
