#include "eval_plot.hpp"

#include <cstdio>
#include <vector>

#include "firmware_like/report/svg_writer.hpp"

namespace swba::tools {

Status WriteEvalPlot(const char* path, const EvalPlotInput& in) {
  using namespace swba::report;
  if (path == nullptr || in.n_est == 0 || in.gt == nullptr || in.est == nullptr || in.frame == nullptr) {
    return Status(StatusCode::kInvalidArgument, "nothing to plot", "svg");
  }
  // Positions only: the top view needs no orientation (and a KITTI file's is no exact rotation).
  std::vector<SE3> gt_at(in.n_est), est(in.n_est);
  std::vector<double> dist(in.n_est), err(in.n_est);
  double along = 0.0;
  std::size_t f_prev = in.frame[0];
  for (std::size_t k = 0; k < in.n_est; ++k) {
    for (std::size_t f = f_prev + 1; f <= in.frame[k]; ++f) along += (in.gt[f].col(3) - in.gt[f - 1].col(3)).norm();
    f_prev = in.frame[k];
    const Vec3 p_g = in.gt[in.frame[k]].col(3), p_e = in.est[k].col(3);
    gt_at[k] = SE3(SO3(), p_g);
    est[k] = SE3(SO3(), p_e);
    dist[k] = along;
    err[k] = (p_e - p_g).norm();
  }
  constexpr double kHeader = 64.0, kPanelW = 640.0, kPanelH = 560.0;
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return Status(StatusCode::kIoError, "cannot open the SVG file for writing", "svg");
  SvgWriter w;
  Status st = w.Begin(f, 2.0 * kPanelW, kHeader + kPanelH);
  if (st.ok()) {
    Style bg;
    bg.stroke = nullptr;
    bg.fill = color::kWhite;
    w.Rect(0.0, 0.0, 2.0 * kPanelW, kHeader + kPanelH, bg);
    TextStyle title;
    title.size_px = 18.0;
    title.bold = true;
    w.Text(16.0, 26.0, in.title, title);
    TextStyle t;
    t.size_px = 12.0;
    w.Text(16.0, 48.0, in.summary, t);

    TrajectoryPlotInput traj;
    traj.est = est.data();
    traj.gt = gt_at.data();
    traj.n = in.n_est;
    TrajectoryPlotOptions topt;
    topt.plane = in.plane;
    topt.title = "Trajectory, top view (estimate as evaluated)";
    DrawTrajectoryPanel(&w, PixelRect{0.0, kHeader, kPanelW, kPanelH}, traj, topt);

    XYSeries s;
    s.x = dist.data();
    s.y = err.data();
    s.n = in.n_est;
    s.label = "|p_est - p_gt|";
    s.css_class = "position_error";
    XYPlotConfig cfg;
    cfg.axes.title = "Position error over distance";
    cfg.axes.x_label = "ground-truth distance from the first estimated frame [m]";
    cfg.axes.y_label = "position error [m]";
    DrawXYPlot(&w, PixelRect{kPanelW, kHeader, kPanelW, kPanelH}, cfg, &s, 1);
    st = w.End();
  }
  if (std::fclose(f) != 0 && st.ok()) st = Status(StatusCode::kIoError, "writing the SVG file failed", "svg");
  return st;
}

}  // namespace swba::tools
