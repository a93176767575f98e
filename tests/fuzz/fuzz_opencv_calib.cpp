// Fuzz target: an OpenCV stereoCalibrate YAML (estimator/camera: LoadOpenCvStereoCalibration,
// the cv::FileStorage boundary in calibration_yaml.cpp). Input: the text of the file, read
// three ways: radial-tangential without a camera size, radial-tangential with 1280 x 720,
// and fisheye without a size. Invariants: an accepted file gives a raw (not rectified)
// calibration of the requested model that validates (finite intrinsics, principal point
// inside the image, sizes in [1, 16384] and equal, baseline in (0.001, 10] m, R a rotation);
// with the size given the result has that size; unprojecting pixels either fails or gives
// finite rays; a refusal has a message and leaves the output untouched.
#include <cmath>

#include "estimator/camera/calibration.hpp"
#include "fuzz_util.hpp"

namespace {

void Check(const swba::StereoCalibration& c, swba::OpenCvModel model, bool sized) {
  FUZZ_CHECK(c.source == swba::StereoCalibration::Source::kOpenCv && !c.rectified, "source/rectified");
  FUZZ_CHECK(c.Validate().ok(), "an accepted file must validate");
  const swba::DistortionModel want =
      model == swba::OpenCvModel::kFisheye ? swba::DistortionModel::kEquidistant : swba::DistortionModel::kRadTan;
  FUZZ_CHECK(c.left.model == want && c.right.model == want, "distortion model");
  FUZZ_CHECK(c.left.width >= 1 && c.left.width <= 16384 && c.left.height >= 1 && c.left.height <= 16384 &&
                 c.left.width == c.right.width && c.left.height == c.right.height,
             "size %dx%d / %dx%d", c.left.width, c.left.height, c.right.width, c.right.height);
  if (sized) FUZZ_CHECK(c.left.width == 1280 && c.left.height == 720, "size %dx%d", c.left.width, c.left.height);
  const double b = c.Baseline();
  FUZZ_CHECK(std::isfinite(b) && b > 1e-3 && b <= 10.0, "baseline %g", b);
  const swba::Mat3 R = c.T_right_left.rotation().Matrix();
  FUZZ_CHECK((R.transpose() * R - swba::Mat3::Identity()).norm() < 1e-6 && R.determinant() > 0.0,
             "T_right_left is not a rotation");
  for (const swba::PinholeCamera* cam : {&c.left, &c.right}) {
    const double u[3] = {0.0, 0.5 * cam->width, cam->width - 1.0};
    const double v[3] = {0.0, 0.5 * cam->height, cam->height - 1.0};
    for (int i = 0; i < 3; ++i) {
      swba::Vec2 m(0.0, 0.0);
      if (cam->Unproject(swba::Vec2(u[i], v[i]), &m).ok()) FUZZ_CHECK(m.allFinite(), "a ray is not finite");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = swba::fuzz::TempPath("stereo_calib.yaml");
  swba::fuzz::WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));
  const swba::OpenCvModel models[3] = {swba::OpenCvModel::kRadTan, swba::OpenCvModel::kRadTan,
                                       swba::OpenCvModel::kFisheye};
  for (int run = 0; run < 3; ++run) {
    const bool sized = run == 1;
    swba::StereoCalibration c;
    c.rate_hz = 7.0;  // marker: untouched on refusal
    const swba::Status s = swba::LoadOpenCvStereoCalibration(path.c_str(), models[run], sized ? 1280 : 0,
                                                             sized ? 720 : 0, &c);
    if (!s.ok()) {
      swba::fuzz::Note("refused: %s: %s (line %d)", s.key() != nullptr ? s.key() : "", s.message(), s.line());
      FUZZ_CHECK(s.message()[0] != '\0', "refused without a message");
      FUZZ_CHECK(c.rate_hz == 7.0, "a refused file changed the output");
      continue;
    }
    swba::fuzz::Note("accepted: %dx%d, baseline %g m", c.left.width, c.left.height, c.Baseline());
    Check(c, models[run], sized);
  }
  return 0;
}
