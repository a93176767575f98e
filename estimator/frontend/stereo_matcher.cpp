#include "estimator/frontend/stereo_matcher.hpp"

#include <cmath>

#include "estimator/frontend/image_ops.hpp"

namespace swba::frontend {
namespace {

constexpr int kW = 2 * kStereoHalfWindow + 1;
constexpr int kN = kW * kW;
constexpr int kMaxRange = 512;

struct Patch {
  int v[kN];
  std::int64_t sum = 0, sum_sq = 0;
};

inline bool LoadPatch(const ImageView& img, int x, int y, Patch* p) noexcept {
  if (x - kStereoHalfWindow < 0 || y - kStereoHalfWindow < 0 ||
      x + kStereoHalfWindow >= img.width || y + kStereoHalfWindow >= img.height) {
    return false;
  }
  p->sum = 0;
  p->sum_sq = 0;
  for (int r = 0; r < kW; ++r) {
    const std::uint8_t* row = img.Row(y - kStereoHalfWindow + r) + x - kStereoHalfWindow;
    for (int c = 0; c < kW; ++c) {
      const int v = row[c];
      p->v[r * kW + c] = v;
      p->sum += v;
      p->sum_sq += v * v;
    }
  }
  return true;
}

// ZNCC of `p` against the window of `img` centred on (x, y) (caller checked the bounds).
inline float Zncc(const Patch& p, const ImageView& img, int x, int y) noexcept {
  int sum = 0, sum_sq = 0, cross = 0;
  for (int r = 0; r < kW; ++r) {
    const std::uint8_t* row = img.Row(y - kStereoHalfWindow + r) + x - kStereoHalfWindow;
    const int* pv = p.v + r * kW;
    for (int c = 0; c < kW; ++c) {
      const int v = row[c];
      sum += v;
      sum_sq += v * v;
      cross += v * pv[c];
    }
  }
  // ZNCC = (n sLR - sL sR) / sqrt((n sLL - sL^2)(n sRR - sR^2))
  const double n = kN;
  const double var_p = n * static_cast<double>(p.sum_sq) - static_cast<double>(p.sum * p.sum);
  const double var_r = n * sum_sq - static_cast<double>(sum) * sum;
  if (!(var_r > 0.0) || !(var_p > 0.0)) return -1.0f;
  const double cov = n * cross - static_cast<double>(p.sum) * sum;
  return static_cast<float>(cov / std::sqrt(var_p * var_r));
}

struct Search {
  int best_d = -1;
  float best = -2.0f, second = -2.0f;
  float at_minus = -2.0f, at_plus = -2.0f;
};

// Scores every d in [d_min, d_max] with the probe at x_probe + sign * d in `img`.
inline void Scan(const Patch& p, const ImageView& img, int x, int y, int sign, int d_min,
                 int d_max, Search* s, float* scores) noexcept {
  for (int d = d_min; d <= d_max; ++d) scores[d - d_min] = Zncc(p, img, x + sign * d, y);
  for (int d = d_min; d <= d_max; ++d) {
    if (scores[d - d_min] > s->best) {
      s->best = scores[d - d_min];
      s->best_d = d;
    }
  }
  for (int d = d_min; d <= d_max; ++d) {
    if (d >= s->best_d - 1 && d <= s->best_d + 1) continue;
    if (scores[d - d_min] > s->second) s->second = scores[d - d_min];
  }
  s->at_minus = s->best_d > d_min ? scores[s->best_d - 1 - d_min] : -2.0f;
  s->at_plus = s->best_d < d_max ? scores[s->best_d + 1 - d_min] : -2.0f;
}

}  // namespace

StereoOutcome MatchAlongRow(const ImageView& left, const ImageView& right, int x, int y,
                            int d_min, int d_max, const StereoParams& params,
                            float* disparity) noexcept {
  int evaluations = 0;
  return MatchAlongRow(left, right, x, y, d_min, d_max, params, disparity, &evaluations);
}

StereoOutcome MatchAlongRow(const ImageView& left, const ImageView& right, int x, int y,
                            int d_min, int d_max, const StereoParams& params,
                            float* disparity, int* evaluations) noexcept {
  // Clip the range so that every probe window lies inside the right image.
  if (d_min < 0) d_min = 0;
  const int d_fit = x - kStereoHalfWindow;  // uR - half >= 0
  if (d_max > d_fit) d_max = d_fit;
  if (d_max - d_min + 1 > kMaxRange) d_max = d_min + kMaxRange - 1;
  if (d_max < d_min || y - kStereoHalfWindow < 0 || y + kStereoHalfWindow >= left.height ||
      x + kStereoHalfWindow >= left.width || x + kStereoHalfWindow >= right.width) {
    return StereoOutcome::kOutOfRange;
  }
  Patch pl;
  if (!LoadPatch(left, x, y, &pl)) return StereoOutcome::kOutOfRange;
  if (kN * pl.sum_sq - pl.sum * pl.sum <= 0) return StereoOutcome::kFlat;
  float scores[kMaxRange];
  Search s;
  Scan(pl, right, x, y, -1, d_min, d_max, &s, scores);
  *evaluations += d_max - d_min + 1;
  if (s.best_d < 0 || !(s.best >= params.min_zncc)) return StereoOutcome::kLowScore;
  if (s.second > -2.0f && !((1.0f - s.best) < params.max_ratio * (1.0f - s.second))) {
    return StereoOutcome::kAmbiguous;
  }
  // Left-right consistency: from the right pixel, search the left row over the same range.
  const int xr = x - s.best_d;
  Patch pr;
  if (!LoadPatch(right, xr, y, &pr)) return StereoOutcome::kOutOfRange;
  int back_max = d_max;
  if (xr + back_max + kStereoHalfWindow >= left.width) back_max = left.width - 1 - kStereoHalfWindow - xr;
  if (back_max >= d_min) {
    Search back;
    Scan(pr, left, xr, y, +1, d_min, back_max, &back, scores);
    *evaluations += back_max - d_min + 1;
    const int diff = back.best_d - s.best_d;
    if (back.best_d < 0 || diff > params.lr_tolerance_px || diff < -params.lr_tolerance_px) {
      return StereoOutcome::kLeftRight;
    }
  }
  float sub = 0.0f;
  if (s.at_minus > -2.0f && s.at_plus > -2.0f) sub = ParabolaOffset(s.at_minus, s.best, s.at_plus);
  *disparity = static_cast<float>(s.best_d) + sub;
  return StereoOutcome::kOk;
}

}  // namespace swba::frontend
