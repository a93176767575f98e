// The exception boundary around cv::FileStorage (see calibration.cpp).
//
// OpenCV reports malformed YAML by throwing cv::Exception. The product is built
// without exceptions, so this one file is compiled with -fexceptions; nothing but
// OpenCV calls happen inside its try blocks and nothing escapes them.
#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include "common/yaml_guard.hpp"
#include "estimator/camera/calibration_yaml.hpp"

namespace swba {



namespace {

Status ReadRealSeq(const cv::FileNode& node, const char* key, int n, double* out) {
  if (node.empty() || node.isNone()) return Status(StatusCode::kNotFound, "missing key", key);
  if (!node.isSeq()) return Status(StatusCode::kParseError, "must be a sequence", key);
  if (static_cast<int>(node.size()) != n) {
    return Status(StatusCode::kInvalidArgument, "wrong number of elements", key,
                  static_cast<int>(node.size()));
  }
  for (int i = 0; i < n; ++i) {
    const cv::FileNode e = node[i];
    if (!e.isReal() && !e.isInt()) return Status(StatusCode::kParseError, "not a number", key, i);
    const double v = e.real();
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "must be finite", key, i);
    out[i] = v;
  }
  return Status::Ok();
}

// Opens `path` for cv::FileStorage after the text passed the guard (common/yaml_guard.hpp).
// `file_key` names the file in the errors.
Status OpenGuarded(const char* path, const char* file_key, cv::FileStorage* fs) {
  std::FILE* probe = std::fopen(path, "r");
  if (probe == nullptr) return Status(StatusCode::kNotFound, "cannot open the file", file_key);
  std::string text(kMaxYamlBytes + 1, '\0');
  const std::size_t n = std::fread(&text[0], 1, text.size(), probe);
  std::fclose(probe);
  const Status guard = CheckYamlForOpenCv(text.data(), n);
  if (!guard.ok()) return guard.WithKey(file_key);
  if (!fs->open(path, cv::FileStorage::READ) || !fs->isOpened()) {
    return Status(StatusCode::kParseError, "not a readable YAML file", file_key);
  }
  return Status::Ok();
}

Status ReadAll(const char* path, EurocCameraYaml* out) {
  cv::FileStorage fs;
  SWBA_RETURN_IF_ERROR(OpenGuarded(path, "sensor.yaml", &fs));
  // Keys are read in the order EuRoC files list them, so the first problem in the
  // file is the one reported.
  const cv::FileNode root = fs.root();
  const cv::FileNode tbs = root["T_BS"];
  if (tbs.empty() || !tbs.isMap()) return Status(StatusCode::kNotFound, "missing key", "T_BS");
  if (static_cast<int>(tbs["rows"]) != 4 || static_cast<int>(tbs["cols"]) != 4) {
    return Status(StatusCode::kInvalidArgument, "must be a 4x4 matrix (rows: 4, cols: 4)", "T_BS");
  }
  SWBA_RETURN_IF_ERROR(ReadRealSeq(tbs["data"], "T_BS.data", 16, out->T_BS));
  double res[2];
  SWBA_RETURN_IF_ERROR(ReadRealSeq(root["resolution"], "resolution", 2, res));
  for (int i = 0; i < 2; ++i) {
    if (!(res[i] >= 1.0 && res[i] <= 16384.0) || res[i] != std::floor(res[i])) {
      return Status(StatusCode::kOutOfRange, "must be an integer in [1, 16384]", "resolution", i);
    }
    out->resolution[i] = static_cast<int>(res[i]);
  }
  const cv::FileNode model = root["camera_model"];
  if (model.empty() || !model.isString()) {
    return Status(StatusCode::kNotFound, "missing key (expected 'pinhole')", "camera_model");
  }
  if (model.string() != "pinhole") {
    return Status(StatusCode::kNotSupported, "only 'pinhole' is supported", "camera_model");
  }
  SWBA_RETURN_IF_ERROR(ReadRealSeq(root["intrinsics"], "intrinsics", 4, out->intrinsics));
  const cv::FileNode dist_model = root["distortion_model"];
  if (dist_model.empty() || !dist_model.isString()) {
    return Status(StatusCode::kNotFound, "missing key (expected 'radial-tangential' or 'equidistant')",
                  "distortion_model");
  }
  const std::string dm = dist_model.string();
  out->equidistant = dm == "equidistant" || dm == "equi";
  if (!out->equidistant && dm != "radial-tangential" && dm != "radtan") {
    return Status(StatusCode::kNotSupported, "only 'radial-tangential' and 'equidistant' are supported",
                  "distortion_model");
  }
  SWBA_RETURN_IF_ERROR(
      ReadRealSeq(root["distortion_coefficients"], "distortion_coefficients", 4, out->distortion));
  out->rate_hz = 0.0;
  const cv::FileNode rate = root["rate_hz"];
  if (!rate.empty()) {
    if (!rate.isReal() && !rate.isInt()) {
      return Status(StatusCode::kParseError, "not a number", "rate_hz");
    }
    out->rate_hz = rate.real();
    if (!std::isfinite(out->rate_hz) || out->rate_hz < 0.0) {
      return Status(StatusCode::kOutOfRange, "must be finite and >= 0", "rate_hz");
    }
  }
  return Status::Ok();
}

// One `!!opencv-matrix` (rows, cols, dt, data) under the first of `names` present.
// `allowed` lists the accepted element counts (9: a 3 x 3 matrix; else a row or column
// vector of that length); *n gets the count. Errors name the key found.
Status ReadOpenCvMatrix(const cv::FileNode& root, const char* const* names, int n_names,
                        const int* allowed, int n_allowed, double* out, int* n) {
  cv::FileNode node;
  const char* key = names[0];
  for (int i = 0; i < n_names && node.empty(); ++i) {
    node = root[names[i]];
    key = names[i];
  }
  if (node.empty() || node.isNone()) {
    if (n_names > 1) {
      return Status(StatusCode::kNotFound, "missing key (also looked for the M1/M2 naming)", names[0]);
    }
    return Status(StatusCode::kNotFound, "missing key", names[0]);
  }
  if (!node.isMap()) {
    return Status(StatusCode::kParseError, "must be an !!opencv-matrix (rows, cols, dt, data)", key);
  }
  const cv::FileNode rows_node = node["rows"], cols_node = node["cols"], dt = node["dt"];
  if (!rows_node.isInt() || !cols_node.isInt()) {
    return Status(StatusCode::kParseError, "rows and cols must be integers", key);
  }
  if (!dt.isString() || (dt.string() != "d" && dt.string() != "f")) {
    return Status(StatusCode::kNotSupported, "dt must be 'd' (double) or 'f' (float)", key);
  }
  const int rows = static_cast<int>(rows_node), cols = static_cast<int>(cols_node);
  bool ok = false;
  if (rows >= 1 && cols >= 1 && rows <= 16 && cols <= 16) {
    for (int i = 0; i < n_allowed; ++i) {
      const bool shape = allowed[i] == 9 ? rows == 3 && cols == 3 : rows == 1 || cols == 1;
      ok = ok || (rows * cols == allowed[i] && shape);
    }
  }
  if (!ok) return Status(StatusCode::kInvalidArgument, "wrong matrix size (rows x cols)", key);
  *n = rows * cols;
  // Element errors name the matrix and the element's index (row-major).
  return ReadRealSeq(node["data"], key, *n, out);
}

Status ReadOpenCvAll(const char* path, OpenCvStereoYaml* out) {
  cv::FileStorage fs;
  SWBA_RETURN_IF_ERROR(OpenGuarded(path, "opencv calibration", &fs));
  const cv::FileNode root = fs.root();
  static const char* const kK[2][2] = {{"K1", "M1"}, {"K2", "M2"}};
  static const char* const kD[2][1] = {{"D1"}, {"D2"}};
  static const char* const kR[1] = {"R"};
  static const char* const kT[1] = {"T"};
  const int k_size[1] = {9};
  const int d_sizes[5] = {4, 5, 8, 12, 14};
  const int r_size[1] = {9};
  const int t_size[1] = {3};
  int n = 0;
  for (int i = 0; i < 2; ++i) {
    SWBA_RETURN_IF_ERROR(ReadOpenCvMatrix(root, kK[i], 2, k_size, 1, out->K[i], &n));
    double d[14];
    SWBA_RETURN_IF_ERROR(ReadOpenCvMatrix(root, kD[i], 1, d_sizes, 5, d, &out->n_dist[i]));
    for (int k = 0; k < 8; ++k) out->D[i][k] = k < out->n_dist[i] ? d[k] : 0.0;
  }
  SWBA_RETURN_IF_ERROR(ReadOpenCvMatrix(root, kR, 1, r_size, 1, out->R, &n));
  SWBA_RETURN_IF_ERROR(ReadOpenCvMatrix(root, kT, 1, t_size, 1, out->T, &n));
  // The image size: stereoCalibrate's callers write it under one of these names, or not at all.
  out->size[0] = out->size[1] = 0;
  double wh[2] = {0.0, 0.0};
  const char* size_key = nullptr;
  for (const char* k : {"image_size", "imageSize", "image_resolution", "resolution"}) {
    if (!root[k].empty()) {
      size_key = k;
      SWBA_RETURN_IF_ERROR(ReadRealSeq(root[k], k, 2, wh));
      break;
    }
  }
  if (size_key == nullptr && (!root["image_width"].empty() || !root["image_height"].empty())) {
    size_key = "image_width";
    const cv::FileNode w = root["image_width"], h = root["image_height"];
    if (!w.isInt() && !w.isReal()) return Status(StatusCode::kParseError, "not a number", "image_width");
    if (!h.isInt() && !h.isReal()) return Status(StatusCode::kParseError, "not a number", "image_height");
    wh[0] = w.real();
    wh[1] = h.real();
  }
  if (size_key != nullptr) {
    for (int i = 0; i < 2; ++i) {
      if (!(wh[i] >= 1.0 && wh[i] <= 16384.0) || wh[i] != std::floor(wh[i])) {
        return Status(StatusCode::kOutOfRange, "must be an integer in [1, 16384]", size_key, i);
      }
      out->size[i] = static_cast<int>(wh[i]);
    }
  }
  return Status::Ok();
}

}  // namespace

Status ReadOpenCvStereoYaml(const char* path, OpenCvStereoYaml* out) noexcept {
  try {
    OpenCvStereoYaml y;
    const Status st = ReadOpenCvAll(path, &y);
    if (st.ok()) *out = y;
    return st;
  } catch (...) {
    return Status(StatusCode::kParseError,
                  "malformed YAML (cv::FileStorage refused it: truncated or bad syntax)",
                  "opencv calibration");
  }
}

Status ReadEurocCameraYaml(const char* path, EurocCameraYaml* out) noexcept {
  try {
    EurocCameraYaml y;
    const Status st = ReadAll(path, &y);
    if (st.ok()) *out = y;
    return st;
  } catch (...) {
    return Status(StatusCode::kParseError,
                  "malformed YAML (cv::FileStorage refused it: truncated or bad syntax)",
                  "sensor.yaml");
  }
}

}  // namespace swba
