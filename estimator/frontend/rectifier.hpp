// Stereo rectification of a raw calibrated pair (pinhole + radial-tangential or
// equidistant fisheye, estimator/camera/pinhole_camera.hpp) and the
// per-pixel remap tables that apply it.
//
// Construction (Fusiello, Trucco, Verri, "A compact algorithm for rectification of stereo
// pairs", MVA 2000; the same common-orientation idea as Bouguet's stereoRectify): both
// cameras are rotated to one orientation whose x axis is the baseline and whose z axis is
// the mean of the two optical axes made orthogonal to it; both get the same pinhole, so
// corresponding points lie on the same row and disparity is uL - uR.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "estimator/camera/calibration.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/types.hpp"

namespace swba::frontend {

// The widest field the rectified pinhole spans across the longer image side [deg]. A
// pinhole stretches the border of a 100-degree field by 1 / cos^2(50 deg) = 2.4 against its
// centre; past that the stretched border holds little but interpolated raw pixels.
// Narrow lenses (EuRoC's 458 px over 752 px: 79 degrees) keep their own focal length.
inline constexpr double kMaxRectifiedFovDeg = 100.0;

struct StereoRectification {
  StereoPinhole model;                   // the rectified pair the estimator uses
  Mat3 R_rect_left = Mat3::Identity();   // raw left camera coords -> rectified left coords
  Mat3 R_rect_right = Mat3::Identity();  // raw right camera coords -> rectified right coords
  bool pass_through = false;             // input already rectified (KITTI): no remap
};

// Computes the rectifying rotations and the common pinhole. Fails on an invalid
// calibration (NaN, non-positive focal length, size mismatch, degenerate baseline).
Status ComputeStereoRectification(const StereoCalibration& calib,
                                  StereoRectification* out) noexcept;

// Maps a rectified pixel of one camera to its raw (distorted) pixel; false outside the
// model's domain. `R_rect_raw` is R_rect_left or R_rect_right.
bool RectifiedToRaw(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                    double u, double v, double* u_raw, double* v_raw) noexcept;

// Maps a raw pixel to its rectified pixel (undistort, rotate, project).
Status RawToRectified(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                      double u_raw, double v_raw, double* u, double* v) noexcept;

// A bilinear remap from a compact map, fixed point. The exact point map (RectifiedToRaw)
// is sampled at Init on a grid of nodes every kGridStep output pixels, in 1/1024 px; Apply
// interpolates the nodes bilinearly to each output pixel's raw point in 1/256 px (integers
// only: RowLerp and the per-cell line of rectifier.cpp, the same in SourcePoint) and
// samples the raw image there:
//   x0 = x >> 8, ax = x & 255 (same for y), both taps inside: 0 <= x < 256 (W - 1)
//   out = ((p00 (256 - ax) + p01 ax) (256 - ay) + (p10 (256 - ax) + p11 ax) ay + 2^15) >> 16
// Per chunk of kChunk pixels of a row: per grid cell the line of its points (one vector
// multiply-add per coordinate); a branch-free pass in 32-bit lanes computes the taps'
// addresses (y0 stride + x0: strided sources need no division), fractions and validity; a
// scalar gather loads the two taps of each source row as one 16-bit word; a branch-free
// pass evaluates the formula in 16-bit lanes (Blend). GCC vectorises all but the gather
// (SSE2 / AVX2 on x86-64, NEON on AArch64 and armhf). Pixels without a source
// point at tap 0 and are zeroed by their validity byte. A cell with a node that has no
// raw point, or one farther than kMaxNodePx from the image, has no source. Per output pixel
// Apply reads only the image (the nodes of a chunk are a few hundred bytes): it is bound by
// its instructions, not by DRAM (docs/frontend.md, "Rectification"). The interpolated point
// is within 1/32 px of the exact one on the EuRoC and a 100-degree fisheye calibration
// (tests/test_remap.cpp). The chunk buffers live on the stack: Apply is const, reentrant
// and never allocates. Built once at Init. Memory: the nodes, 8 bytes each, a byte per
// cell, and the validity mask (1 byte per pixel, for the front-end's feature mask; Apply
// does not read it). The taps are read as 16-bit words in memory order: little-endian
// targets only (x86-64, AArch64 and armhf Linux), checked at compile time.
class RemapTable {
 public:
  static constexpr int kFractionBits = 8;   // tap fractions [1/256 px]
  static constexpr int kNodeBits = 10;      // node coordinates [1/1024 px]
  static constexpr int kGridShift = 3;      // grid step 2^3 = 8 output pixels
  static constexpr int kGridStep = 1 << kGridShift;
  static constexpr int kChunk = 256;        // pixels per pass, a multiple of kGridStep
  static constexpr int kMaxSide = 16384;    // image sides [px]
  static constexpr int kMaxNodePx = 16384;  // |node coordinate| limit [px]: 32-bit lanes
  static constexpr int kMaxStride = 1 << 17;  // source stride [bytes]: 32-bit tap addresses

  // Samples the nodes and builds the mask for one camera (the only allocation). Fails on
  // an image side outside [2, kMaxSide].
  Status Init(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw) noexcept;
  // Remaps `src` (raw, size raw.width x raw.height, width <= stride <= kMaxStride) into
  // `dst` (rect size); pixels without a source are 0.
  void Apply(const ImageView& src, const MutableImageView& dst) const noexcept;
  // The raw point Apply samples for output pixel (u, v) [1/256 px]; false without a source.
  bool SourcePoint(int u, int v, int* x256, int* y256) const noexcept;
  // 1 where the output pixel has a source (SourcePoint true), else 0.
  const std::uint8_t* valid() const noexcept { return valid_.data(); }
  // Bytes held (nodes, cells, mask).
  std::size_t memory_bytes() const noexcept {
    return (node_x_.size() + node_y_.size()) * sizeof(std::int32_t) + cell_ok_.size() + valid_.size();
  }

 private:
  int width_ = 0, height_ = 0, src_width_ = 0, src_height_ = 0;
  int grid_w_ = 0, grid_h_ = 0;            // nodes per row, node rows
  std::vector<std::int32_t> node_x_, node_y_;  // raw point of node (i, j) at (i G, j G) [1/1024 px]
  std::vector<std::uint8_t> cell_ok_;      // (grid_h_ - 1) x (grid_w_ - 1): all 4 nodes usable
  std::vector<std::uint8_t> valid_;
};

}  // namespace swba::frontend
