// swba's odometry evaluation against the public KITTI evaluation tool: the figures that
// kitti-odom-eval (Huangying-Zhan, commit 4b850b0, eval_odom.py --align A --seqs 9 10)
// printed for two estimates of KITTI sequences 09 and 10 (../shared/data/kitti_odom_eval/
// reference.json), reproduced through the very path of swba_eval: ReadTrajectory,
// AssociateTrajectories, EvaluateOdometry. Every example, every alignment, both sequences,
// five figures each, to 1e-6 relative. example_0's files carry a frame index and start at
// frame 2 (09) and 4 (10), so the ground truth has frames without an estimate.
// On the slow builds (sanitizers, qemu) sequence 10 runs with every alignment and sequence
// 09 with none only: the same code, a quarter of the work.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "firmware_like/report/odometry_eval.hpp"
#include "firmware_like/report/trajectory_file.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

const std::string kDir = test::DataDir() + "/kitti_odom_eval";

// reference.json: nested objects of numbers, flattened to "a/b/c" -> value.
class FlatJson {
 public:
  explicit FlatJson(const std::string& text) : s_(text) {}
  bool Parse(std::map<std::string, double>* out) {
    out_ = out;
    return Object("") && (Skip(), i_ == s_.size());
  }

 private:
  void Skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool Eat(char c) {
    Skip();
    if (i_ < s_.size() && s_[i_] == c) return ++i_, true;
    return false;
  }
  bool String(std::string* v) {
    if (!Eat('"')) return false;
    const std::size_t end = s_.find('"', i_);
    if (end == std::string::npos) return false;
    *v = s_.substr(i_, end - i_);
    i_ = end + 1;
    return true;
  }
  bool Object(const std::string& prefix) {
    if (!Eat('{')) return false;
    if (Eat('}')) return true;
    do {
      std::string key;
      if (!String(&key) || !Eat(':')) return false;
      const std::string path = prefix.empty() ? key : prefix + "/" + key;
      Skip();
      if (i_ < s_.size() && s_[i_] == '{') {
        if (!Object(path)) return false;
      } else {
        char* end = nullptr;
        const double v = std::strtod(s_.c_str() + i_, &end);
        if (end == s_.c_str() + i_) return false;
        i_ = static_cast<std::size_t>(end - s_.c_str());
        (*out_)[path] = v;
      }
    } while (Eat(','));
    return Eat('}');
  }
  std::string s_;
  std::size_t i_ = 0;
  std::map<std::string, double>* out_ = nullptr;
};

struct Loaded {
  std::vector<Mat34> poses;
  std::vector<std::int64_t> t_ns;
  std::vector<std::size_t> frame;
  LoadedTrajectory view;
};

void Load(const std::string& path, const char* role, Loaded* t) {
  std::size_t n = 0;
  REQUIRE_OK(CountTrajectoryLines(path.c_str(), role, &n));
  t->poses.resize(n);
  t->t_ns.resize(n);
  t->frame.resize(n);
  TrajectoryBuffers buf{t->poses.data(), t->t_ns.data(), t->frame.data(), n};
  TrajectoryFileInfo info;
  REQUIRE_OK(ReadTrajectory(path.c_str(), TrajectoryFormat::kAuto, role, buf, &info));
  REQUIRE(info.format == TrajectoryFormat::kKitti);
  REQUIRE(info.poses == n);
  t->view = LoadedTrajectory{t->poses.data(), t->t_ns.data(), t->frame.data(), n, info.has_stamps};
}

double RelErr(double got, double want) { return std::fabs(got - want) / std::max(std::fabs(want), 1e-300); }

}  // namespace

TEST_CASE("odometry reference: kitti-odom-eval's figures for KITTI 09 and 10, every alignment, to 1e-6") {
  SWBA_REQUIRE_DATA(kDir + "/reference.json");
  std::map<std::string, double> ref;
  REQUIRE(FlatJson(test::ReadFile(kDir + "/reference.json")).Parse(&ref));
  REQUIRE(ref.size() == 2 * 4 * 2 * 5);

  const char* metrics[] = {"t_err_pct", "r_err_deg_per_100m", "ate_m", "rpe_m", "rpe_deg"};
  std::map<std::string, double> max_rel;
  int checked = 0;
  for (const char* example : {"example_0", "example_1"}) {
    for (const char* seq : {"09", "10"}) {
      Loaded gt, est;
      Load(kDir + "/gt_poses/" + seq + ".txt", "ground_truth", &gt);
      Load(kDir + "/" + example + "/" + seq + ".txt", "estimate", &est);
      AssociationResult assoc;
      AssociatedPoses poses;
      MatchMode used = MatchMode::kAuto;
      REQUIRE_OK(AssociateTrajectories(&gt.view, &est.view, MatchMode::kAuto, 0, &assoc, &poses, &used));
      CHECK(used == MatchMode::kFrame);
      CHECK(assoc.est_unmatched == 0);
      CHECK(assoc.gt_unmatched == gt.poses.size() - est.poses.size());
      std::vector<Mat34> gt_work(poses.gt.size()), est_work(poses.est.size());
      std::vector<double> scratch(MetricsScratchSize(poses.gt.size()));
      for (const char* align : {"none", "scale", "6dof", "7dof"}) {
        if (test::kSlowBuild && std::string(seq) == "09" && std::string(align) != "none") continue;
        OdometryConfig cfg;
        REQUIRE(ParseAlignMode(align, &cfg.align));
        OdometryMetrics m;
        REQUIRE_OK(EvaluateOdometry(poses, cfg, gt_work.data(), gt_work.size(), est_work.data(), est_work.size(),
                                    scratch.data(), scratch.size(), &m));
        const double got[] = {m.t_err_pct, m.r_err_deg_per_100m, m.ate.rmse_m, m.rpe.trans_mean_m, m.rpe.rot_mean_deg};
        for (int k = 0; k < 5; ++k) {
          const std::string key = std::string(example) + "/" + align + "/" + seq + "/" + metrics[k];
          REQUIRE(ref.count(key) == 1);
          const double e = RelErr(got[k], ref[key]);
          max_rel[metrics[k]] = std::max(max_rel[metrics[k]], e);
          INFO(key << ": swba " << got[k] << ", kitti-odom-eval " << ref[key] << ", relative error " << e);
          CHECK(e <= 1e-6);
          ++checked;
        }
        CHECK(m.subsequences.segments > 0);
        CHECK(m.rpe.skipped == 0);
      }
    }
  }
  std::printf("odometry reference: %d figures checked; largest relative error:", checked);
  for (const char* k : metrics) std::printf(" %s %.2e;", k, max_rel[k]);
  std::printf("\n");
  CHECK(checked == (test::kSlowBuild ? 2 * 5 * 5 : 2 * 4 * 2 * 5));
}
