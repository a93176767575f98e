// The keyframe database of LoopDetector: storage, the fixed vocabulary, eviction and
// candidate retrieval (docs/loop_closure.md, "Database", "Retrieval", "Eviction").
#include <cmath>
#include <cstring>

#include "estimator/core/xorshift.hpp"
#include "estimator/loop/loop_detector.hpp"

namespace swba::loop {
namespace {

inline int TrailingZeros(std::uint64_t x) noexcept {
  return x == 0 ? 64 : __builtin_ctzll(x);
}

inline bool Finite(const SE3& T) noexcept {
  return T.translation().allFinite() && T.rotation().Matrix().allFinite();
}

}  // namespace

Status LoopDetector::Init(const LoopConfig& c, const StereoPinhole& camera) noexcept {
  initialised_ = false;
  SWBA_RETURN_IF_ERROR(camera.Validate());
  const int cap = static_cast<int>(kMaxLoopKeyframes);
  if (c.capacity < 16 || c.capacity > cap) {
    return Status(StatusCode::kInvalidArgument, "must be in [16, kMaxLoopKeyframes]", "loop.capacity");
  }
  if (c.protect_recent < 0 || c.protect_recent > c.capacity / 2) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, capacity / 2]", "loop.protect_recent");
  }
  if (c.exclude_recent < 0 || c.exclude_recent > c.capacity) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, capacity]", "loop.exclude_recent");
  }
  if (!(c.min_separation_s >= 0.0 && c.min_separation_s <= 1e6)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 1e6] s", "loop.min_separation_s");
  }
  if (c.max_candidates < 1 || c.max_candidates > static_cast<int>(kMaxLoopCandidates)) {
    return Status(StatusCode::kInvalidArgument, "must be in [1, kMaxLoopCandidates]", "loop.max_candidates");
  }
  if (!(c.min_score >= 0.0 && c.min_score <= 1.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 1]", "loop.min_score");
  }
  if (c.max_hamming < 1 || c.max_hamming > frontend::kBriefBits) {
    return Status(StatusCode::kInvalidArgument, "must be in [1, 256]", "loop.max_hamming");
  }
  if (!(c.match_ratio >= 0.1 && c.match_ratio <= 1.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0.1, 1]", "loop.match_ratio");
  }
  if (!(c.ransac_threshold_px >= 0.1 && c.ransac_threshold_px <= 20.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0.1, 20] px", "loop.ransac_threshold_px");
  }
  if (c.min_inliers < frontend::kRansacMinPoints || c.min_inliers > static_cast<int>(kMaxLoopPoints)) {
    return Status(StatusCode::kInvalidArgument, "must be in [6, kMaxLoopPoints]", "loop.min_inliers");
  }
  if (!(c.min_inlier_ratio >= 0.0 && c.min_inlier_ratio <= 1.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 1]", "loop.min_inlier_ratio");
  }
  if (c.min_cells < 1 || c.min_cells > 16) {
    return Status(StatusCode::kInvalidArgument, "must be in [1, 16]", "loop.min_cells");
  }
  if (!(c.max_rms_px >= 0.05 && c.max_rms_px <= 20.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0.05, 20] px", "loop.max_rms_px");
  }
  if (!(c.min_reverse_fraction >= 0.0 && c.min_reverse_fraction <= 1.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 1]", "loop.min_reverse_fraction");
  }
  if (!(c.max_drift_fraction >= 0.0 && c.max_drift_fraction <= 10.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 10]", "loop.max_drift_fraction");
  }
  if (!(c.drift_floor_m >= 0.0 && c.drift_floor_m <= 1e3)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, 1e3] m", "loop.drift_floor_m");
  }
  if (!(c.information_sigma_px >= 0.01 && c.information_sigma_px <= 20.0)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0.01, 20] px", "loop.information_sigma_px");
  }
  config_ = c;
  camera_ = camera;
  slots_.assign(static_cast<std::size_t>(c.capacity), Slot{});
  stored_ = 0;
  next_sequence_ = 1;
  have_id_ = false;
  last_id_ = 0;
  last_position_ = Vec3::Zero();
  path_m_ = 0.0;
  counters_ = LoopCounters{};
  BuildPattern();
  initialised_ = true;
  return Status::Ok();
}

std::size_t LoopDetector::MemoryBytes() const noexcept { return slots_.capacity() * sizeof(Slot); }

// The vocabulary: table k reads kLoopHashBits distinct bits of the 256, drawn once from a
// fixed seed (the same on every platform and run), disjoint between tables while bits last
// (4 x 11 = 44 of 256), so the tables fail independently under bit noise.
void LoopDetector::BuildPattern() noexcept {
  bool used[frontend::kBriefBits] = {};
  std::uint32_t state = 0x2545f491u;
  for (int k = 0; k < kLoopHashTables; ++k) {
    for (int b = 0; b < kLoopHashBits; ++b) {
      int bit = 0;
      do {
        bit = static_cast<int>(XorShift(&state) % static_cast<std::uint32_t>(frontend::kBriefBits));
      } while (used[bit]);
      used[bit] = true;
      pattern_[k][b] = static_cast<std::uint8_t>(bit);
    }
  }
}

// The word set of a keyframe (kLoopWords bits); returns its size.
int LoopDetector::WordsOf(const LoopKeyframe& kf, std::uint64_t* words) const noexcept {
  std::memset(words, 0, kLoopWordBlocks * sizeof(std::uint64_t));
  for (int i = 0; i < kf.num_points; ++i) {
    const frontend::Descriptor& d = kf.descriptors[i];
    for (int k = 0; k < kLoopHashTables; ++k) {
      std::uint32_t w = 0;
      for (int b = 0; b < kLoopHashBits; ++b) {
        const int bit = pattern_[k][b];
        w |= static_cast<std::uint32_t>((d.bits[bit >> 6] >> (bit & 63)) & 1u) << b;
      }
      const std::size_t word = (static_cast<std::size_t>(k) << kLoopHashBits) | w;
      words[word >> 6] |= std::uint64_t{1} << (word & 63);
    }
  }
  int n = 0;
  for (std::size_t b = 0; b < kLoopWordBlocks; ++b) n += __builtin_popcountll(words[b]);
  return n;
}

Status LoopDetector::CheckKeyframe(const LoopKeyframe& kf) const noexcept {
  if (!initialised_) return Status(StatusCode::kFailedPrecondition, "loop detector not initialised");
  if (!Finite(kf.T_wc)) return Status(StatusCode::kInvalidArgument, "pose is not finite", "keyframe.T_wc");
  if (kf.num_points < 0 || kf.num_points > static_cast<int>(kMaxLoopPoints)) {
    return Status(StatusCode::kInvalidArgument, "must be in [0, kMaxLoopPoints]", "keyframe.num_points");
  }
  for (int i = 0; i < kf.num_points; ++i) {
    const Point3f& p = kf.points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && p.z > static_cast<float>(StereoPinhole::kMinDepth) &&
          std::isfinite(p.z))) {
      return Status(StatusCode::kInvalidArgument, "not finite or not in front of the camera", "keyframe.points", i);
    }
  }
  return Status::Ok();
}

// Eviction (database full): thinning by insertion number. Of the keyframes older than the
// newest protect_recent, the one whose insertion number n has the fewest trailing zero
// bits goes, the oldest first among equals: the odd ones first, then those of n = 2 mod 4,
// and so on. The history keeps its whole extent at a density that halves with age.
int LoopDetector::EvictionVictim() const noexcept {
  const std::uint64_t newest_kept = next_sequence_ - static_cast<std::uint64_t>(config_.protect_recent);
  int victim = -1;
  int victim_level = 65;
  std::uint64_t victim_seq = 0;
  for (int s = 0; s < config_.capacity; ++s) {
    const std::uint64_t seq = slots_[static_cast<std::size_t>(s)].sequence;
    if (seq == 0 || seq >= newest_kept) continue;
    const int level = TrailingZeros(seq);
    if (level < victim_level || (level == victim_level && seq < victim_seq)) {
      victim = s;
      victim_level = level;
      victim_seq = seq;
    }
  }
  return victim;
}

Status LoopDetector::Insert(const LoopKeyframe& kf) noexcept {
  const Status st = CheckKeyframe(kf);
  if (st.ok() && have_id_ && kf.id <= last_id_) {
    ++counters_.rejected_input;
    return Status(StatusCode::kInvalidArgument, "must be above the last inserted id", "keyframe.id");
  }
  if (!st.ok()) {
    ++counters_.rejected_input;
    return st;
  }
  int slot = -1;
  if (stored_ < config_.capacity) {
    slot = stored_++;
  } else {
    slot = EvictionVictim();
    SWBA_ASSERT(slot >= 0);  // protect_recent <= capacity / 2 leaves a victim
    ++counters_.evicted;
  }
  path_m_ = PathAt(kf);
  last_position_ = kf.T_wc.translation();
  Slot& s = slots_[static_cast<std::size_t>(slot)];
  s.kf = kf;
  s.path_m = path_m_;
  s.word_count = WordsOf(kf, s.words);
  s.sequence = next_sequence_++;
  last_id_ = kf.id;
  have_id_ = true;
  ++counters_.inserted;
  return Status::Ok();
}

double LoopDetector::PathAt(const LoopKeyframe& kf) const noexcept {
  return have_id_ ? path_m_ + (kf.T_wc.translation() - last_position_).norm() : 0.0;
}

const LoopKeyframe* LoopDetector::Find(std::uint64_t id) const noexcept {
  for (int s = 0; s < stored_; ++s) {
    if (slots_[static_cast<std::size_t>(s)].kf.id == id) return &slots_[static_cast<std::size_t>(s)].kf;
  }
  return nullptr;
}

// Retrieval: a linear scan of every stored word set, cosine similarity of the sets
// |A and B| / sqrt(|A| |B|). Skipped: the newest exclude_recent keyframes (the window's own,
// already constrained by the bundle adjustment) and any within min_separation_s of the
// query. Keeps the best max_candidates at or above min_score, best first. Cost: capacity x
// kLoopWordBlocks AND + popcount, bounded by the capacity, not by what is stored.
int LoopDetector::Retrieve(const LoopKeyframe& query, const std::uint64_t* words, int word_count,
                           Candidate* out) const noexcept {
  int n = 0;
  if (word_count == 0) return 0;
  const std::uint64_t excluded = static_cast<std::uint64_t>(config_.exclude_recent);
  // Insertion numbers >= first_excluded are among the newest exclude_recent (all, early on).
  const std::uint64_t first_excluded = next_sequence_ > excluded ? next_sequence_ - excluded : 1;
  const double sep_ns = config_.min_separation_s * 1e9;
  for (int s = 0; s < stored_; ++s) {
    const Slot& slot = slots_[static_cast<std::size_t>(s)];
    if (slot.sequence >= first_excluded || slot.word_count == 0) continue;
    // In double: two arbitrary int64 stamps may differ by more than an int64 holds.
    const double dt =
        std::fabs(static_cast<double>(query.timestamp_ns) - static_cast<double>(slot.kf.timestamp_ns));
    if (dt < sep_ns) continue;
    int common = 0;
    for (std::size_t b = 0; b < kLoopWordBlocks; ++b) common += __builtin_popcountll(words[b] & slot.words[b]);
    const double score = common / std::sqrt(static_cast<double>(word_count) * slot.word_count);
    if (score < config_.min_score) continue;
    // Insertion into the sorted list of the best (ties: the earlier slot stays first).
    int pos = n;
    while (pos > 0 && out[pos - 1].score < score) --pos;
    if (pos >= config_.max_candidates) continue;
    if (n < config_.max_candidates) ++n;
    for (int k = n - 1; k > pos; --k) out[k] = out[k - 1];
    out[pos] = Candidate{s, score};
  }
  return n;
}

}  // namespace swba::loop
