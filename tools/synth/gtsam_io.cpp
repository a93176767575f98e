// Reader and writer of stereo BA problems in the GTSAM VO text format (the three files are
// described in gtsam_io.hpp). ReadGtsam reads the calibration, then the poses, then the
// factors, each file by a function of its own; the first malformed line stops the read with
// a Status that names the file and the line. Host code: std::map, std::vector and streams.
#include "gtsam_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace swba::synth {

namespace {

// Splits a line into numbers; false on a token that is not a number.
bool ParseLine(const std::string& line, std::vector<double>* v) {
  v->clear();
  const char* s = line.c_str();
  while (*s != '\0') {
    while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
    if (*s == '\0') break;
    char* end = nullptr;
    const double x = std::strtod(s, &end);
    if (end == s) return false;
    v->push_back(x);
    s = end;
  }
  return true;
}

// A file id: an integer that a long holds exactly (a double beyond 2^53 or NaN is not one).
bool ToId(double v, long* out) {
  if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9007199254740992.0) return false;
  *out = static_cast<long>(v);
  return true;
}

bool Blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

// The numeric lines of one of the three files, each non-blank line handed out as numbers
// with its line number. Next is false at the end of the file, and also, with *status set
// and keyed by the file, when the file cannot be opened or a line is not `count` numbers.
class NumberLines {
 public:
  NumberLines(const std::string& path, const char* key) : f_(path), key_(key) {}

  bool Next(std::size_t count, const char* expected, std::vector<double>* v, Status* status) {
    if (!f_) {
      if (line_no_ == 0) *status = Status(StatusCode::kNotFound, "cannot open the file", key_);
      return false;
    }
    while (std::getline(f_, line_)) {
      ++line_no_;
      if (Blank(line_)) continue;
      if (!ParseLine(line_, v) || v->size() != count) {
        *status = Status(StatusCode::kParseError, expected, key_, Status::kNone, line_no_);
        return false;
      }
      return true;
    }
    return false;
  }
  int line() const { return line_no_; }

 private:
  std::ifstream f_;
  const char* key_;
  std::string line_;
  int line_no_ = 0;
};

// The calibration file: its first non-blank line, fx fy skew u0 v0 baseline. False (with
// rep->status) on a malformed line, an unsupported skew or an empty file.
bool ReadCalibrationFile(const std::string& path, Problem* p, GtsamReadReport* rep) {
  rep->file = "calibration";
  NumberLines lines(path, "calibration");
  std::vector<double> v;
  if (lines.Next(6, "expected 6 numbers: fx fy skew u0 v0 baseline", &v, &rep->status)) {
    const int line_no = lines.line();
    p->camera.fx = v[0];
    p->camera.fy = v[1];
    p->camera.cx = v[3];
    p->camera.cy = v[4];
    p->camera.baseline = v[5];
    // The image size is taken as twice the principal point: refuse what no int holds.
    if (!(v[3] >= 0.0 && v[3] <= 16384.0 && v[4] >= 0.0 && v[4] <= 16384.0)) {
      rep->status = Status(StatusCode::kOutOfRange, "principal point must be in [0, 16384] px", "calibration",
                           Status::kNone, line_no);
      return false;
    }
    p->camera.width = static_cast<int>(std::ceil(2.0 * v[3]));
    p->camera.height = static_cast<int>(std::ceil(2.0 * v[4]));
    if (v[2] != 0.0) {
      rep->status = Status(StatusCode::kNotSupported, "non-zero skew is not modelled", "calibration",
                           2, line_no);
      return false;
    }
    const Status st = p->camera.Validate();
    if (!st.ok()) {
      rep->status = st.WithLine(line_no);
      return false;
    }
    return true;
  }
  if (rep->status.ok()) rep->status = Status(StatusCode::kDataLoss, "empty calibration file", "calibration");
  return false;
}

// The poses file: one camera-to-world pose per line, stored world-to-camera. Fills
// pose_index (file id -> pose index) and rep->pose_ids. False (with rep->status) on a
// malformed, non-finite or duplicate pose, or no pose at all.
bool ReadPosesFile(const std::string& path, Problem* p, std::map<long, std::uint32_t>* pose_index,
                   GtsamReadReport* rep) {
  rep->file = "poses";
  NumberLines lines(path, "poses");
  std::vector<double> v;
  while (lines.Next(17, "expected an id and 16 numbers (4x4 row-major)", &v, &rep->status)) {
    const int line_no = lines.line();
    Mat4 m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(1 + 4 * r + c)];
    if (!m.allFinite()) {
      rep->status = Status(StatusCode::kInvalidArgument, "pose is not finite", "poses", Status::kNone, line_no);
      return false;
    }
    long id = 0;
    if (!ToId(v[0], &id)) {
      rep->status = Status(StatusCode::kInvalidArgument, "pose id must be an integer", "poses", Status::kNone, line_no);
      return false;
    }
    if (pose_index->count(id) != 0) {
      rep->status = Status(StatusCode::kInvalidArgument, "duplicate pose id", "poses", Status::kNone, line_no);
      return false;
    }
    // The file's rotations are rounded to 6 digits: project onto SO(3).
    const SE3 T_wc = SE3::FromMatrix(m);
    const double fix = (T_wc.rotation().Matrix() - m.block<3, 3>(0, 0)).norm();
    if (fix > 1e-12) ++rep->rotations_projected;
    rep->max_rotation_fix = std::max(rep->max_rotation_fix, fix);
    (*pose_index)[id] = static_cast<std::uint32_t>(p->poses.size());
    rep->pose_ids.push_back(id);
    p->poses.push_back(T_wc.Inverse());
  }
  if (!rep->status.ok()) return false;
  if (p->poses.empty()) {
    rep->status = Status(StatusCode::kDataLoss, "no poses", "poses");
    return false;
  }
  return true;
}

// The factors file: one stereo observation per line; a landmark is initialised from its
// first line with finite numbers. Observations are grouped by landmark, sorted by pose.
// False (with rep->status) on a malformed line or an unknown pose id.
bool ReadFactorsFile(const std::string& path, const std::map<long, std::uint32_t>& pose_index, Problem* p,
                     GtsamReadReport* rep) {
  rep->file = "factors";
  NumberLines lines(path, "factors");
  std::map<long, std::uint32_t> landmark_index;
  std::vector<std::vector<BaObservation>> per_landmark;
  std::vector<double> v;
  while (lines.Next(8, "expected 8 numbers: pose landmark uL uR v X Y Z", &v, &rep->status)) {
    const int line_no = lines.line();
    long pid = 0, lid = 0;
    if (!ToId(v[0], &pid) || !ToId(v[1], &lid)) {
      rep->status = Status(StatusCode::kInvalidArgument, "pose and landmark ids must be integers", "factors",
                           Status::kNone, line_no);
      return false;
    }
    const auto pit = pose_index.find(pid);
    if (pit == pose_index.end()) {
      rep->status = Status(StatusCode::kNotFound, "unknown pose id", "factors", Status::kNone, line_no);
      return false;
    }
    bool finite = true;
    for (double x : v) finite = finite && std::isfinite(x);
    const bool obs_finite = std::isfinite(v[2]) && std::isfinite(v[3]) && std::isfinite(v[4]);
    if (!obs_finite) {
      ++rep->skipped;
      continue;
    }
    auto lit = landmark_index.find(lid);
    if (lit == landmark_index.end()) {
      if (!finite) {
        ++rep->skipped;  // cannot initialise from this line; a later one may
        continue;
      }
      lit = landmark_index.emplace(lid, static_cast<std::uint32_t>(p->landmarks.size())).first;
      p->landmarks.push_back(p->poses[pit->second].Inverse() * Vec3(v[5], v[6], v[7]));
      per_landmark.emplace_back();
    }
    BaObservation o;
    o.pose = pit->second;
    o.landmark = lit->second;
    o.z = Vec3(v[2], v[4], v[3]);  // file order uL uR v -> (uL, vL, uR)
    o.stereo = true;
    per_landmark[lit->second].push_back(o);
  }
  if (!rep->status.ok()) return false;
  for (auto& obs : per_landmark) {
    std::stable_sort(obs.begin(), obs.end(),
                     [](const BaObservation& a, const BaObservation& b) { return a.pose < b.pose; });
    p->landmark_begin.push_back(static_cast<std::uint32_t>(p->observations.size()));
    p->observations.insert(p->observations.end(), obs.begin(), obs.end());
  }
  p->landmark_begin.push_back(static_cast<std::uint32_t>(p->observations.size()));
  return true;
}

}  // namespace

GtsamReadReport ReadGtsam(const std::string& calibration, const std::string& poses,
                          const std::string& factors, Problem* out) {
  GtsamReadReport rep;
  Problem p;
  if (!ReadCalibrationFile(calibration, &p, &rep)) return rep;
  std::map<long, std::uint32_t> pose_index;
  if (!ReadPosesFile(poses, &p, &pose_index, &rep)) return rep;
  p.poses_gt = p.poses;
  p.fixed.assign(p.poses.size(), 0);
  p.fixed[0] = 1;
  if (!ReadFactorsFile(factors, pose_index, &p, &rep)) return rep;
  p.landmarks_gt = p.landmarks;
  rep.file = "";
  *out = std::move(p);
  return rep;
}

bool WriteGtsamPoses(const Problem& p, const std::vector<long>& ids, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    const Mat4 m = p.poses[i].Inverse().Matrix();
    std::fprintf(f, "%ld", i < ids.size() ? ids[i] : static_cast<long>(i + 1));
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) std::fprintf(f, " %.12g", m(r, c));
    std::fprintf(f, "\n");
  }
  std::fclose(f);
  return true;
}

}  // namespace swba::synth
