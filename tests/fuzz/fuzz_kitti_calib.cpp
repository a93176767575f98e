// Fuzz target: a KITTI odometry calib.txt (estimator/camera: LoadKittiCalibration), read
// twice: without the image size (0 x 0: derived from the principal point) and with 1241 x 376.
// Invariants: an accepted file gives a rectified calibration with fx, fy > 0, identical
// left/right intrinsics, zero distortion and a positive baseline along -x; with the size
// given it also validates; a refusal leaves the output untouched.
#include <cmath>

#include "estimator/camera/calibration.hpp"
#include "fuzz_util.hpp"

namespace {

void Check(const swba::StereoCalibration& c, bool sized) {
  FUZZ_CHECK(c.source == swba::StereoCalibration::Source::kKitti && c.rectified, "source/rectified");
  FUZZ_CHECK(c.left.fx > 0.0 && c.left.fy > 0.0 && std::isfinite(c.left.fx) && std::isfinite(c.left.fy), "focal");
  FUZZ_CHECK(c.left.fx == c.right.fx && c.left.cx == c.right.cx && c.left.cy == c.right.cy &&
                 c.left.width == c.right.width,
             "left and right intrinsics differ");
  FUZZ_CHECK(c.left.k1 == 0.0 && c.left.k2 == 0.0 && c.left.p1 == 0.0 && c.left.p2 == 0.0, "distortion");
  const swba::Vec3 t = c.T_right_left.translation();
  FUZZ_CHECK(t.x() < 0.0 && t.y() == 0.0 && t.z() == 0.0 && std::isfinite(t.x()), "baseline (%g %g %g)", t.x(),
             t.y(), t.z());
  if (sized) {
    FUZZ_CHECK(c.left.width == 1241 && c.left.height == 376, "size");
    FUZZ_CHECK(c.Validate().ok(), "a sized accepted file must validate");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = swba::fuzz::TempPath("calib.txt");
  swba::fuzz::WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));
  for (int sized = 0; sized < 2; ++sized) {
    swba::StereoCalibration c;
    c.rate_hz = 7.0;  // marker: untouched on refusal
    const swba::Status s =
        swba::LoadKittiCalibration(path.c_str(), sized ? 1241 : 0, sized ? 376 : 0, &c);
    if (!s.ok()) {
      swba::fuzz::Note("refused: %s (line %d)", s.message(), s.line());
      FUZZ_CHECK(s.message()[0] != '\0', "refused without a message");
      FUZZ_CHECK(c.rate_hz == 7.0, "a refused file changed the output");
      continue;
    }
    swba::fuzz::Note("accepted: fx %g, baseline %g m", c.left.fx, c.Baseline());
    Check(c, sized != 0);
  }
  return 0;
}
