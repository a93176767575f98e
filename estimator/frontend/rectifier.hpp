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

// A precomputed bilinear remap, fixed point. Per output pixel the table holds the offset
// y0 W + x0 of the top-left source tap in a dense W-wide raw image, the two 8-bit
// fractions (ax, ay in 1/256 px) and a validity byte:
//   out = ((p00 (256 - ax) + p01 ax) (256 - ay) + (p10 (256 - ax) + p11 ax) ay + 2^15) >> 16
// Apply runs two passes per chunk of kChunk pixels of a row: a scalar gather loads the
// two taps of each source row as one 16-bit word (three loads per pixel), then a
// branch-free loop over the words, fractions and validity bytes evaluates the formula in
// 16-bit lanes with the same integers (rectifier.cpp, Blend), which GCC vectorises (SSE2 /
// AVX2 on x86-64, NEON on AArch64 and armhf). Pixels without a source point at tap 0 and
// are zeroed by their validity byte: no branch per pixel. A source whose stride is not
// its width takes a gather that finds the tap's row by a reciprocal multiply (exact:
// rectifier.cpp). The chunk buffers live on the stack: Apply is const, reentrant and never
// allocates. Built once at Init. Memory: width * height * 7 bytes (tap 4, fractions 2,
// validity 1). The taps are read as 16-bit words in memory order: little-endian targets
// only (x86-64, AArch64 and armhf Linux), checked at compile time.
class RemapTable {
 public:
  static constexpr int kFractionBits = 8;
  static constexpr int kChunk = 256;     // pixels per gather/blend pass (1 kB of stack)
  static constexpr int kRowShift = 42;   // reciprocal division tap / W (rectifier.cpp)

  // Allocates and fills the table for one camera (the only allocation). Fails on a raw
  // image side outside [2, 16384] or W H >= 2^28.
  Status Init(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw) noexcept;
  // Remaps `src` (raw, size raw.width x raw.height, stride >= width) into `dst` (rect
  // size); pixels without a source are 0.
  void Apply(const ImageView& src, const MutableImageView& dst) const noexcept;
  // 1 where the output pixel has a source (inside the raw image), else 0.
  const std::uint8_t* valid() const noexcept { return valid_.data(); }

 private:
  int width_ = 0, height_ = 0, src_width_ = 0, src_height_ = 0;
  std::uint64_t row_magic_ = 0;       // ceil(2^kRowShift / src_width_)
  std::vector<std::int32_t> tap_;     // y0 * src_width + x0 of the top-left tap; 0 if invalid
  std::vector<std::uint16_t> frac_;   // (ax << 8) | ay, fractions in 1/256 px
  std::vector<std::uint8_t> valid_;
};

}  // namespace swba::frontend
