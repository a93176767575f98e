// LoopDetector's query: retrieval, then the geometric verification of each candidate
// (docs/loop_closure.md, "Verification").
#include "estimator/loop/loop_detector.hpp"

#include <cmath>

namespace swba::loop {
namespace {

inline Vec3 ToVec(const Point3f& p) noexcept {
  return Vec3(static_cast<double>(p.x), static_cast<double>(p.y), static_cast<double>(p.z));
}

// Squared reprojection residual and the max-coefficient test of one point pair under (R, t).
inline bool Reprojects(const StereoPinhole& cam, const Mat3& R, const Vec3& t, const Vec3& p_src,
                       const Vec3& uvu_dst, double threshold_px, double* sq) noexcept {
  Vec3 uvu;
  if (!cam.Project(R * p_src + t, &uvu).ok()) return false;
  const Vec3 e = uvu - uvu_dst;
  *sq = e.squaredNorm();
  return e.cwiseAbs().maxCoeff() < threshold_px;
}

// The Gauss-Newton Hessian of the inliers' reprojection residuals r = Project(p_q) - z_q,
// p_q = T_qm p_m, over the right perturbation T_mq <- T_mq Exp(d): then T_qm <- Exp(-d) T_qm
// and p_q <- p_q - rho + Hat(p_q) phi to first order, so dr/dd = J_proj [-I, Hat(p_q)].
// Each residual's noise is 2 sigma^2: the query's observation and the match's triangulated
// point (a revisit sees it at about the same depth, so its projected error is alike).
Mat6 FitInformation(const StereoPinhole& cam, const Mat3& R, const Vec3& t,
                    const StaticVector<frontend::PointPair, kMaxLoopPoints>& pairs, const bool* inlier,
                    double sigma_px) noexcept {
  Mat6 H = Mat6::Zero();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!inlier[i]) continue;
    const Vec3 p_q = R * pairs[i].p_prev + t;
    Vec3 uvu;
    Mat3 J_proj;
    if (!cam.Project(p_q, &uvu, &J_proj).ok()) continue;
    Mat36 J;
    J.leftCols<3>() = -J_proj;
    J.rightCols<3>() = J_proj * Hat(p_q);
    H.noalias() += J.transpose() * J;
  }
  return H / (2.0 * sigma_px * sigma_px);
}

}  // namespace

Status LoopDetector::Detect(const LoopKeyframe& query, LoopConstraint* out, bool* found) noexcept {
  if (out == nullptr || found == nullptr) {
    return Status(StatusCode::kInvalidArgument, "null output", "loop.detect");
  }
  *found = false;
  const Status st = CheckKeyframe(query);
  if (!st.ok()) {
    ++counters_.rejected_input;
    return st;
  }
  ++counters_.queries;
  const int word_count = WordsOf(query, query_words_);
  Candidate cand[kMaxLoopCandidates];
  const int n = Retrieve(query, query_words_, word_count, cand);
  const double query_path_m = PathAt(query);
  for (int k = 0; k < n; ++k) {
    ++counters_.candidates;
    const Verdict v = Verify(query, slots_[static_cast<std::size_t>(cand[k].slot)], query_path_m, cand[k].score);
    if (v.accepted && (!*found || v.loop.inliers > out->inliers)) {
      *out = v.loop;
      *found = true;
    }
  }
  if (*found) ++counters_.accepted;
  return Status::Ok();
}

// The pairs are (match point, query observation): RansacRigid fits p_query = R p_match + t,
// scored by the reprojection into the query's stereo pair. Accepted only when every test
// passes; each rejection counts under its reason (the first that fails).
LoopDetector::Verdict LoopDetector::Verify(const LoopKeyframe& query, const Slot& match_slot,
                                           double query_path_m, double score) noexcept {
  Verdict v;
  const LoopKeyframe& match = match_slot.kf;
  frontend::DescriptorMatchParams mp;
  mp.max_distance = config_.max_hamming;
  mp.ratio = static_cast<float>(config_.match_ratio);
  (void)frontend::MatchDescriptors(query.descriptors, query.num_points, match.descriptors, match.num_points,
                                   mp, match_);
  pairs_.clear();
  for (int i = 0; i < query.num_points; ++i) {
    if (match_[i] < 0) continue;
    const Vec3 p_q = ToVec(query.points[i]);
    frontend::PointPair pp;
    pp.p_prev = ToVec(match.points[match_[i]]);
    if (!camera_.Project(p_q, &pp.uvu_cur).ok()) continue;
    dst_[pairs_.size()] = p_q;
    src_match_[pairs_.size()] = pp.p_prev;
    (void)pairs_.push_back(pp);
  }
  if (static_cast<int>(pairs_.size()) < config_.min_inliers) {
    ++counters_.few_matches;
    return v;
  }
  const std::uint32_t seed = static_cast<std::uint32_t>(query.id * 2654435761u) ^
                             static_cast<std::uint32_t>(match.id * 40503u) ^ 0x5bd1e995u;
  const frontend::RansacResult r =
      frontend::RansacRigid(camera_, pairs_, dst_, config_.ransac_threshold_px, seed, inlier_);
  if (!r.ok || r.inliers < config_.min_inliers) {
    ++counters_.few_inliers;
    return v;
  }
  const int np = static_cast<int>(pairs_.size());
  const double ratio = static_cast<double>(r.inliers) / np;
  if (ratio < config_.min_inlier_ratio) {
    ++counters_.low_ratio;
    return v;
  }
  // Spread: the inliers' cells of a 4x4 grid over the query image. A cluster (one textured
  // poster, a repeated pattern) fits a rigid motion as well as a whole view does.
  unsigned cells = 0;
  double sq_sum = 0.0;
  int reverse = 0;
  const SE3 T_qm(SO3::FromMatrix(r.R), r.t);
  const SE3 T_mq = T_qm.Inverse();
  const Mat3 R_mq = T_mq.rotation().Matrix();
  const Vec3 t_mq = T_mq.translation();
  for (int i = 0; i < np; ++i) {
    if (!inlier_[i]) continue;
    const frontend::PointPair& pp = pairs_[static_cast<std::size_t>(i)];
    const int cu = static_cast<int>(4.0 * pp.uvu_cur.x() / camera_.width);
    const int cv = static_cast<int>(4.0 * pp.uvu_cur.y() / camera_.height);
    if (cu >= 0 && cu < 4 && cv >= 0 && cv < 4) cells |= 1u << (cv * 4 + cu);
    double sq = 0.0;
    (void)Reprojects(camera_, r.R, r.t, pp.p_prev, pp.uvu_cur, 1e9, &sq);
    sq_sum += sq;
    // Reverse: the query's point mapped into the match, against the match's observation.
    Vec3 uvu_m;
    double sq_rev = 0.0;
    if (camera_.Project(src_match_[i], &uvu_m).ok() &&
        Reprojects(camera_, R_mq, t_mq, dst_[i], uvu_m, config_.ransac_threshold_px, &sq_rev)) {
      ++reverse;
    }
  }
  const int occupied = __builtin_popcount(cells);
  if (occupied < config_.min_cells) {
    ++counters_.clustered;
    return v;
  }
  // RMS over the three coordinates of each inlier, after RansacRigid's refit.
  const double rms = std::sqrt(sq_sum / (3.0 * r.inliers));
  if (!(rms <= config_.max_rms_px)) {
    ++counters_.high_rms;
    return v;
  }
  if (reverse < config_.min_reverse_fraction * r.inliers) {
    ++counters_.reverse_failed;
    return v;
  }
  // Odometry gate: where the loop puts the query against where the odometry has it.
  const double path_m = std::fabs(query_path_m - match_slot.path_m);
  const double drift_m = ((match.T_wc * T_mq).translation() - query.T_wc.translation()).norm();
  if (config_.max_drift_fraction > 0.0 && drift_m > config_.drift_floor_m + config_.max_drift_fraction * path_m) {
    ++counters_.drift_rejected;
    return v;
  }
  v.accepted = true;
  LoopConstraint& c = v.loop;
  c.drift_m = drift_m;
  c.path_m = path_m;
  c.query_id = query.id;
  c.match_id = match.id;
  c.query_timestamp_ns = query.timestamp_ns;
  c.match_timestamp_ns = match.timestamp_ns;
  c.T_match_query = T_mq;
  c.matches = np;
  c.inliers = r.inliers;
  c.inlier_ratio = ratio;
  c.rms_px = rms;
  c.cells = occupied;
  c.score = score;
  c.information = FitInformation(camera_, r.R, r.t, pairs_, inlier_, std::fmax(rms, config_.information_sigma_px));
  return v;
}

}  // namespace swba::loop
