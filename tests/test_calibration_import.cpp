// Calibration import end to end: a fisheye (equidistant) and an OpenCV-model stereo pair are
// written to Kalibr, EuRoC and OpenCV (cv::FileStorage) files here, loaded by swba's readers,
// rectified by the front-end's rectification, and a synthetic checkerboard's corners, projected
// through the true raw cameras, must land on the ideal rectified pinhole projection. Then the
// error paths: each bad file names its key.
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>
#include <unistd.h>

#include "estimator/camera/calibration.hpp"
#include "estimator/frontend/rectifier.hpp"
#include "firmware_like/app/config.hpp"
#include "test_support.hpp"

using swba::DistortionModel;
using swba::Mat3;
using swba::OpenCvModel;
using swba::PinholeCamera;
using swba::SE3;
using swba::SO3;
using swba::Status;
using swba::StatusCode;
using swba::StereoCalibration;
using swba::Vec2;
using swba::Vec3;

namespace {

struct Rig {
  PinholeCamera left, right;
  SE3 T_right_left;  // left camera -> right camera coordinates
};

// A wide fisheye pair (848 x 800, about 160 degrees across), Kannala-Brandt k1..k4.
Rig FisheyeRig() {
  Rig r;
  r.left = PinholeCamera{285.72, 285.93, 421.31, 398.14, -0.0048, 0.0408, 0.0, 0.0, 848, 800};
  r.left.model = DistortionModel::kEquidistant;
  r.left.k3 = -0.0385;
  r.left.k4 = 0.0065;
  r.right = PinholeCamera{286.11, 286.27, 426.24, 401.73, -0.0052, 0.0415, 0.0, 0.0, 848, 800};
  r.right.model = DistortionModel::kEquidistant;
  r.right.k3 = -0.0392;
  r.right.k4 = 0.0068;
  r.T_right_left = SE3(SO3::Exp(Vec3(0.002, -0.006, 0.001)), Vec3(-0.0642, 0.0002, -0.0003));
  return r;
}

// An OpenCV rational-model pair (1280 x 720): k1 k2 p1 p2 k3 k4 k5 k6.
Rig OpenCvRig(bool rational) {
  Rig r;
  r.left = PinholeCamera{910.2, 909.8, 641.5, 362.4, -0.29, 0.11, 0.0004, -0.0002, 1280, 720};
  r.right = PinholeCamera{905.7, 906.1, 633.9, 358.8, -0.28, 0.10, -0.0003, 0.0001, 1280, 720};
  r.left.k3 = -0.02;
  r.right.k3 = -0.018;
  if (rational) {
    r.left.k4 = 0.012;
    r.left.k5 = 0.003;
    r.left.k6 = 0.0005;
    r.right.k4 = 0.010;
    r.right.k5 = 0.002;
    r.right.k6 = 0.0004;
  }
  r.T_right_left = SE3(SO3::Exp(Vec3(0.003, 0.008, -0.002)), Vec3(-0.12, 0.0011, 0.0021));
  return r;
}

// Reference projections written from the models' definitions on the 3-D point (the
// off-axis angle by atan2, OpenCV's projectPoints formula), not through PinholeCamera.
Vec2 ProjectReference(const PinholeCamera& c, const Vec3& p) {
  if (c.model == DistortionModel::kEquidistant) {
    const double rho = std::hypot(p.x(), p.y());
    const double th = std::atan2(rho, p.z());
    const double th_d = th * (1.0 + c.k1 * std::pow(th, 2) + c.k2 * std::pow(th, 4) +
                              c.k3 * std::pow(th, 6) + c.k4 * std::pow(th, 8));
    const double s = rho > 0.0 ? th_d / rho : 1.0 / p.z();
    return Vec2(c.fx * s * p.x() + c.cx, c.fy * s * p.y() + c.cy);
  }
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double radial = (1.0 + c.k1 * r2 + c.k2 * std::pow(r2, 2) + c.k3 * std::pow(r2, 3)) /
                        (1.0 + c.k4 * r2 + c.k5 * std::pow(r2, 2) + c.k6 * std::pow(r2, 3));
  const double xd = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
  return Vec2(c.fx * xd + c.cx, c.fy * yd + c.cy);
}

std::string TempPath(const std::string& name) {
  return "/tmp/swba_test_calib_import_" + std::to_string(::getpid()) + "_" + name;
}
std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream f(path);
  f << text;
  return path;
}
std::string Num(double v) {
  char b[40];
  std::snprintf(b, sizeof(b), "%.17g", v);
  return b;
}
std::string Row(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + Num(v[i]);
  return s + "]";
}
std::string Coeffs(const PinholeCamera& c) {
  const double d[4] = {c.k1, c.k2, c.model == DistortionModel::kEquidistant ? c.k3 : c.p1,
                       c.model == DistortionModel::kEquidistant ? c.k4 : c.p2};
  return Row(d, 4);
}

// A Kalibr camchain.yaml of the rig (pinhole-equi or pinhole-radtan), as Kalibr lays it out.
std::string KalibrCamchain(const Rig& r) {
  std::string s;
  for (int i = 0; i < 2; ++i) {
    const PinholeCamera& c = i == 0 ? r.left : r.right;
    s += "cam" + std::to_string(i) + ":\n";
    if (i == 1) {
      const swba::Mat4 T = r.T_right_left.Matrix();
      s += "  T_cn_cnm1:\n";
      for (int k = 0; k < 4; ++k) {
        const double row[4] = {T(k, 0), T(k, 1), T(k, 2), T(k, 3)};
        s += "  - " + Row(row, 4) + "\n";
      }
    }
    s += "  cam_overlaps: [" + std::to_string(1 - i) + "]\n  camera_model: pinhole\n";
    s += "  distortion_coeffs: " + Coeffs(c) + "\n";
    s += std::string("  distortion_model: ") +
         (c.model == DistortionModel::kEquidistant ? "equidistant" : "radtan") + "\n";
    const double k[4] = {c.fx, c.fy, c.cx, c.cy};
    s += "  intrinsics: " + Row(k, 4) + "\n  resolution: [" + std::to_string(c.width) + ", " +
         std::to_string(c.height) + "]\n  rostopic: /cam" + std::to_string(i) + "/image_raw\n";
  }
  return s;
}

// An EuRoC/ASL sensor.yaml for one camera with body pose T_BS.
std::string EurocSensorYaml(const PinholeCamera& c, const SE3& T_BS) {
  const swba::Mat4 T = T_BS.Matrix();
  double m[16];
  for (int k = 0; k < 16; ++k) m[k] = T(k / 4, k % 4);
  const double in[4] = {c.fx, c.fy, c.cx, c.cy};
  return "%YAML:1.0\nsensor_type: camera\ncomment: synthetic\nT_BS:\n  cols: 4\n  rows: 4\n  data: " +
         Row(m, 16) + "\nrate_hz: 20\nresolution: [" + std::to_string(c.width) + ", " +
         std::to_string(c.height) + "]\ncamera_model: pinhole\nintrinsics: " + Row(in, 4) +
         "\ndistortion_model: " +
         (c.model == DistortionModel::kEquidistant ? "equidistant" : "radial-tangential") +
         "\ndistortion_coefficients: " + Coeffs(c) + "\n";
}

// What cv::stereoCalibrate's callers store: K1 D1 K2 D2 R T and the image size.
// `n_dist` coefficients per camera (4: fisheye k1..k4 or radtan k1 k2 p1 p2; 5; 8).
std::string WriteOpenCv(const std::string& name, const Rig& r, int n_dist, bool m_naming = false,
                        bool with_size = true) {
  const std::string path = TempPath(name);
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  for (int i = 0; i < 2; ++i) {
    const PinholeCamera& c = i == 0 ? r.left : r.right;
    const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0);
    const bool equi = c.model == DistortionModel::kEquidistant;
    const double all[8] = {c.k1, c.k2, equi ? c.k3 : c.p1, equi ? c.k4 : c.p2, c.k3, c.k4, c.k5, c.k6};
    cv::Mat D(1, n_dist, CV_64F);
    for (int k = 0; k < n_dist; ++k) D.at<double>(0, k) = all[k];
    fs << (m_naming ? (i == 0 ? "M1" : "M2") : (i == 0 ? "K1" : "K2")) << K;
    fs << (i == 0 ? "D1" : "D2") << D;
  }
  const Mat3 R = r.T_right_left.rotation().Matrix();
  const Vec3 t = r.T_right_left.translation();
  cv::Mat Rm(3, 3, CV_64F), Tm(3, 1, CV_64F);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) Rm.at<double>(a, b) = R(a, b);
    Tm.at<double>(a, 0) = t(a);
  }
  fs << "R" << Rm << "T" << Tm;
  if (with_size) fs << "image_size" << cv::Size(r.left.width, r.left.height);
  fs.release();
  return path;
}

struct Residuals {
  int corners = 0;
  double max_err = 0.0;      // |rectified - ideal| over uL, vL, uR, vR [px]
  double max_row_diff = 0.0;  // |vL - vR| [px]
};

// Checkerboard corners (9 x 6, 60 mm squares) in five poses in front of the rig, some far
// off-axis; each corner seen by both raw cameras is rectified with `loaded`'s rectification
// and compared with the ideal rectified pinhole projection of the true corner.
Residuals CheckCheckerboard(const Rig& truth, const StereoCalibration& loaded) {
  swba::frontend::StereoRectification rect;
  const Status st = swba::frontend::ComputeStereoRectification(loaded, &rect);
  REQUIRE_OK(st);
  const swba::StereoPinhole& m = rect.model;
  const Vec3 rotations[5] = {{0.0, 0.0, 0.0}, {0.3, -0.4, 0.1}, {-0.2, 0.6, 0.0}, {0.5, 0.2, -0.3},
                             {-0.1, -0.7, 0.2}};
  const Vec3 origins[5] = {{-0.24, -0.15, 1.2}, {0.3, 0.1, 0.9}, {-0.9, -0.2, 0.8}, {0.1, -0.6, 1.0},
                           {0.6, 0.3, 0.7}};
  Residuals out;
  for (int pose = 0; pose < 5; ++pose) {
    const SE3 T_cam_board(SO3::Exp(rotations[pose]), origins[pose]);
    for (int row = 0; row < 6; ++row) {
      for (int col = 0; col < 9; ++col) {
        const Vec3 X = T_cam_board * Vec3(0.06 * col, 0.06 * row, 0.0);
        const Vec3 X_right = truth.T_right_left * X;
        const Vec2 raw_l = ProjectReference(truth.left, X);
        const Vec2 raw_r = ProjectReference(truth.right, X_right);
        const bool seen = raw_l.x() >= 0 && raw_l.y() >= 0 && raw_l.x() <= truth.left.width - 1 &&
                          raw_l.y() <= truth.left.height - 1 && raw_r.x() >= 0 && raw_r.y() >= 0 &&
                          raw_r.x() <= truth.right.width - 1 && raw_r.y() <= truth.right.height - 1;
        if (!seen) continue;
        double uL = 0, vL = 0, uR = 0, vR = 0;
        REQUIRE_OK(swba::frontend::RawToRectified(m, rect.R_rect_left, loaded.left, raw_l.x(), raw_l.y(), &uL, &vL));
        REQUIRE_OK(swba::frontend::RawToRectified(m, rect.R_rect_right, loaded.right, raw_r.x(), raw_r.y(), &uR, &vR));
        // The ideal: the true corner in the rectified left frame through the rectified pinhole.
        Vec3 ideal;
        REQUIRE_OK(m.Project(rect.R_rect_left * X, &ideal));
        const double e[4] = {uL - ideal.x(), vL - ideal.y(), uR - ideal.z(), vR - ideal.y()};
        for (double v : e) out.max_err = std::max(out.max_err, std::fabs(v));
        out.max_row_diff = std::max(out.max_row_diff, std::fabs(vL - vR));
        ++out.corners;
      }
    }
  }
  return out;
}

void Print(const char* what, const Residuals& r) {
  std::printf("calibration import %-20s %3d corners, max |rectified - ideal| %.2e px, max |vL - vR| %.2e px\n",
              what, r.corners, r.max_err, r.max_row_diff);
}

StereoCalibration LoadKalibr(const std::string& text) {
  auto scratch = std::make_unique<swba::app::ConfigTree>();
  swba::app::ConfigError err;
  StereoCalibration c;
  const Status s = swba::app::LoadKalibrCamchain(WriteText("camchain.yaml", text).c_str(), scratch.get(), &c, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  return c;
}

}  // namespace

TEST_CASE("fisheye pair: Kalibr pinhole-equi and EuRoC equidistant files rectify to < 0.1 px") {
  const Rig truth = FisheyeRig();
  // Kalibr camchain.yaml.
  const StereoCalibration k = LoadKalibr(KalibrCamchain(truth));
  REQUIRE(k.left.model == DistortionModel::kEquidistant);
  CHECK(k.left.k3 == truth.left.k3);
  CHECK(k.right.k4 == truth.right.k4);
  const Residuals rk = CheckCheckerboard(truth, k);
  Print("kalibr pinhole-equi", rk);
  INFO("kalibr: " << rk.corners << " corners, max error " << rk.max_err << " px, rows " << rk.max_row_diff);
  CHECK(rk.corners >= 150);
  CHECK(rk.max_err < 0.1);
  CHECK(rk.max_row_diff < 0.1);

  // The same rig as a pair of EuRoC sensor.yaml files: the extrinsic from the two T_BS.
  const SE3 T_BS_left(SO3::Exp(Vec3(1.2, -1.1, 1.3)), Vec3(-0.02, -0.06, 0.01));
  const SE3 T_BS_right = T_BS_left * truth.T_right_left.Inverse();
  StereoCalibration e;
  REQUIRE_OK(swba::LoadEurocStereoCalibration(WriteText("cam0.yaml", EurocSensorYaml(truth.left, T_BS_left)).c_str(),
                                              WriteText("cam1.yaml", EurocSensorYaml(truth.right, T_BS_right)).c_str(),
                                              &e));
  REQUIRE(e.right.model == DistortionModel::kEquidistant);
  CHECK((e.T_right_left.Matrix() - truth.T_right_left.Matrix()).norm() < 1e-9);
  const Residuals re = CheckCheckerboard(truth, e);
  Print("euroc equidistant", re);
  CHECK(re.corners == rk.corners);
  CHECK(re.max_err < 0.1);
  CHECK(re.max_row_diff < 0.1);

  // The rectified pinhole of a fisheye is widened to the 100-degree field, not its raw f.
  swba::frontend::StereoRectification rect;
  REQUIRE_OK(swba::frontend::ComputeStereoRectification(k, &rect));
  const double fov = 2.0 * std::atan(0.5 * 848 / rect.model.fx) * 180.0 / std::acos(-1.0);
  CHECK(fov == Approx(swba::frontend::kMaxRectifiedFovDeg).margin(1e-6));
  CHECK(rect.model.fx > truth.left.fx);

  // The same file read as radtan is a different camera: the check sees it.
  StereoCalibration wrong = k;
  wrong.left.model = wrong.right.model = DistortionModel::kRadTan;
  wrong.left.k3 = wrong.left.k4 = wrong.right.k3 = wrong.right.k4 = 0.0;
  CHECK(CheckCheckerboard(truth, wrong).max_err > 1.0);
}

TEST_CASE("OpenCV stereoCalibrate files (4, 5, 8 coefficients, fisheye) rectify to < 0.1 px") {
  struct Case {
    const char* name;
    Rig rig;
    int n_dist;
    OpenCvModel model;
    bool m_naming;
  };
  Rig four = OpenCvRig(false);
  four.left.k3 = four.right.k3 = 0.0;
  const Case cases[] = {
      {"radtan4", four, 4, OpenCvModel::kRadTan, false},
      {"radtan5", OpenCvRig(false), 5, OpenCvModel::kRadTan, true},
      {"rational8", OpenCvRig(true), 8, OpenCvModel::kRadTan, false},
      {"fisheye", FisheyeRig(), 4, OpenCvModel::kFisheye, false},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    StereoCalibration loaded;
    const std::string path = WriteOpenCv(std::string(c.name) + ".yaml", c.rig, c.n_dist, c.m_naming);
    REQUIRE_OK(swba::LoadOpenCvStereoCalibration(path.c_str(), c.model, 0, 0, &loaded));
    CHECK(loaded.source == StereoCalibration::Source::kOpenCv);
    CHECK(loaded.left.width == c.rig.left.width);
    CHECK((loaded.T_right_left.Matrix() - c.rig.T_right_left.Matrix()).norm() < 1e-12);
    const Residuals r = CheckCheckerboard(c.rig, loaded);
    Print(c.name, r);
    INFO(r.corners << " corners, max error " << r.max_err << " px, rows " << r.max_row_diff);
    CHECK(r.corners >= 100);
    CHECK(r.max_err < 0.1);
    CHECK(r.max_row_diff < 0.1);
    // OpenCV's R, T taken the other way round (right -> left) breaks the rows.
    StereoCalibration flipped = loaded;
    flipped.T_right_left = loaded.T_right_left.Inverse();
    CHECK(CheckCheckerboard(c.rig, flipped).max_err > 1.0);
  }
}

TEST_CASE("config: calibration.source opencv / opencv_fisheye reach the OpenCV reader") {
  const Rig rig = FisheyeRig();
  swba::app::AppConfig config;
  config.width = 848;
  config.height = 800;
  config.calibration.source = swba::app::CalibrationSource::kOpenCvFisheye;
  const std::string path = WriteOpenCv("config_fisheye.yaml", rig, 4, false, false);
  std::snprintf(config.calibration.file, sizeof(config.calibration.file), "%s", path.c_str());
  auto scratch = std::make_unique<swba::app::ConfigTree>();
  swba::app::ConfigError err;
  REQUIRE_OK(swba::app::ResolveCalibration(&config, scratch.get(), &err));
  CHECK(config.calibration.inline_calibration.left.model == DistortionModel::kEquidistant);
  CHECK(config.calibration.inline_calibration.left.width == 848);
  CHECK(config.calibration.inline_calibration.rate_hz == config.fps);
  // The same file as the radtan family: 4 coefficients read as k1 k2 p1 p2 still load,
  // but a camera size the file does not match is refused with calibration.file.
  config.calibration.source = swba::app::CalibrationSource::kOpenCv;
  config.width = 752;
  config.height = 480;
  const std::string sized = WriteOpenCv("config_sized.yaml", rig, 4);
  std::snprintf(config.calibration.file, sizeof(config.calibration.file), "%s", sized.c_str());
  const Status s = swba::app::ResolveCalibration(&config, scratch.get(), &err);
  CHECK(s.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(s.key()) == "calibration.file");
  CHECK(std::string(err.text).find("image_size") != std::string::npos);
  auto tree = std::make_unique<swba::app::ConfigTree>();
  REQUIRE_OK(tree->LoadFromString("%YAML:1.0\ncalibration:\n  source: opencv_fisheye\n"));
  swba::app::AppConfig parsed;
  REQUIRE_OK(swba::app::ParseConfig(*tree, &parsed, &err));
  CHECK(parsed.calibration.source == swba::app::CalibrationSource::kOpenCvFisheye);
}

TEST_CASE("bad OpenCV calibration files name the key, output untouched") {
  const Rig rig = OpenCvRig(false);
  const std::string good = swba::test::ReadFile(WriteOpenCv("good.yaml", rig, 5));
  REQUIRE(good.find("!!opencv-matrix") != std::string::npos);
  StereoCalibration c;
  c.rate_hz = 123.0;  // sentinel
  auto load = [&](const std::string& name, const std::string& text, OpenCvModel model = OpenCvModel::kRadTan,
                  int w = 0, int h = 0) {
    return swba::LoadOpenCvStereoCalibration(WriteText(name, text).c_str(), model, w, h, &c);
  };
  auto key_of = [](const Status& s) { return std::string(s.key() ? s.key() : ""); };
  auto replace = [](std::string s, const std::string& from, const std::string& to) {
    const auto pos = s.find(from);
    REQUIRE(pos != std::string::npos);
    return s.replace(pos, from.size(), to);
  };

  Status st = load("nok2.yaml", replace(good, "K2:", "K3:"));
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(key_of(st) == "K2");
  // 12 and 14 coefficients (thin prism, tilted): refused as unsupported.
  Rig r12 = rig;
  const std::string p12 = WriteOpenCv("d12.yaml", r12, 5);
  std::string t12 = swba::test::ReadFile(p12);
  t12 = replace(t12, "cols: 5", "cols: 12");
  const auto d1 = t12.find("D1:");
  const auto data = t12.find("data: [", d1) + 7;
  t12.insert(data, "0., 0., 0., 0., 0., 0., 0., ");
  st = load("d12b.yaml", t12);
  CHECK(st.code() == StatusCode::kNotSupported);
  CHECK(key_of(st) == "D1");
  // A 6-element D is no OpenCV model.
  st = load("d6.yaml", replace(replace(good, "cols: 5", "cols: 6"), "data: [ -2.8999", "data: [ 0., -2.8999"));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "D1");
  // Fisheye needs exactly 4.
  st = load("fish5.yaml", good, OpenCvModel::kFisheye);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "D1");
  // Skew.
  {
    Rig skew = rig;
    const std::string p = WriteOpenCv("skew0.yaml", skew, 5);
    cv::FileStorage fs(p, cv::FileStorage::READ);
    cv::Mat K1, D1, K2, D2, R, T;
    fs["K1"] >> K1;
    fs["D1"] >> D1;
    fs["K2"] >> K2;
    fs["D2"] >> D2;
    fs["R"] >> R;
    fs["T"] >> T;
    fs.release();
    K1.at<double>(0, 1) = 0.7;
    const std::string q = TempPath("skew.yaml");
    cv::FileStorage out(q, cv::FileStorage::WRITE);
    out << "K1" << K1 << "D1" << D1 << "K2" << K2 << "D2" << D2 << "R" << R << "T" << T
        << "image_size" << cv::Size(1280, 720);
    out.release();
    st = swba::LoadOpenCvStereoCalibration(q.c_str(), OpenCvModel::kRadTan, 0, 0, &c);
    CHECK(st.code() == StatusCode::kNotSupported);
    CHECK(key_of(st) == "K1");
    CHECK(st.index() == 1);
  }
  // T in millimetres.
  Rig mm = rig;
  mm.T_right_left = SE3(rig.T_right_left.rotation(), 1000.0 * rig.T_right_left.translation());
  st = swba::LoadOpenCvStereoCalibration(WriteOpenCv("mm.yaml", mm, 5).c_str(), OpenCvModel::kRadTan, 0, 0, &c);
  CHECK(st.code() == StatusCode::kOutOfRange);
  CHECK(key_of(st) == "T");
  // R not a rotation, a float type cv does not write here, NaN, negative focal length.
  st = load("rot.yaml", replace(good, "data: [ 9.9996600021816606e-01", "data: [ 3."));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "R");
  st = load("dt.yaml", replace(good, "dt: d", "dt: u"));
  CHECK(st.code() == StatusCode::kNotSupported);
  CHECK(key_of(st) == "K1");
  st = load("nan.yaml", replace(good, "9.1020000000000005e+02", ".nan"));
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "K1");
  CHECK(st.index() == 0);
  st = load("negf.yaml", replace(good, "9.0570000000000005e+02", "-9.0570000000000005e+02"));
  CHECK(st.code() == StatusCode::kOutOfRange);
  CHECK(key_of(st) == "K2");
  CHECK(st.index() == 0);
  // Size: missing everywhere, or different from the cameras'.
  const std::string nosize = swba::test::ReadFile(WriteOpenCv("nosize.yaml", rig, 5, false, false));
  st = load("nosize2.yaml", nosize);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(key_of(st) == "image_size");
  REQUIRE_OK(load("nosize3.yaml", nosize, OpenCvModel::kRadTan, 1280, 720));
  c.rate_hz = 123.0;
  st = load("size.yaml", good, OpenCvModel::kRadTan, 752, 480);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(key_of(st) == "image_size");
  // Truncated, not YAML, empty, missing file.
  st = load("trunc.yaml", good.substr(0, good.find("K2:") + 30));
  CHECK_FALSE(st.ok());
  st = load("garbage.yaml", "%YAML:1.0\n: : [[[ {{\n");
  CHECK(st.code() == StatusCode::kParseError);
  CHECK(st.line() == 2);
  st = load("empty.yaml", "");
  CHECK_FALSE(st.ok());
  st = swba::LoadOpenCvStereoCalibration("/nonexistent/stereo.yaml", OpenCvModel::kRadTan, 0, 0, &c);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(c.rate_hz == 123.0);
}

TEST_CASE("bad fisheye Kalibr and EuRoC files name the key") {
  const Rig rig = FisheyeRig();
  const std::string chain = KalibrCamchain(rig);
  auto scratch = std::make_unique<swba::app::ConfigTree>();
  struct Case {
    const char* from;
    const char* to;
    const char* key;
  };
  const Case cases[] = {
      {"distortion_model: equidistant", "distortion_model: fov", "cam0.distortion_model"},
      {"camera_model: pinhole", "camera_model: eucm", "cam0.camera_model"},
      {"-0.0385, 0.0064999999999999997]", "-0.0385]", "cam0.distortion_coeffs"},
  };
  for (const Case& k : cases) {
    std::string text = chain;
    const auto at = text.find(k.from);
    REQUIRE(at != std::string::npos);
    text.replace(at, std::strlen(k.from), k.to);
    StereoCalibration c;
    swba::app::ConfigError err;
    const Status s = swba::app::LoadKalibrCamchain(WriteText("bad_chain.yaml", text).c_str(), scratch.get(), &c, &err);
    INFO(k.to << " -> " << err.text);
    REQUIRE_FALSE(s.ok());
    CHECK(std::string(s.key() ? s.key() : "") == k.key);
  }
  const SE3 I;
  const std::string cam1 = WriteText("e1.yaml", EurocSensorYaml(rig.right, rig.T_right_left.Inverse()));
  std::string cam0 = EurocSensorYaml(rig.left, I);
  cam0.replace(cam0.find("equidistant"), 11, "fov");
  StereoCalibration c;
  Status s = swba::LoadEurocStereoCalibration(WriteText("e0.yaml", cam0).c_str(), cam1.c_str(), &c);
  CHECK(s.code() == StatusCode::kNotSupported);
  CHECK(std::string(s.key()) == "distortion_model");
  cam0 = EurocSensorYaml(rig.left, I);
  cam0.replace(cam0.find("-0.0047999999999999996"), 22, ".nan");
  s = swba::LoadEurocStereoCalibration(WriteText("e0n.yaml", cam0).c_str(), cam1.c_str(), &c);
  CHECK(s.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(s.key()) == "distortion_coefficients");
}

TEST_CASE("fisheye remap tables: built at Init, raw pixels behind the whole image, no allocation after") {
  const Rig truth = FisheyeRig();
  const StereoCalibration k = LoadKalibr(KalibrCamchain(truth));
  swba::frontend::StereoRectification rect;
  REQUIRE_OK(swba::frontend::ComputeStereoRectification(k, &rect));
  swba::frontend::RemapTable left, right;
  REQUIRE_OK(left.Init(rect.model, rect.R_rect_left, k.left));
  REQUIRE_OK(right.Init(rect.model, rect.R_rect_right, k.right));
  const int w = rect.model.width, h = rect.model.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::size_t valid_left = 0, valid_right = 0;
  for (std::size_t i = 0; i < n; ++i) {
    valid_left += left.valid()[i];
    valid_right += right.valid()[i];
  }
  // At 100 degrees the rectified field lies inside the fisheye's: only the rotation between
  // raw and rectified frames can push a border pixel out.
  INFO("valid " << valid_left << " / " << valid_right << " of " << n);
  CHECK(static_cast<double>(valid_left) > 0.99 * static_cast<double>(n));
  CHECK(static_cast<double>(valid_right) > 0.99 * static_cast<double>(n));
  // A smooth raw image f(x, y) = 20 + 0.15 x + 0.1 y is reproduced at the mapped raw point.
  std::vector<std::uint8_t> raw(n), out(n);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      raw[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(std::lround(20 + 0.15 * x + 0.1 * y));
    }
  }
  swba::alloc_guard::NoAllocScope scope;
  left.Apply(swba::ImageView{raw.data(), w, h, w}, swba::MutableImageView{out.data(), w, h, w});
  REQUIRE_NO_ALLOCATIONS(scope);
  double worst = 0.0;
  for (int v = 5; v < h; v += 31) {
    for (int u = 5; u < w; u += 37) {
      const std::size_t i = static_cast<std::size_t>(v * w + u);
      if (!left.valid()[i]) continue;
      double xs = 0.0, ys = 0.0;
      REQUIRE(swba::frontend::RectifiedToRaw(rect.model, rect.R_rect_left, k.left, u, v, &xs, &ys));
      worst = std::max(worst, std::fabs(out[i] - (20 + 0.15 * xs + 0.1 * ys)));
    }
  }
  CHECK(worst <= 1.0);
}
