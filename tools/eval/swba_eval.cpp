// swba_eval: an estimated trajectory against its ground truth, with the figures users compare
// on: the KITTI benchmark's sub-sequence errors t_err [%] and r_err [deg/100 m], ATE RMSE,
// RPE (translation, rotation) from frame f to f + delta, path length and end-point error,
// as the public tool kitti-odom-eval computes them (docs/evaluation.md, "swba_eval"; the
// figures are those of firmware_like/report/odometry_eval.hpp).
//
//   swba_eval GT EST [--align none|scale|6dof|7dof] [--delta N] [--json FILE] [--svg FILE]
//             [--gt-format F] [--est-format F] [--match auto|frame|time] [--max-dt S]
//             [--plane xy|xz|yz] [--quiet]
//
// GT and EST: KITTI, TUM or EuRoC files (detected, or given by --gt-format/--est-format).
// Poses are matched by frame (KITTI) or by time (both stamped); what does not match is
// reported on stderr and in the JSON line, never dropped silently. The last stdout line is one
// JSON object. Exit code 0, 1 when a file is malformed or nothing matches (the message names
// the file and the line), 2 on bad usage.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "eval_options.hpp"
#include "eval_plot.hpp"
#include "firmware_like/report/odometry_eval.hpp"
#include "firmware_like/report/run_report.hpp"
#include "firmware_like/report/trajectory_file.hpp"

namespace {

using namespace swba;
using namespace swba::report;

struct File {
  const char* path = nullptr;
  const char* role = nullptr;
  std::vector<Mat34> poses;
  std::vector<std::int64_t> t_ns;
  std::vector<std::size_t> frame;
  TrajectoryFileInfo info;
  LoadedTrajectory view;
};

int Fail(const File& f, const Status& st) {
  std::fprintf(stderr, "swba_eval: %s: %s\n", f.path, st.ToText().c_str);
  return 1;
}

int Load(File* f, TrajectoryFormat format) {
  std::size_t n = 0;
  Status st = CountTrajectoryLines(f->path, f->role, &n);
  if (!st.ok()) return Fail(*f, st);
  f->poses.resize(n);
  f->t_ns.resize(n);
  f->frame.resize(n);
  st = ReadTrajectory(f->path, format, f->role, TrajectoryBuffers{f->poses.data(), f->t_ns.data(), f->frame.data(), n},
                      &f->info);
  if (!st.ok()) return Fail(*f, st);
  if (f->info.poses == 0) return Fail(*f, Status(StatusCode::kParseError, "no pose in the file", f->role));
  f->view = LoadedTrajectory{f->poses.data(), f->t_ns.data(), f->frame.data(), f->info.poses, f->info.has_stamps};
  return 0;
}

void Describe(const File& f) {
  std::printf("%s %s: %s%s, %zu poses\n", f.role, f.path, TrajectoryFormatName(f.info.format),
              f.info.has_frame_index ? " with frame index" : "", f.info.poses);
}

PlotPlane Plane(const tools::EvalOptions& o, const File& gt) {
  if (o.plane != nullptr) {
    return std::strcmp(o.plane, "xy") == 0 ? PlotPlane::kXY : std::strcmp(o.plane, "yz") == 0 ? PlotPlane::kYZ : PlotPlane::kXZ;
  }
  return gt.info.format == TrajectoryFormat::kKitti ? PlotPlane::kXZ : PlotPlane::kXY;
}

// The JSON line's inside.
void Json(JsonFields* j, const tools::EvalOptions& o, const File& gt, const File& est, MatchMode used,
          const AssociationResult& a, const OdometryMetrics& m) {
  j->String("gt", gt.path).String("est", est.path);
  j->String("gt_format", TrajectoryFormatName(gt.info.format)).String("est_format", TrajectoryFormatName(est.info.format));
  j->Unsigned("gt_poses", gt.info.poses).Unsigned("est_poses", est.info.poses).String("match", MatchModeName(used));
  j->Unsigned("matched", a.matched).Unsigned("gt_unmatched", a.gt_unmatched).Unsigned("est_unmatched", a.est_unmatched);
  j->Number("max_dt_s", used == MatchMode::kTime ? 1e-9 * static_cast<double>(a.max_dt_ns) : kNotMeasured);
  j->String("align", AlignModeName(o.align)).Number("scale", m.alignment.scale);
  const bool seg = m.subsequences.segments > 0;
  j->Number("t_err_pct", seg ? m.t_err_pct : kNotMeasured)
      .Number("r_err_deg_per_100m", seg ? m.r_err_deg_per_100m : kNotMeasured)
      .Unsigned("segments", m.subsequences.segments)
      .Unsigned("segments_unmatched", m.subsequences.unmatched);
  j->Number("ate_m", m.ate.rmse_m).Number("ate_max_m", m.ate.max_m);
  const bool rpe = m.rpe.pairs > 0;
  j->Integer("rpe_delta_frames", o.delta_frames)
      .Number("rpe_m", rpe ? m.rpe.trans_mean_m : kNotMeasured)
      .Number("rpe_deg", rpe ? m.rpe.rot_mean_deg : kNotMeasured)
      .Unsigned("rpe_pairs", m.rpe.pairs)
      .Unsigned("rpe_skipped", m.rpe.skipped);
  j->Number("path_length_m", m.path_length_m).Number("end_error_m", m.end_error_m).Number("end_error_pct", m.end_error_pct);
}

void PrintText(const tools::EvalOptions& o, MatchMode used, const AssociationResult& a, const OdometryMetrics& m) {
  std::printf("matched by %s: %zu estimated poses", MatchModeName(used), a.matched);
  if (used == MatchMode::kTime) std::printf(" (largest stamp difference %.6f s)", 1e-9 * static_cast<double>(a.max_dt_ns));
  std::printf("; ground-truth poses without an estimate: %zu; estimated poses without ground truth: %zu\n",
              a.gt_unmatched, a.est_unmatched);
  const Alignment& al = m.alignment;
  std::printf("alignment %s: scale %.6f, rotation %.4f deg, translation %.4f m\n", AlignModeName(o.align), al.scale,
              al.T_gt_est.rotation().Log().norm() * 180.0 / 3.14159265358979323846, al.T_gt_est.translation().norm());
  if (m.subsequences.segments > 0) {
    std::printf("KITTI sub-sequences (100..800 m, every 10th frame): t_err %.4f %%, r_err %.4f deg/100m over %zu segments",
                m.t_err_pct, m.r_err_deg_per_100m, m.subsequences.segments);
  } else {
    std::printf("KITTI sub-sequences (100..800 m, every 10th frame): none, the path has no 100 m segment");
  }
  if (m.subsequences.unmatched > 0) std::printf(" (%zu left out: an end without an estimate)", m.subsequences.unmatched);
  std::printf("\nATE RMSE %.4f m (max %.4f m), before the alignment %.4f m\n", m.ate.rmse_m, m.ate.max_m,
              m.ate.unaligned_rmse_m);
  std::printf("RPE over %lld frame%s: %.4f m, %.4f deg (means over %zu pairs", o.delta_frames, o.delta_frames == 1 ? "" : "s",
              m.rpe.trans_mean_m, m.rpe.rot_mean_deg, m.rpe.pairs);
  if (m.rpe.skipped > 0) std::printf("; %zu skipped: end frame without an estimate", m.rpe.skipped);
  std::printf(")\npath %.3f m; end-point error %.4f m (%.3f %% of the path)\n", m.path_length_m, m.end_error_m,
              m.end_error_pct);
}

}  // namespace

int main(int argc, char** argv) {
  tools::EvalOptions o;
  std::string error;
  if (tools::ParseEvalOptions(argc, argv, &o, &error) != 0) {
    if (!error.empty()) std::fprintf(stderr, "swba_eval: %s\n", error.c_str());
    std::fputs(tools::EvalUsage(), stderr);
    return 2;
  }
  File gt, est;
  gt.path = o.gt_path;
  gt.role = "ground_truth";
  est.path = o.est_path;
  est.role = "estimate";
  if (Load(&gt, o.gt_format) != 0 || Load(&est, o.est_format) != 0) return 1;
  if (!o.quiet) {
    Describe(gt);
    Describe(est);
  }

  AssociationResult assoc;
  AssociatedPoses poses;
  MatchMode used = MatchMode::kAuto;
  const auto max_dt_ns = static_cast<std::int64_t>(o.max_dt_s * 1e9 + 0.5);
  Status st = AssociateTrajectories(&gt.view, &est.view, o.match, max_dt_ns, &assoc, &poses, &used);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_eval: %s vs %s: %s\n", est.path, gt.path, st.ToText().c_str);
    return 1;
  }
  if (assoc.est_unmatched > 0) {
    std::fprintf(stderr, "swba_eval: %zu of %zu estimated poses have no ground truth (matched by %s); left out\n",
                 assoc.est_unmatched, est.info.poses, MatchModeName(used));
  }
  if (assoc.gt_unmatched > 0 && used == MatchMode::kFrame) {
    std::fprintf(stderr, "swba_eval: %zu of %zu ground-truth frames have no estimate; evaluated without them\n",
                 assoc.gt_unmatched, gt.info.poses);
  }

  std::vector<Mat34> gt_work(poses.gt.size()), est_work(poses.est.size());
  std::vector<double> scratch(MetricsScratchSize(poses.gt.size()));
  OdometryConfig cfg;
  cfg.align = o.align;
  cfg.rpe_delta_frames = static_cast<std::size_t>(o.delta_frames);
  OdometryMetrics m;
  st = EvaluateOdometry(poses, cfg, gt_work.data(), gt_work.size(), est_work.data(), est_work.size(), scratch.data(),
                        scratch.size(), &m);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_eval: evaluation: %s\n", st.ToText().c_str);
    return 1;
  }
  if (!o.quiet) PrintText(o, used, assoc, m);

  char fields[4096];
  JsonFields j(fields, sizeof(fields));
  Json(&j, o, gt, est, used, assoc, m);
  if (!j.ok()) {
    std::fprintf(stderr, "swba_eval: the JSON line is longer than %zu characters (file names?)\n", sizeof(fields));
    return 1;
  }
  std::printf("{%s}\n", j.c_str());
  int rc = 0;
  if (o.json_path != nullptr) {
    std::FILE* f = std::fopen(o.json_path, "w");
    if (f == nullptr || std::fprintf(f, "{%s}\n", j.c_str()) < 0 || std::fclose(f) != 0) {
      std::fprintf(stderr, "swba_eval: %s: cannot write the JSON line\n", o.json_path);
      rc = 1;
    }
  }
  if (o.svg_path != nullptr) {
    char summary[256];
    std::snprintf(summary, sizeof(summary), "align %s | t_err %.3f %% | r_err %.3f deg/100m | ATE %.3f m | RPE %.4f m, %.4f deg",
                  AlignModeName(o.align), m.t_err_pct, m.r_err_deg_per_100m, m.ate.rmse_m, m.rpe.trans_mean_m,
                  m.rpe.rot_mean_deg);
    tools::EvalPlotInput plot;
    plot.gt = gt_work.data();
    plot.n_gt = gt_work.size();
    plot.est = est_work.data();
    plot.frame = poses.frame;
    plot.n_est = est_work.size();
    plot.plane = Plane(o, gt);
    plot.title = est.path;
    plot.summary = summary;
    st = tools::WriteEvalPlot(o.svg_path, plot);
    if (!st.ok()) {
      std::fprintf(stderr, "swba_eval: %s: %s\n", o.svg_path, st.ToText().c_str);
      rc = 1;
    }
  }
  return rc;
}
