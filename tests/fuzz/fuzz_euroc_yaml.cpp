// Fuzz target: a pair of EuRoC/ASL sensor.yaml files (estimator/camera: LoadEurocStereoCalibration,
// the cv::FileStorage boundary in calibration_yaml.cpp). Input: cam0's text, a line "@@@",
// cam1's text (no separator: the same text for both). Invariants: an accepted pair
// validates (source EuRoC, not rectified, sizes in [1, 16384] and equal, baseline in
// (0.001, 10] m, T_BS rigid); a refusal leaves the output untouched.
#include <cmath>

#include "estimator/camera/calibration.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path0 = swba::fuzz::TempPath("cam0_sensor.yaml");
  static const std::string path1 = swba::fuzz::TempPath("cam1_sensor.yaml");
  std::vector<std::string> files = swba::fuzz::SplitSections(data, size, 2);
  const bool one = std::string(reinterpret_cast<const char*>(data), size).find("\n@@@\n") == std::string::npos;
  swba::fuzz::WriteFile(path0, files[0]);
  swba::fuzz::WriteFile(path1, one ? files[0] : files[1]);

  swba::StereoCalibration c;
  c.rate_hz = 7.0;  // marker: untouched on refusal
  const swba::Status s = swba::LoadEurocStereoCalibration(path0.c_str(), path1.c_str(), &c);
  if (!s.ok()) {
    swba::fuzz::Note("refused: %s: %s", s.key() != nullptr ? s.key() : "", s.message());
    FUZZ_CHECK(s.message()[0] != '\0', "refused without a message");
    FUZZ_CHECK(c.rate_hz == 7.0, "a refused file changed the output");
    return 0;
  }
  swba::fuzz::Note("accepted: %dx%d, baseline %g m", c.left.width, c.left.height, c.Baseline());
  FUZZ_CHECK(c.source == swba::StereoCalibration::Source::kEuroc && !c.rectified, "source/rectified");
  FUZZ_CHECK(c.Validate().ok(), "an accepted pair must validate");
  FUZZ_CHECK(c.left.width >= 1 && c.left.width <= 16384 && c.left.height >= 1 && c.left.height <= 16384,
             "size %dx%d", c.left.width, c.left.height);
  const double b = c.Baseline();
  FUZZ_CHECK(std::isfinite(b) && b > 1e-3 && b <= 10.0, "baseline %g", b);
  FUZZ_CHECK(std::isfinite(c.rate_hz) && c.rate_hz >= 0.0, "rate %g", c.rate_hz);
  for (const swba::SE3* T : {&c.T_body_left, &c.T_body_right, &c.T_right_left}) {
    const swba::Mat3 R = T->rotation().Matrix();
    FUZZ_CHECK(T->Matrix().allFinite() && (R.transpose() * R - swba::Mat3::Identity()).norm() < 1e-6,
               "a transform is not rigid");
  }
  return 0;
}
