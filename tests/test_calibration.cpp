// Calibration readers against the real files in ../shared/data and against broken copies.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "estimator/camera/calibration.hpp"
#include "test_support.hpp"

using swba::StatusCode;
using swba::StereoCalibration;

namespace {
std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/swba_test_calib_" + std::to_string(::getpid()) + "_" + name;
  std::ofstream f(path);
  f << text;
  return path;
}
std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  REQUIRE(pos != std::string::npos);
  return s.replace(pos, from.size(), to);
}
std::string Cam(int i) {
  return swba::test::DataDir() + "/euroc_v101_micro/mav0/cam" + std::to_string(i) + "/sensor.yaml";
}
std::string KittiCalib() { return swba::test::DataDir() + "/kitti_seq1/calib.txt"; }
}  // namespace

TEST_CASE("EuRoC sensor.yaml pair loads into StereoCalibration") {
  SWBA_REQUIRE_DATA(Cam(0));
  StereoCalibration c;
  REQUIRE_OK(swba::LoadEurocStereoCalibration(Cam(0).c_str(), Cam(1).c_str(), &c));
  CHECK(c.source == StereoCalibration::Source::kEuroc);
  CHECK_FALSE(c.rectified);
  CHECK(c.left.fx == Approx(458.654));
  CHECK(c.left.cy == Approx(248.375));
  CHECK(c.left.k1 == Approx(-0.28340811));
  CHECK(c.right.cx == Approx(379.999));
  CHECK(c.right.p2 == Approx(-3.55590700e-05));
  CHECK(c.left.width == 752);
  CHECK(c.left.height == 480);
  CHECK(c.rate_hz == Approx(20.0));
  // Stereo extrinsic inv(T_BS_cam1) * T_BS_cam0: ~0.110 m, almost a pure x shift.
  CHECK(c.Baseline() == Approx(0.110).margin(0.002));
  CHECK(c.T_right_left.translation().x() < -0.10);
  CHECK(c.T_right_left.rotation().Log().norm() < 0.02);
  REQUIRE_OK(c.Validate());
}

TEST_CASE("EuRoC sensor.yaml pair of rectified images (a recording of the sim rig) is marked rectified") {
  auto yaml = [](double tx, double k1, double fx) {
    char text[1024];
    std::snprintf(text, sizeof(text),
                  "%%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n"
                  "  data: [1, 0, 0, %.17g, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
                  "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
                  "intrinsics: [%.17g, 420, 376, 240]\ndistortion_model: radial-tangential\n"
                  "distortion_coefficients: [%.17g, 0, 0, 0]\n",
                  tx, fx, k1);
    return std::string(text);
  };
  StereoCalibration c;
  const std::string left = WriteTemp("rect0.yaml", yaml(0.0, 0.0, 420.0));
  REQUIRE_OK(swba::LoadEurocStereoCalibration(left.c_str(), WriteTemp("rect1.yaml", yaml(0.12, 0.0, 420.0)).c_str(), &c));
  CHECK(c.rectified);
  CHECK(c.Baseline() == 0.12);
  CHECK(c.Rectified().fx == 420.0);
  // Any distortion, other intrinsics, or the right camera on the -x side: raw images.
  REQUIRE_OK(swba::LoadEurocStereoCalibration(left.c_str(), WriteTemp("rect2.yaml", yaml(0.12, -0.01, 420.0)).c_str(), &c));
  CHECK_FALSE(c.rectified);
  REQUIRE_OK(swba::LoadEurocStereoCalibration(left.c_str(), WriteTemp("rect3.yaml", yaml(0.12, 0.0, 421.0)).c_str(), &c));
  CHECK_FALSE(c.rectified);
  REQUIRE_OK(swba::LoadEurocStereoCalibration(left.c_str(), WriteTemp("rect4.yaml", yaml(-0.12, 0.0, 420.0)).c_str(), &c));
  CHECK_FALSE(c.rectified);
}

TEST_CASE("KITTI calib.txt (unlabelled and labelled rows) loads into the same type") {
  SWBA_REQUIRE_DATA(KittiCalib());
  StereoCalibration c;
  REQUIRE_OK(swba::LoadKittiCalibration(KittiCalib().c_str(), 1226, 370, &c));
  CHECK(c.source == StereoCalibration::Source::kKitti);
  CHECK(c.rectified);
  CHECK(c.left.fx == Approx(707.0912));
  CHECK(c.left.cx == Approx(601.8873));
  CHECK(c.left.cy == Approx(183.1104));
  CHECK(c.Baseline() == Approx(379.8145 / 707.0912));
  const swba::StereoPinhole m = c.Rectified();
  REQUIRE_OK(m.Validate());
  CHECK(m.baseline == Approx(0.5372).margin(1e-4));

  // The usual KITTI odometry layout with labels and extra rows.
  const std::string text = ReadFile(KittiCalib());
  const auto nl = text.find('\n');
  const std::string labelled = "P0: " + text.substr(0, nl) + "\nP1: " + text.substr(nl + 1) +
                               "\nP2: " + text.substr(0, nl) + "\nTr: 1 0 0 0 0 1 0 0 0 0 1 0\n";
  StereoCalibration c2;
  REQUIRE_OK(swba::LoadKittiCalibration(WriteTemp("labelled.txt", labelled).c_str(), 1226, 370, &c2));
  CHECK(c2.Baseline() == Approx(c.Baseline()));
}

TEST_CASE("Broken KITTI files: precise message with line and key, output untouched") {
  SWBA_REQUIRE_DATA(KittiCalib());
  const std::string text = ReadFile(KittiCalib());
  const auto nl = text.find('\n');
  StereoCalibration c;
  c.rate_hz = 123.0;  // sentinel: must survive every failure

  // Truncated: the second row is cut in half.
  auto st = swba::LoadKittiCalibration(
      WriteTemp("trunc.txt", text.substr(0, nl + 40)).c_str(), 1226, 370, &c);
  CHECK(st.code() == StatusCode::kParseError);
  CHECK(st.line() == 2);
  CHECK(std::string(st.key()) == "P1");
  // Only one row.
  st = swba::LoadKittiCalibration(WriteTemp("one.txt", text.substr(0, nl + 1)).c_str(), 1226, 370, &c);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(std::string(st.key()) == "P1");
  // NaN.
  st = swba::LoadKittiCalibration(WriteTemp("nan.txt", "nan" + text.substr(text.find(' '))).c_str(),
                                  1226, 370, &c);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(st.index() == 0);
  CHECK(st.line() == 1);
  // Negative focal length.
  st = swba::LoadKittiCalibration(WriteTemp("neg.txt", "-" + text).c_str(), 1226, 370, &c);
  CHECK(st.code() == StatusCode::kOutOfRange);
  // Garbage token.
  st = swba::LoadKittiCalibration(WriteTemp("junk.txt", Replace(text, "0.000000000000e+00", "zero")).c_str(),
                                  1226, 370, &c);
  CHECK(st.code() == StatusCode::kParseError);
  CHECK(st.line() == 1);
  // Missing file.
  st = swba::LoadKittiCalibration("/nonexistent/calib.txt", 1226, 370, &c);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(c.rate_hz == 123.0);
}

TEST_CASE("Broken EuRoC files: truncated, missing key, NaN, negative focal length") {
  SWBA_REQUIRE_DATA(Cam(0));
  const std::string good = ReadFile(Cam(0));
  const std::string cam1 = Cam(1);
  StereoCalibration c;
  c.rate_hz = 123.0;
  auto load = [&](const std::string& name, const std::string& text) {
    return swba::LoadEurocStereoCalibration(WriteTemp(name, text).c_str(), cam1.c_str(), &c);
  };
  auto key_of = [](const swba::Status& s) { return std::string(s.key() ? s.key() : ""); };

  // Truncated in the middle of the T_BS data list: YAML syntax error, caught at the boundary.
  auto st = load("trunc.yaml", good.substr(0, good.find("0.999557249008")));
  INFO(st.ToText().c_str);
  CHECK_FALSE(st.ok());
  CHECK((st.code() == StatusCode::kParseError || st.code() == StatusCode::kNotFound));
  // Truncated after T_BS: intrinsics missing.
  st = load("trunc2.yaml", good.substr(0, good.find("intrinsics")));
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(key_of(st) == "intrinsics");
  // Missing key.
  st = load("nokey.yaml", Replace(good, "distortion_coefficients:", "distortion_coefs:"));
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(key_of(st) == "distortion_coefficients");
  // NaN intrinsics.
  st = load("nan.yaml", Replace(good, "458.654", ".nan"));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "intrinsics");
  CHECK(st.index() == 0);
  // Negative focal length.
  st = load("neg.yaml", Replace(good, "457.296", "-457.296"));
  CHECK(st.code() == StatusCode::kOutOfRange);
  CHECK(key_of(st) == "intrinsics");
  CHECK(st.index() == 1);
  // Wrong element count.
  st = load("count.yaml", Replace(good, "[752, 480]", "[752]"));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "resolution");
  // Not a rotation.
  st = load("rot.yaml", Replace(good, "0.0148655429818", "0.5"));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "T_BS");
  // Unsupported model (radial-tangential and equidistant are read).
  st = load("model.yaml", Replace(good, "radial-tangential", "fov"));
  CHECK(st.code() == StatusCode::kNotSupported);
  CHECK(key_of(st) == "distortion_model");
  // Not YAML at all, and an empty file.
  st = load("garbage.yaml", "%YAML:1.0\n: : [[[ {{\n");
  CHECK_FALSE(st.ok());
  st = load("empty.yaml", "");
  CHECK_FALSE(st.ok());
  // Missing file.
  st = swba::LoadEurocStereoCalibration("/nonexistent/sensor.yaml", cam1.c_str(), &c);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(c.rate_hz == 123.0);  // never partially written
}
