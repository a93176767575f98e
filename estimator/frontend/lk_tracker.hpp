// Pyramidal inverse-compositional Lucas-Kanade for a translation-only warp
// (Baker & Matthews, "Lucas-Kanade 20 years on", IJCV 2004, sec. 3.2; pyramid as in
// Bouguet, "Pyramidal implementation of the Lucas Kanade feature tracker", 2000).
//
// The template's gradients and its 2x2 Hessian are computed once per level; each
// iteration only samples the target. A translation keeps every pixel's sub-pixel
// fraction equal, so one set of bilinear weights serves the whole patch. A mean
// brightness offset between template and target is removed from the residual (the
// cameras' auto-exposure changes between frames). No allocation: the patch lives on the stack.
//
// SIMD: the patch sampling, gradients and per-pixel sums run on four-float vectors (GCC/Clang
// vector extensions, NEON widening loads on ARM); every sum over the 81 pixels is four lane
// sums combined in a fixed order, then the leftover pixel. The order differs from a
// pixel-by-pixel loop (tracks move by ~1e-4 px, test_frontend_kernels) and is the same on
// every run: deterministic.
//
// A known scale change (a point the camera approaches: its patch grows by z / z') is taken
// out of the template instead of the warp: the template is resampled around the source
// point at 1 / scale pixel spacing, T'(x) = from(p + x / scale), so that it matches the
// target's grown patch under a pure translation, to(p' + x) ~ T'(x). The iterations stay
// translation-only with the shared bilinear weights; only the template costs per-pixel
// weights (121 taps per level) when scale != 1.
#pragma once

#include "estimator/frontend/image_ops.hpp"

namespace swba::frontend {

struct LkParams {
  int levels = 4;             // pyramid levels used (<= the pyramids' levels)
  int max_iterations = 10;    // per level: the cap that bounds the cost
  float epsilon_px = 0.03f;   // stop when the update is below this [px at that level]
  float min_eigen = 1e-3f;    // template Hessian's min eigenvalue per pixel [grey^2/px^2]
  float max_residual = 24.0f; // mean |residual| at level 0 above which the track fails [grey]
};

enum class LkOutcome : std::uint8_t {
  kOk,
  kOutOfImage,  // the patch left the image at some level
  kLowTexture,  // the template's Hessian is (nearly) singular
  kDiverged,    // the final residual is too large
};

constexpr int kLkHalfPatch = 4;                    // 9x9 patch
constexpr int kLkPatch = 2 * kLkHalfPatch + 1;

// Tracks the level-0 point (x, y) of `from` into `to`, starting at the level-0 guess
// (gx, gy); writes the level-0 result. Both pyramids need >= params.levels levels.
LkOutcome TrackPoint(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                     float gx, float gy, const LkParams& params, float* out_x,
                     float* out_y) noexcept;

// The same with the patch's scale in `to` relative to `from` known (predicted): `scale`
// in [kLkMinScale, kLkMaxScale], 1 = TrackPoint. The backward check of a scaled track
// passes 1 / scale.
constexpr float kLkMinScale = 0.5f, kLkMaxScale = 2.0f;
LkOutcome TrackPointScaled(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                           float gx, float gy, float scale, const LkParams& params, float* out_x,
                           float* out_y) noexcept;

// The same, adding the work done to *work [LK iterations]: one per iteration and one per
// level whose template was built (the unit of the front-end's per-frame LK cap). One call
// does at most LkCallMaxWork(params, levels) of it.
LkOutcome TrackPointScaled(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                           float gx, float gy, float scale, const LkParams& params, float* out_x,
                           float* out_y, int* work) noexcept;
constexpr int LkCallMaxWork(const LkParams& params, int levels) {
  return (levels < params.levels ? levels : params.levels) * (1 + params.max_iterations);
}

// A track's anchor: the pixels its level-0 template is sampled from in the frame the anchor
// was taken (an integer block and the point's fraction), so the template can be rebuilt in
// any later frame, bit for bit the one TrackPoint would build there (docs/frontend.md,
// "Anchored refinement").
constexpr int kLkAnchorBlock = kLkPatch + 3;  // the 11 x 11 sample and its bilinear taps
struct LkAnchor {
  std::uint8_t px[kLkAnchorBlock * kLkAnchorBlock];
  float fx = 0.0f, fy = 0.0f;  // the point's fraction in the block's centre pixel [px]
  bool valid = false;
};
// Takes the anchor of the level-0 point (x, y) of `img`; false (anchor invalid) when its
// block leaves the image.
bool MakeLkAnchor(const ImageView& img, float x, float y, LkAnchor* anchor) noexcept;
// Level-0 LK of the anchor's template into `to` from the guess (gx, gy), translation only,
// the brightness offset removed, as TrackPoint on level 0; adds its work to *work (one
// for the template, one per iteration: at most 1 + params.max_iterations).
LkOutcome RefineToAnchor(const LkAnchor& anchor, const ImageView& to, float gx, float gy,
                         const LkParams& params, float* out_x, float* out_y, int* work) noexcept;

}  // namespace swba::frontend
