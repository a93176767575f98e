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

Status ReadAll(const char* path, EurocCameraYaml* out) {
  std::FILE* probe = std::fopen(path, "r");
  if (probe == nullptr) return Status(StatusCode::kNotFound, "cannot open the file", "sensor.yaml");
  // The text goes through the guard before cv::FileStorage parses it (common/yaml_guard.hpp).
  std::string text(kMaxYamlBytes + 1, '\0');
  const std::size_t n = std::fread(&text[0], 1, text.size(), probe);
  std::fclose(probe);
  const Status guard = CheckYamlForOpenCv(text.data(), n);
  if (!guard.ok()) return guard.WithKey("sensor.yaml");

  cv::FileStorage fs(path, cv::FileStorage::READ);
  if (!fs.isOpened()) {
    return Status(StatusCode::kParseError, "not a readable YAML file", "sensor.yaml");
  }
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
    return Status(StatusCode::kNotFound, "missing key (expected 'radial-tangential')",
                  "distortion_model");
  }
  if (dist_model.string() != "radial-tangential" && dist_model.string() != "radtan") {
    return Status(StatusCode::kNotSupported, "only 'radial-tangential' is supported",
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

}  // namespace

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
