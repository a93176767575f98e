// Fuzz target: a Kalibr camchain.yaml (firmware_like/app/config: LoadKalibrCamchain).
// Input: the text of the file. Invariants: an accepted camchain gives a calibration that
// validates (finite intrinsics, principal point inside the image, equal sizes, baseline in
// (0.001, 10] m, T_right_left a rotation); a refusal has an error text and leaves the
// output untouched.
#include <cmath>

#include "firmware_like/app/config.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static swba::app::ConfigTree scratch;
  static const std::string path = swba::fuzz::TempPath("camchain.yaml");
  swba::fuzz::WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));

  swba::StereoCalibration c;
  c.rate_hz = 7.0;  // marker: untouched on refusal
  swba::app::ConfigError error;
  const swba::Status s = swba::app::LoadKalibrCamchain(path.c_str(), &scratch, &c, &error);
  FUZZ_CHECK(swba::fuzz::Terminated(error.text), "error text not terminated");
  if (!s.ok()) {
    swba::fuzz::Note("refused: %s", error.text);
    FUZZ_CHECK(error.text[0] != '\0', "refused (%s) without an error text", s.message());
    FUZZ_CHECK(c.rate_hz == 7.0, "a refused file changed the output");
    return 0;
  }
  swba::fuzz::Note("accepted: %dx%d, baseline %g m", c.left.width, c.left.height, c.Baseline());
  FUZZ_CHECK(c.Validate().ok(), "an accepted camchain must validate");
  FUZZ_CHECK(c.left.width == c.right.width && c.left.height == c.right.height && c.left.width > 0 &&
                 c.left.height > 0,
             "image sizes %dx%d / %dx%d", c.left.width, c.left.height, c.right.width, c.right.height);
  const double b = c.Baseline();
  FUZZ_CHECK(std::isfinite(b) && b > 1e-3 && b <= 10.0, "baseline %g", b);
  const swba::Mat3 R = c.T_right_left.rotation().Matrix();
  FUZZ_CHECK((R.transpose() * R - swba::Mat3::Identity()).norm() < 1e-6 && R.determinant() > 0.0,
             "T_right_left is not a rotation");
  FUZZ_CHECK(c.T_body_left.Matrix().allFinite() && c.T_body_right.Matrix().allFinite(), "body transforms");
  return 0;
}
