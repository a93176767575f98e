#include "estimator/frontend/brief.hpp"

#include <algorithm>
#include <array>
#include <bitset>
#include <cmath>

#include "common/assert.hpp"
#include "estimator/core/xorshift.hpp"

namespace swba::frontend {
namespace {

// The comparison pattern: kBriefBits pairs (x1, y1, x2, y2) of offsets in
// [-kBriefRadius, kBriefRadius], drawn at compile time from a xorshift32 sequence. A
// coordinate is the sum of four uniforms (Irwin-Hall: close to a Gaussian) scaled to
// sigma = kBriefRadius / 2 and clipped to the radius. Fixed: the descriptors of two runs,
// two builds or two boards compare.
struct Pattern {
  std::array<std::int8_t, 4 * kBriefBits> offsets{};
};

constexpr Pattern MakePattern() {
  Pattern p;
  std::uint32_t state = 0x9e3779b9u;
  // Sum of four uniforms in [0, 65535]: mean 131070, standard deviation 65536 / sqrt(3).
  constexpr std::int64_t kMean = 131070, kStd = 37837, kSigma = kBriefRadius / 2;
  for (std::size_t i = 0; i < p.offsets.size(); ++i) {
    std::int64_t s = 0;
    for (int k = 0; k < 4; ++k) s += static_cast<std::int64_t>(XorShift(&state) & 0xffffu);
    const std::int64_t num = (s - kMean) * kSigma;
    std::int64_t c = (num >= 0 ? num + kStd / 2 : num - kStd / 2) / kStd;  // rounded
    if (c > kBriefRadius) c = kBriefRadius;
    if (c < -kBriefRadius) c = -kBriefRadius;
    p.offsets[i] = static_cast<std::int8_t>(c);
  }
  return p;
}

constexpr Pattern kPattern = MakePattern();

inline int BoxSum(const ImageView& img, int x, int y) noexcept {
  const std::uint8_t* r0 = img.Row(y) + x;
  const std::uint8_t* r1 = img.Row(y + 1) + x;
  return static_cast<int>(r0[0]) + r0[1] + r1[0] + r1[1];
}

}  // namespace

bool ComputeBrief(const ImageView& level1, float u, float v, Descriptor* d) noexcept {
  // Level-1 coordinate of a level-0 one: x_1 = (x_0 + 0.5) / 2 - 0.5.
  const float x1 = (u + 0.5f) * 0.5f - 0.5f, y1 = (v + 0.5f) * 0.5f - 0.5f;
  if (!(std::isfinite(x1) && std::isfinite(y1))) return false;
  const int cx = static_cast<int>(std::lround(x1)), cy = static_cast<int>(std::lround(y1));
  if (cx - kBriefRadius < 0 || cy - kBriefRadius < 0 || cx + kBriefRadius + 1 >= level1.width ||
      cy + kBriefRadius + 1 >= level1.height) {
    return false;
  }
  Descriptor out;
  for (int b = 0; b < kBriefBits; ++b) {
    const std::int8_t* o = &kPattern.offsets[static_cast<std::size_t>(4 * b)];
    const int a = BoxSum(level1, cx + o[0], cy + o[1]);
    const int c = BoxSum(level1, cx + o[2], cy + o[3]);
    if (a < c) out.bits[b >> 6] |= std::uint64_t{1} << (b & 63);
  }
  *d = out;
  return true;
}

int Hamming(const Descriptor& a, const Descriptor& b) noexcept {
  int n = 0;
  for (int k = 0; k < kBriefBits / 64; ++k) {
    n += static_cast<int>(std::bitset<64>(a.bits[k] ^ b.bits[k]).count());
  }
  return n;
}

int MatchDescriptors(const Descriptor* query, int n_query, const Descriptor* train, int n_train,
                     const DescriptorMatchParams& params, int* match) noexcept {
  // One pass over all pairs: each query's nearest and second nearest train descriptor, and
  // each train descriptor's nearest query (for the mutual check). Ties keep the lowest
  // index (deterministic).
  SWBA_ASSERT(n_train >= 0 && n_train <= kMaxMatchTrain);
  int train_best[kMaxMatchTrain];
  int train_best_d[kMaxMatchTrain];
  n_train = std::min(std::max(n_train, 0), kMaxMatchTrain);  // the assert's handler may return
  for (int j = 0; j < n_train; ++j) {
    train_best[j] = -1;
    train_best_d[j] = kBriefBits + 1;
  }
  int found = 0;
  for (int i = 0; i < n_query; ++i) {
    match[i] = -1;
    int best = kBriefBits + 1, second = kBriefBits + 1, best_j = -1;
    for (int j = 0; j < n_train; ++j) {
      const int dist = Hamming(query[i], train[j]);
      if (dist < best) {
        second = best;
        best = dist;
        best_j = j;
      } else if (dist < second) {
        second = dist;
      }
      if (dist < train_best_d[j]) {
        train_best_d[j] = dist;
        train_best[j] = i;
      }
    }
    // A tie (best == second) fails the ratio: the query is ambiguous.
    if (best_j < 0 || best > params.max_distance ||
        !(static_cast<float>(best) < params.ratio * static_cast<float>(second))) {
      continue;
    }
    match[i] = best_j;
  }
  for (int i = 0; i < n_query; ++i) {
    if (match[i] < 0) continue;
    if (train_best[match[i]] != i) {
      match[i] = -1;
      continue;
    }
    ++found;
  }
  return found;
}

}  // namespace swba::frontend
