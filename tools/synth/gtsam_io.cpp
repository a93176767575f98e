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

}  // namespace

GtsamReadReport ReadGtsam(const std::string& calibration, const std::string& poses,
                          const std::string& factors, Problem* out) {
  GtsamReadReport rep;
  Problem p;
  std::vector<double> v;
  std::string line;
  {
    rep.file = "calibration";
    std::ifstream f(calibration);
    if (!f) {
      rep.status = Status(StatusCode::kNotFound, "cannot open the file", "calibration");
      return rep;
    }
    int line_no = 0;
    bool have = false;
    while (std::getline(f, line)) {
      ++line_no;
      if (Blank(line)) continue;
      if (!ParseLine(line, &v) || v.size() != 6) {
        rep.status = Status(StatusCode::kParseError, "expected 6 numbers: fx fy skew u0 v0 baseline",
                            "calibration", Status::kNone, line_no);
        return rep;
      }
      p.camera.fx = v[0];
      p.camera.fy = v[1];
      p.camera.cx = v[3];
      p.camera.cy = v[4];
      p.camera.baseline = v[5];
      // The image size is taken as twice the principal point: refuse what no int holds.
      if (!(v[3] >= 0.0 && v[3] <= 16384.0 && v[4] >= 0.0 && v[4] <= 16384.0)) {
        rep.status = Status(StatusCode::kOutOfRange, "principal point must be in [0, 16384] px", "calibration",
                            Status::kNone, line_no);
        return rep;
      }
      p.camera.width = static_cast<int>(std::ceil(2.0 * v[3]));
      p.camera.height = static_cast<int>(std::ceil(2.0 * v[4]));
      if (v[2] != 0.0) {
        rep.status = Status(StatusCode::kNotSupported, "non-zero skew is not modelled", "calibration",
                            2, line_no);
        return rep;
      }
      const Status st = p.camera.Validate();
      if (!st.ok()) {
        rep.status = st.WithLine(line_no);
        return rep;
      }
      have = true;
      break;
    }
    if (!have) {
      rep.status = Status(StatusCode::kDataLoss, "empty calibration file", "calibration");
      return rep;
    }
  }
  std::map<long, std::uint32_t> pose_index;
  {
    rep.file = "poses";
    std::ifstream f(poses);
    if (!f) {
      rep.status = Status(StatusCode::kNotFound, "cannot open the file", "poses");
      return rep;
    }
    int line_no = 0;
    while (std::getline(f, line)) {
      ++line_no;
      if (Blank(line)) continue;
      if (!ParseLine(line, &v) || v.size() != 17) {
        rep.status = Status(StatusCode::kParseError, "expected an id and 16 numbers (4x4 row-major)",
                            "poses", Status::kNone, line_no);
        return rep;
      }
      Mat4 m;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(1 + 4 * r + c)];
      if (!m.allFinite()) {
        rep.status = Status(StatusCode::kInvalidArgument, "pose is not finite", "poses", Status::kNone, line_no);
        return rep;
      }
      long id = 0;
      if (!ToId(v[0], &id)) {
        rep.status = Status(StatusCode::kInvalidArgument, "pose id must be an integer", "poses", Status::kNone, line_no);
        return rep;
      }
      if (pose_index.count(id) != 0) {
        rep.status = Status(StatusCode::kInvalidArgument, "duplicate pose id", "poses", Status::kNone, line_no);
        return rep;
      }
      // The file's rotations are rounded to 6 digits: project onto SO(3).
      const SE3 T_wc = SE3::FromMatrix(m);
      const double fix = (T_wc.rotation().Matrix() - m.block<3, 3>(0, 0)).norm();
      if (fix > 1e-12) ++rep.rotations_projected;
      rep.max_rotation_fix = std::max(rep.max_rotation_fix, fix);
      pose_index[id] = static_cast<std::uint32_t>(p.poses.size());
      rep.pose_ids.push_back(id);
      p.poses.push_back(T_wc.Inverse());
    }
    if (p.poses.empty()) {
      rep.status = Status(StatusCode::kDataLoss, "no poses", "poses");
      return rep;
    }
  }
  p.poses_gt = p.poses;
  p.fixed.assign(p.poses.size(), 0);
  p.fixed[0] = 1;
  {
    rep.file = "factors";
    std::ifstream f(factors);
    if (!f) {
      rep.status = Status(StatusCode::kNotFound, "cannot open the file", "factors");
      return rep;
    }
    std::map<long, std::uint32_t> landmark_index;
    std::vector<std::vector<BaObservation>> per_landmark;
    int line_no = 0;
    while (std::getline(f, line)) {
      ++line_no;
      if (Blank(line)) continue;
      if (!ParseLine(line, &v) || v.size() != 8) {
        rep.status = Status(StatusCode::kParseError, "expected 8 numbers: pose landmark uL uR v X Y Z",
                            "factors", Status::kNone, line_no);
        return rep;
      }
      long pid = 0, lid = 0;
      if (!ToId(v[0], &pid) || !ToId(v[1], &lid)) {
        rep.status = Status(StatusCode::kInvalidArgument, "pose and landmark ids must be integers", "factors",
                            Status::kNone, line_no);
        return rep;
      }
      const auto pit = pose_index.find(pid);
      if (pit == pose_index.end()) {
        rep.status = Status(StatusCode::kNotFound, "unknown pose id", "factors", Status::kNone, line_no);
        return rep;
      }
      bool finite = true;
      for (double x : v) finite = finite && std::isfinite(x);
      const bool obs_finite = std::isfinite(v[2]) && std::isfinite(v[3]) && std::isfinite(v[4]);
      if (!obs_finite) {
        ++rep.skipped;
        continue;
      }
      auto lit = landmark_index.find(lid);
      if (lit == landmark_index.end()) {
        if (!finite) {
          ++rep.skipped;  // cannot initialise from this line; a later one may
          continue;
        }
        lit = landmark_index.emplace(lid, static_cast<std::uint32_t>(p.landmarks.size())).first;
        p.landmarks.push_back(p.poses[pit->second].Inverse() * Vec3(v[5], v[6], v[7]));
        per_landmark.emplace_back();
      }
      BaObservation o;
      o.pose = pit->second;
      o.landmark = lit->second;
      o.z = Vec3(v[2], v[4], v[3]);  // file order uL uR v -> (uL, vL, uR)
      o.stereo = true;
      per_landmark[lit->second].push_back(o);
    }
    for (auto& obs : per_landmark) {
      std::stable_sort(obs.begin(), obs.end(),
                       [](const BaObservation& a, const BaObservation& b) { return a.pose < b.pose; });
      p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
      p.observations.insert(p.observations.end(), obs.begin(), obs.end());
    }
    p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
  }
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
