#include "estimator/camera/calibration.hpp"

#include "estimator/camera/calibration_yaml.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace swba {

StereoPinhole StereoCalibration::Rectified() const noexcept {
  SWBA_ASSERT_MSG(rectified, "Rectified() on raw images: rectify in the front-end first");
  StereoPinhole m;
  m.fx = left.fx;
  m.fy = left.fy;
  m.cx = left.cx;
  m.cy = left.cy;
  m.baseline = Baseline();
  m.width = left.width;
  m.height = left.height;
  return m;
}

Status StereoCalibration::Validate() const noexcept {
  SWBA_RETURN_IF_ERROR(left.Validate());
  SWBA_RETURN_IF_ERROR(right.Validate());
  if (left.width != right.width || left.height != right.height) {
    return Status(StatusCode::kInvalidArgument, "left and right image sizes differ", "resolution");
  }
  const double b = Baseline();
  if (!std::isfinite(b) || !(b > 1e-3) || b > 10.0) {
    return Status(StatusCode::kOutOfRange, "stereo baseline must be in (0.001, 10] m",
                  "T_right_left");
  }
  if (!(rate_hz >= 0.0) || rate_hz > 1000.0) {
    return Status(StatusCode::kOutOfRange, "must be in [0, 1000] Hz", "rate_hz");
  }
  return Status::Ok();
}

// ---- KITTI calib.txt --------------------------------------------------------------

namespace {

constexpr int kMaxLine = 2048;

// Parses up to `max` doubles from s. Returns the count, or -1 on a malformed token.
int ParseNumbers(const char* s, double* out, int max) noexcept {
  int n = 0;
  while (true) {
    while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') ++s;
    if (*s == '\0') return n;
    if (n == max) return max + 1;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || errno == ERANGE) return -1;
    if (*end != '\0' && *end != ' ' && *end != '\t' && *end != '\r' && *end != '\n') return -1;
    out[n++] = v;
    s = end;
  }
}

}  // namespace

Status LoadKittiCalibration(const char* path, int width, int height,
                            StereoCalibration* out) noexcept {
  std::FILE* f = std::fopen(path, "r");
  if (f == nullptr) return Status(StatusCode::kNotFound, "cannot open the calibration file", "calib.txt");
  double P[2][12];
  bool have[2] = {false, false};
  int unlabelled = 0;
  char line[kMaxLine];
  int line_no = 0;
  Status st;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    ++line_no;
    const std::size_t len = std::strlen(line);
    if (len == sizeof(line) - 1 && line[len - 1] != '\n') {
      st = Status(StatusCode::kParseError, "line too long", "calib.txt", Status::kNone, line_no);
      break;
    }
    const char* s = line;
    while (*s == ' ' || *s == '\t') ++s;
    if (*s == '\0' || *s == '\n' || *s == '\r' || *s == '#') continue;
    int which = -1;  // 0: P0, 1: P1, 2: another labelled row (P2, P3, Tr, ...), ignored
    const char* colon = std::strchr(s, ':');
    if (colon != nullptr) {
      if (colon - s == 2 && s[0] == 'P' && (s[1] == '0' || s[1] == '1')) {
        which = s[1] - '0';
      } else {
        which = 2;
      }
      s = colon + 1;
    } else {
      which = unlabelled < 2 ? unlabelled : 2;
      ++unlabelled;
    }
    double v[12];
    const int n = ParseNumbers(s, v, 12);
    if (n < 0) {
      st = Status(StatusCode::kParseError, "not a number", "calib.txt", Status::kNone, line_no);
      break;
    }
    if (which == 2) continue;
    if (n != 12) {
      st = Status(StatusCode::kParseError, "a projection row needs exactly 12 numbers",
                  which == 0 ? "P0" : "P1", n, line_no);
      break;
    }
    for (int i = 0; i < 12; ++i) {
      if (!std::isfinite(v[i])) {
        st = Status(StatusCode::kInvalidArgument, "must be finite", which == 0 ? "P0" : "P1", i,
                    line_no);
        break;
      }
      P[which][i] = v[i];
    }
    if (!st.ok()) break;
    have[which] = true;
  }
  const bool read_error = std::ferror(f) != 0;
  std::fclose(f);
  if (!st.ok()) return st;
  if (read_error) return Status(StatusCode::kIoError, "read failed", "calib.txt");
  if (!have[0]) return Status(StatusCode::kNotFound, "missing row", "P0");
  if (!have[1]) return Status(StatusCode::kNotFound, "missing row", "P1");

  // P = K [R | t] with R = I for rectified KITTI; P0 has t = 0, P1 has t = (-b, 0, 0).
  const double* p0 = P[0];
  const double* p1 = P[1];
  if (!(p0[0] > 0.0)) return Status(StatusCode::kOutOfRange, "focal length must be > 0", "P0", 0);
  if (!(p0[5] > 0.0)) return Status(StatusCode::kOutOfRange, "focal length must be > 0", "P0", 5);
  const int same[5] = {0, 2, 5, 6, 10};
  for (int i : same) {
    if (std::fabs(p0[i] - p1[i]) > 1e-6 * (1.0 + std::fabs(p0[i]))) {
      return Status(StatusCode::kInvalidArgument, "P1 intrinsics differ from P0 (not rectified)",
                    "P1", i);
    }
  }
  const double baseline = -p1[3] / p1[0];
  if (!(baseline > 0.0)) {
    return Status(StatusCode::kOutOfRange, "P1[3] must be -fx * baseline with baseline > 0", "P1", 3);
  }

  StereoCalibration c;
  c.source = StereoCalibration::Source::kKitti;
  c.rectified = true;
  PinholeCamera cam;
  cam.fx = p0[0];
  cam.fy = p0[5];
  cam.cx = p0[2];
  cam.cy = p0[6];
  // Without the image size it is taken as twice the principal point: only when an int holds
  // it (a finite 1e300 was cast to int: undefined behaviour, tests/fuzz/regressions/kitti_calib).
  if ((width <= 0 && !(cam.cx > 0.0 && cam.cx <= 8192.0)) || (height <= 0 && !(cam.cy > 0.0 && cam.cy <= 8192.0))) {
    return Status(StatusCode::kOutOfRange, "principal point must be in (0, 8192] px when the image size is not given",
                  "P0", width <= 0 && !(cam.cx > 0.0 && cam.cx <= 8192.0) ? 2 : 6);
  }
  cam.width = width > 0 ? width : static_cast<int>(std::ceil(2.0 * cam.cx));
  cam.height = height > 0 ? height : static_cast<int>(std::ceil(2.0 * cam.cy));
  c.left = cam;
  c.right = cam;
  c.T_right_left = SE3(SO3(), Vec3(-baseline, 0.0, 0.0));
  if (width > 0 && height > 0) SWBA_RETURN_IF_ERROR(c.Validate());
  *out = c;
  return Status::Ok();
}

// ---- EuRoC sensor.yaml ------------------------------------------------------------

// The YAML itself is read in calibration_yaml.cpp, the one translation unit built with
// exceptions: cv::FileStorage throws on malformed YAML and that file turns it into a Status.


namespace {

Status CameraFromYaml(const EurocCameraYaml& y, PinholeCamera* cam, SE3* T_BS) noexcept {
  cam->fx = y.intrinsics[0];
  cam->fy = y.intrinsics[1];
  cam->cx = y.intrinsics[2];
  cam->cy = y.intrinsics[3];
  cam->k1 = y.distortion[0];
  cam->k2 = y.distortion[1];
  if (y.equidistant) {
    cam->model = DistortionModel::kEquidistant;
    cam->k3 = y.distortion[2];
    cam->k4 = y.distortion[3];
  } else {
    cam->p1 = y.distortion[2];
    cam->p2 = y.distortion[3];
  }
  cam->width = y.resolution[0];
  cam->height = y.resolution[1];
  SWBA_RETURN_IF_ERROR(cam->Validate());
  Mat4 m;
  for (int r = 0; r < 4; ++r) {
    for (int k = 0; k < 4; ++k) m(r, k) = y.T_BS[4 * r + k];
  }
  const Mat3 R = m.block<3, 3>(0, 0);
  if ((R * R.transpose() - Mat3::Identity()).norm() > 1e-3 || R.determinant() < 0.0) {
    return Status(StatusCode::kInvalidArgument, "rotation block is not a rotation", "T_BS");
  }
  if (std::fabs(m(3, 0)) + std::fabs(m(3, 1)) + std::fabs(m(3, 2)) + std::fabs(m(3, 3) - 1.0) >
      1e-9) {
    return Status(StatusCode::kInvalidArgument, "last row must be [0 0 0 1]", "T_BS", 12);
  }
  *T_BS = SE3::FromMatrix(m);
  return Status::Ok();
}

// A pair that is already rectified (a recording of rectified images, e.g. swba_record on
// the simulated rig): no distortion, the same intrinsics and size on both sides, parallel
// axes and the right camera on the left camera's +x axis. Re-rectifying such a pair would
// only resample it (the principal point moves to the image centre).
bool IsRectifiedPair(const StereoCalibration& c) noexcept {
  const auto none = [](const PinholeCamera& k) {
    return k.model == DistortionModel::kRadTan && k.k1 == 0.0 && k.k2 == 0.0 && k.p1 == 0.0 && k.p2 == 0.0 &&
           k.k3 == 0.0 && k.k4 == 0.0 && k.k5 == 0.0 && k.k6 == 0.0;
  };
  const PinholeCamera& l = c.left;
  const PinholeCamera& r = c.right;
  const bool undistorted = none(l) && none(r);
  const bool same = l.fx == r.fx && l.fy == r.fy && l.cx == r.cx && l.cy == r.cy && l.width == r.width &&
                    l.height == r.height;
  const Mat3 R = c.T_right_left.rotation().Matrix();
  const Vec3& t = c.T_right_left.translation();
  const double b = t.norm();
  return undistorted && same && (R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12 && b > 0.0 &&
         t.x() < 0.0 && std::fabs(t.y()) < 1e-12 * b && std::fabs(t.z()) < 1e-12 * b;
}

}  // namespace

Status LoadEurocStereoCalibration(const char* cam0_yaml, const char* cam1_yaml,
                                  StereoCalibration* out) noexcept {
  EurocCameraYaml y0, y1;
  SWBA_RETURN_IF_ERROR(ReadEurocCameraYaml(cam0_yaml, &y0));
  SWBA_RETURN_IF_ERROR(ReadEurocCameraYaml(cam1_yaml, &y1));
  StereoCalibration c;
  c.source = StereoCalibration::Source::kEuroc;
  SWBA_RETURN_IF_ERROR(CameraFromYaml(y0, &c.left, &c.T_body_left));
  SWBA_RETURN_IF_ERROR(CameraFromYaml(y1, &c.right, &c.T_body_right));
  // p_right = T_BS_right^-1 * T_BS_left * p_left
  c.T_right_left = c.T_body_right.Inverse() * c.T_body_left;
  c.rate_hz = y0.rate_hz;
  c.rectified = IsRectifiedPair(c);
  SWBA_RETURN_IF_ERROR(c.Validate());
  *out = c;
  return Status::Ok();
}

// ---- OpenCV stereoCalibrate YAML ---------------------------------------------------

namespace {

// One camera of an OpenCV file: K must be [fx 0 cx; 0 fy cy; 0 0 1], D the model's
// coefficients in OpenCV's order (which is PinholeCamera's). Errors name K1/D1 or K2/D2.
Status CameraFromOpenCv(const OpenCvStereoYaml& y, int i, OpenCvModel model, int width, int height,
                        PinholeCamera* cam) noexcept {
  const char* k_key = i == 0 ? "K1" : "K2";
  const char* d_key = i == 0 ? "D1" : "D2";
  const double* K = y.K[i];
  if (std::fabs(K[1]) > 1e-9 * (1.0 + std::fabs(K[0]))) {
    return Status(StatusCode::kNotSupported, "a skewed camera matrix (K[0][1] != 0) is not supported", k_key, 1);
  }
  const int zero[3] = {3, 6, 7};
  for (int z : zero) {
    if (K[z] != 0.0) return Status(StatusCode::kInvalidArgument, "must be [fx 0 cx; 0 fy cy; 0 0 1]", k_key, z);
  }
  if (K[8] != 1.0) return Status(StatusCode::kInvalidArgument, "must be [fx 0 cx; 0 fy cy; 0 0 1]", k_key, 8);
  const int n = y.n_dist[i];
  if (model == OpenCvModel::kFisheye) {
    if (n != 4) {
      return Status(StatusCode::kInvalidArgument, "cv::fisheye has exactly 4 coefficients k1..k4", d_key, n);
    }
  } else if (n == 12 || n == 14) {
    return Status(StatusCode::kNotSupported,
                  "the thin-prism (12) and tilted (14) models are not supported: calibrate with 4, 5 or 8 "
                  "coefficients",
                  d_key, n);
  }
  PinholeCamera c;
  c.fx = K[0];
  c.fy = K[4];
  c.cx = K[2];
  c.cy = K[5];
  const double* D = y.D[i];
  c.k1 = D[0];
  c.k2 = D[1];
  if (model == OpenCvModel::kFisheye) {
    c.model = DistortionModel::kEquidistant;
    c.k3 = D[2];
    c.k4 = D[3];
  } else {
    c.p1 = D[2];
    c.p2 = D[3];
    c.k3 = D[4];
    c.k4 = D[5];
    c.k5 = D[6];
    c.k6 = D[7];
  }
  c.width = width;
  c.height = height;
  const Status v = c.Validate();
  if (!v.ok()) {
    if (v.key() != nullptr && std::strcmp(v.key(), "intrinsics") == 0) {
      static const int kIndex[4] = {0, 4, 2, 5};  // fx fy cx cy in K, row-major
      return v.WithKey(k_key, v.index() >= 0 && v.index() < 4 ? kIndex[v.index()] : Status::kNone);
    }
    if (v.key() != nullptr && std::strcmp(v.key(), "distortion_coefficients") == 0) {
      return v.WithKey(d_key, v.index());
    }
    return v;
  }
  *cam = c;
  return Status::Ok();
}

}  // namespace

Status LoadOpenCvStereoCalibration(const char* path, OpenCvModel model, int width, int height,
                                   StereoCalibration* out) noexcept {
  OpenCvStereoYaml y;
  SWBA_RETURN_IF_ERROR(ReadOpenCvStereoYaml(path, &y));
  if (y.size[0] > 0) {
    if (width > 0 && height > 0 && (y.size[0] != width || y.size[1] != height)) {
      return Status(StatusCode::kInvalidArgument, "the file's image size differs from the cameras' size",
                    "image_size");
    }
    width = y.size[0];
    height = y.size[1];
  }
  if (width <= 0 || height <= 0) {
    return Status(StatusCode::kNotFound, "the file has no image size (image_size or image_width/image_height)",
                  "image_size");
  }
  StereoCalibration c;
  c.source = StereoCalibration::Source::kOpenCv;
  c.rectified = false;
  SWBA_RETURN_IF_ERROR(CameraFromOpenCv(y, 0, model, width, height, &c.left));
  SWBA_RETURN_IF_ERROR(CameraFromOpenCv(y, 1, model, width, height, &c.right));
  Mat3 R;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R(r, k) = y.R[3 * r + k];
  }
  if ((R * R.transpose() - Mat3::Identity()).norm() > 1e-3 || R.determinant() < 0.0) {
    return Status(StatusCode::kInvalidArgument, "not a rotation matrix", "R");
  }
  const Vec3 t(y.T[0], y.T[1], y.T[2]);
  // stereoCalibrate's T is in the units the target's square size was given in.
  if (t.norm() > 10.0) {
    return Status(StatusCode::kOutOfRange,
                  "|T| > 10: T must be in metres (was the target's square size given in mm?)", "T");
  }
  // OpenCV's R, T map camera-1 (left) coordinates into camera 2 (right): p2 = R p1 + T.
  c.T_right_left = SE3(SO3::FromMatrix(R), t);
  SWBA_RETURN_IF_ERROR(c.Validate());
  *out = c;
  return Status::Ok();
}

}  // namespace swba
