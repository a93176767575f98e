// ParseConfig and the calibration sources: from a ConfigTree to an AppConfig.
//
// ParseConfig reads one section after the other (Read*Keys, the linux.* keys in
// config_linux.cpp), each key with its range; the Reader keeps the first error, so a file
// with several mistakes reports the first key in this order. Then every key of the tree
// must have been read (an unknown key is a typo), and the checks that span fields run.
// ResolveCalibration turns calibration.source into a StereoCalibration: the board's own,
// the inline one, or a Kalibr, EuRoC, OpenCV or KITTI file.
#include "firmware_like/app/config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "drivers/linux/v4l2_device.hpp"
#include "drivers/record/record_queue.hpp"
#include "drivers/support/frame_pool.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "firmware_like/app/config_reader.hpp"
#include "firmware_like/app/text.hpp"

namespace swba::app {

const char* BoardName(BoardKind kind) noexcept {
  switch (kind) {
    case BoardKind::kSim: return "sim";
    case BoardKind::kReplay: return "replay";
    case BoardKind::kLinux: return "linux";
  }
  return "?";
}

namespace {

const char* CalibrationSourceName(CalibrationSource source) noexcept {
  switch (source) {
    case CalibrationSource::kBoard: return "board";
    case CalibrationSource::kInline: return "inline";
    case CalibrationSource::kKalibr: return "kalibr";
    case CalibrationSource::kEuroc: return "euroc";
    case CalibrationSource::kKitti: return "kitti";
    case CalibrationSource::kOpenCv: return "opencv";
    case CalibrationSource::kOpenCvFisheye: return "opencv_fisheye";
  }
  return "?";
}

using config_detail::Reader;

constexpr double kMaxU32 = 4294967295.0;

// A 4x4 row-major rigid transform; the rotation is projected on SO(3) when it is one to
// within 1e-3 (files round to a few digits), else refused.
bool ToSE3(const double m[16], SE3* out) {
  Mat3 R;
  Vec3 t;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = m[4 * i + j];
    t(i) = m[4 * i + 3];
  }
  if (std::abs(m[12]) > 1e-9 || std::abs(m[13]) > 1e-9 || std::abs(m[14]) > 1e-9 || std::abs(m[15] - 1.0) > 1e-9) {
    return false;
  }
  if ((R.transpose() * R - Mat3::Identity()).norm() > 1e-3 || R.determinant() < 0.0) return false;
  *out = SE3(SO3::FromMatrix(R), t);
  return true;
}

void ReadInlineCamera(Reader& r, const char* intr_key, const char* dist_key, int width, int height, PinholeCamera* cam) {
  double k[4];
  if (r.Numbers(intr_key, 4, k)) {
    cam->fx = k[0];
    cam->fy = k[1];
    cam->cx = k[2];
    cam->cy = k[3];
  }
  double d[4] = {0, 0, 0, 0};
  if (r.Numbers(dist_key, 4, d)) {
    cam->k1 = d[0];
    cam->k2 = d[1];
    cam->p1 = d[2];
    cam->p2 = d[3];
  }
  cam->width = width;
  cam->height = height;
}

// camera.*: the image size and the frame rate.
void ReadCameraKeys(Reader& r, AppConfig* c) {
  r.Integer("camera.width", 64, 4096, &c->width);
  r.Integer("camera.height", 64, 4096, &c->height);
  r.Number("camera.fps", 1.0, 200.0, &c->fps);
}

// calibration.*: the source, its files, and (source 'inline') the rig itself. Reads the
// image size and rate of camera.*, so it runs after ReadCameraKeys.
void ReadCalibrationKeys(Reader& r, AppConfig* c) {
  static const char* const kSources[] = {"board", "inline", "kalibr", "euroc", "kitti", "opencv", "opencv_fisheye", nullptr};
  r.Choice("calibration.source", kSources, &c->calibration.source);
  r.Text("calibration.file", c->calibration.file, sizeof(Path));
  r.Text("calibration.file_right", c->calibration.file_right, sizeof(Path));
  if (c->calibration.source != CalibrationSource::kInline) return;
  StereoCalibration& s = c->calibration.inline_calibration;
  ReadInlineCamera(r, "calibration.left.intrinsics", "calibration.left.distortion", c->width, c->height, &s.left);
  ReadInlineCamera(r, "calibration.right.intrinsics", "calibration.right.distortion", c->width, c->height, &s.right);
  double m[16];
  if (r.Numbers("calibration.T_right_left", 16, m) && !ToSE3(m, &s.T_right_left)) {
    r.Fail(Status(StatusCode::kInvalidArgument, "not a rigid transform", "calibration.T_right_left"), nullptr,
           "a row-major 4x4 [R t; 0 0 0 1] with R a rotation");
  }
  if (r.Has("calibration.T_body_left") && r.Numbers("calibration.T_body_left", 16, m) && !ToSE3(m, &s.T_body_left)) {
    r.Fail(Status(StatusCode::kInvalidArgument, "not a rigid transform", "calibration.T_body_left"), nullptr,
           "a row-major 4x4 [R t; 0 0 0 1] with R a rotation");
  }
  r.Bool("calibration.rectified", &s.rectified);
  s.rate_hz = c->fps;
  if (r.status().ok() && !(r.Has("calibration.left.intrinsics") && r.Has("calibration.right.intrinsics") &&
                           r.Has("calibration.T_right_left"))) {
    r.FailPlain(Status(StatusCode::kNotFound, "missing key", "calibration"),
                "source 'inline' needs left.intrinsics, right.intrinsics and T_right_left");
  }
}

// window.* and solver.*: the estimator.
void ReadWindowKeys(Reader& r, WindowConfig* w) {
  static const char* const kModes[] = {"fixed", "marginalize", nullptr};
  r.Choice("window.mode", kModes, &w->mode);
  r.Integer("window.max_keyframes", 3, static_cast<double>(kMaxKeyframes), &w->max_keyframes);
  r.Integer("window.max_landmarks", 16, static_cast<double>(kMaxLandmarks), &w->max_landmarks);
  r.Number("window.sigma_px", 0.01, 100.0, &w->sigma_px);
  static const char* const kLosses[] = {"none", "huber", "cauchy", nullptr};
  r.Choice("window.loss", kLosses, &w->loss.type);
  r.Number("window.loss_scale", 0.01, 100.0, &w->loss.scale);
  r.Number("window.chi2_stereo", 0.1, 1000.0, &w->chi2_stereo);
  r.Number("window.chi2_mono", 0.1, 1000.0, &w->chi2_mono);
  r.Number("window.min_tracked_ratio", 0.0, 1.0, &w->min_tracked_ratio);
  r.Number("window.min_parallax_px", 0.0, 1000.0, &w->min_parallax_px);
  r.Integer("window.max_frame_gap", 1, 10000, &w->max_frame_gap);
  r.Integer("window.min_tracked", 3, static_cast<double>(kMaxFeatures), &w->min_tracked);
  r.Number("window.min_inlier_fraction", 0.0, 1.0, &w->min_inlier_fraction);
  r.Number("window.max_motion_chi2", 0.0, 1e6, &w->max_motion_chi2);
  r.Number("window.min_depth_m", 0.01, 1000.0, &w->min_depth_m);
  r.Number("window.max_depth_m", 0.1, 10000.0, &w->max_depth_m);
  r.Number("window.motion_sigma_t", 1e-4, 100.0, &w->motion_sigma_t);
  r.Number("window.motion_sigma_r", 1e-4, 100.0, &w->motion_sigma_r);
  r.Integer("window.tracking_iterations", 1, 100, &w->tracking_iterations);
  r.Bool("window.keep_tracked_landmarks", &w->keep_tracked_landmarks);
  r.Bool("window.carry_observations", &w->carry_observations);
  r.Number("window.carry_weight", 1e-3, 1.0, &w->carry_weight);
  r.Number("window.carry_max_depth_m", 0.1, 10000.0, &w->carry_max_depth_m);
  r.Number("window.attach_chi2_scale", 1.0, 1000.0, &w->attach_chi2_scale);
  r.Integer("solver.max_iterations", 1, 100, &w->window_solver.max_iterations);
}

// frontend.*: detection, tracking, stereo matching and the image checks.
void ReadFrontendKeys(Reader& r, frontend::FrontendConfig* f) {
  static const char* const kDetectors[] = {"fast", "shi_tomasi", nullptr};
  r.Choice("frontend.detector", kDetectors, &f->detector);
  r.Integer("frontend.grid_cell_px", 8, 256, &f->grid_cell_px);
  r.Integer("frontend.fast_threshold", 1, 255, &f->fast_threshold);
  r.Integer("frontend.pyramid_levels", 1, frontend::kMaxPyramidLevels, &f->pyramid_levels);
  r.Integer("frontend.max_disparity_px", 8, 512, &f->stereo.max_disparity_px);
  r.Number("frontend.ransac_threshold_px", 0.1, 50.0, &f->ransac_threshold_px);
  r.Bool("frontend.reprediction", &f->reprediction);
  r.Bool("frontend.predicted_scale", &f->predicted_scale);
  r.Bool("frontend.predicted_disparity", &f->predicted_disparity);
  r.Integer("frontend.mono_depth_radius_px", 0, 4096, &f->mono_depth_radius_px);
  r.Bool("frontend.anchor_refinement", &f->anchor_refinement);
  r.Bool("frontend.relocalisation", &f->relocalisation);
  r.Integer("frontend.relocalisation_min_inliers", 6, 300, &f->relocalisation_min_inliers);
  r.Integer("frontend.map_capacity", 0, 4096, &f->map_capacity);
  r.Integer("frontend.map_search_radius_px", 2, 128, &f->map_search_radius_px);
  r.Integer("frontend.max_tracks", 1, static_cast<double>(kMaxFeatures), &f->max_tracks);
  r.Integer("frontend.max_lk_iterations", 88, 1e6, &f->max_lk_iterations);
  r.Integer("frontend.max_detect_cells", 1, 4096, &f->max_detect_cells);
  r.Integer("frontend.max_zncc_evaluations", 1024, 1e6, &f->max_zncc_evaluations);
  r.Integer("frontend.max_ransac_iterations", 16, 192, &f->max_ransac_iterations);
  r.Integer("frontend.max_map_searches", 1, 4096, &f->max_map_searches);
  double contrast = static_cast<double>(f->min_contrast), clipped = static_cast<double>(f->max_clipped_fraction);
  r.Number("frontend.min_contrast", 0.0, 128.0, &contrast);
  r.Number("frontend.max_clipped_fraction", 0.0, 1.0, &clipped);
  f->min_contrast = static_cast<float>(contrast);
  f->max_clipped_fraction = static_cast<float>(clipped);
}

// loop.*: the real-time loop.
void ReadLoopKeys(Reader& r, LoopConfig* l) {
  r.Integer("loop.max_frames", 0, 1e12, &l->max_frames);
  r.Number("loop.budget_ms", 0.0, 10000.0, &l->budget_ms);
  r.Number("loop.solver_reserve_ms", 0.0, 1000.0, &l->solver_reserve_ms);
  r.Number("loop.wait_timeout_ms", 1.0, 10000.0, &l->wait_timeout_ms);
  r.Number("loop.health_period_s", 0.0, 3600.0, &l->health_period_s);
  r.Number("loop.progress_period_s", 0.0, 3600.0, &l->progress_period_s);
  r.Integer("loop.reinit_after_degraded", 1, 1e6, &l->reinit_after_degraded);
  r.Bool("loop.drop_late_frames", &l->drop_late_frames);
  r.Bool("loop.charge_processing_time", &l->charge_processing_time);
  r.Bool("loop.realtime", &l->realtime);
  r.Bool("loop.deterministic", &l->deterministic);
  r.Bool("loop.mlockall", &l->mlockall);
  r.Integer("loop.realtime_priority", 0, 99, &l->realtime_priority);
  r.Integer("loop.max_consecutive_errors", 1, 1e6, &l->max_consecutive_errors);
}

// output.*: where the trajectory and the report go.
void ReadOutputKeys(Reader& r, OutputConfig* o) {
  r.Text("output.directory", o->directory, sizeof(Path));
  r.Bool("output.trajectory_to_stdout", &o->trajectory_to_stdout);
  r.Bool("output.write_report", &o->write_report);
  r.Bool("output.quiet", &o->quiet);
  r.Integer("output.record_capacity", 0, 1e7, &o->record_capacity);
}

// record.*: the EuRoC folder the delivered pairs also go to (recorder.hpp).
void ReadRecordKeys(Reader& r, RecordConfig* rec) {
  r.Text("record.directory", rec->directory, sizeof(Path));
  r.Integer("record.queue_slots", drivers::kMinRecordSlots, drivers::kMaxRecordSlots, &rec->queue_slots);
  static const char* const kPng[] = {"none", "fast", "small", nullptr};
  r.Choice("record.png_compression", kPng, &rec->png_compression);
}

// sim.*: the simulated rig's scenario and its injected faults.
void ReadSimKeys(Reader& r, SimBoardConfig* s) {
  static const char* const kScenarios[] = {"corridor_loop", "outdoor_drive", "aggressive_rotation",
                                           "pure_rotation", "textureless", "standing_still", "leave_view",
                                           "spin_180", "texture_rich", "hallway", nullptr};
  r.Choice("sim.scenario", kScenarios, &s->scenario);
  r.Integer("sim.world_seed", 0, kMaxU32, &s->world_seed);
  r.Integer("sim.noise_amplitude", 0, 64, &s->noise_amplitude);
  r.Bool("sim.external_trigger", &s->external_trigger);
  r.Integer("sim.faults.seed", 0, kMaxU32, &s->fault_seed);
  r.Number("sim.faults.drop_left", 0.0, 1.0, &s->drop_left);
  r.Number("sim.faults.drop_right", 0.0, 1.0, &s->drop_right);
  r.Number("sim.faults.drop_both", 0.0, 1.0, &s->drop_both);
  r.Number("sim.faults.missed_pulse", 0.0, 1.0, &s->missed_pulse);
  r.Number("sim.faults.duplicate_buffer", 0.0, 1.0, &s->duplicate_buffer);
  r.Number("sim.faults.black_frame", 0.0, 1.0, &s->black_frame);
  r.Number("sim.faults.saturated_frame", 0.0, 1.0, &s->saturated_frame);
  r.Number("sim.faults.timestamp_jump", 0.0, 1.0, &s->timestamp_jump);
  r.Integer("sim.faults.timestamp_jitter_ns", 0, 10000000, &s->timestamp_jitter_ns);
  r.Integer("sim.faults.vanish_at_pulse", -1, 1e9, &s->vanish_at_pulse);
  r.Integer("sim.faults.vanish_pulses", 0, 1e6, &s->vanish_pulses);
  r.Integer("sim.faults.kidnap_at_frame", -1, 1e9, &s->kidnap_at_frame);
  r.Number("sim.faults.kidnap_jump_s", -1e6, 1e6, &s->kidnap_jump_s);
}

// replay.*: the dataset the replay board reads.
void ReadReplayKeys(Reader& r, ReplayBoardConfig* p) {
  static const char* const kDatasets[] = {"euroc", "kitti", nullptr};
  int dataset = p->kitti ? 1 : 0;
  r.Choice("replay.dataset", kDatasets, &dataset);
  p->kitti = dataset == 1;
  r.Text("replay.root", p->root, sizeof(Path));
  r.Text("replay.ground_truth", p->ground_truth, sizeof(Path));
  r.Number("replay.kitti_rate_hz", 0.1, 1000.0, &p->kitti_rate_hz);
}

// What no single key can check: the depth range, the replay's folder, WindowConfig::Validate.
Status CheckCrossFields(Reader& r, const AppConfig& c) {
  const WindowConfig& w = c.window;
  if (!(w.min_depth_m < w.max_depth_m)) {
    r.FailPlain(Status(StatusCode::kOutOfRange, "must be below window.max_depth_m", "window.min_depth_m"),
                "must be below window.max_depth_m");
    return r.status();
  }
  if (c.board == BoardKind::kReplay && c.replay.root[0] == '\0') {
    r.FailPlain(Status(StatusCode::kNotFound, "missing key", "replay.root"),
                "board 'replay' needs replay.root (the dataset folder)");
    return r.status();
  }
  const Status wv = w.Validate();
  if (!wv.ok()) {
    r.FailPlain(wv, wv.message());
    return wv;
  }
  return Status::Ok();
}

}  // namespace

Status ParseConfig(const ConfigTree& tree, AppConfig* out, ConfigError* error) noexcept {
  AppConfig c = *out;
  Reader r(tree, error);
  static const char* const kBoards[] = {"sim", "replay", "linux", nullptr};
  r.Choice("board", kBoards, &c.board);
  ReadCameraKeys(r, &c);
  ReadCalibrationKeys(r, &c);
  ReadWindowKeys(r, &c.window);
  ReadFrontendKeys(r, &c.frontend);
  ReadLoopKeys(r, &c.loop);
  ReadOutputKeys(r, &c.output);
  ReadRecordKeys(r, &c.record);
  ReadSimKeys(r, &c.sim);
  ReadReplayKeys(r, &c.replay);
  config_detail::ReadLinuxKeys(r, &c.linux_board);
  config_detail::ReadMavlinkKeys(r, &c.mavlink);
  config_detail::ReadTimingKeys(r, &c.timing);
  config_detail::ReadLoopClosureKeys(r, &c.loop_closure);
  if (!r.status().ok()) return r.status();
  if (const ConfigEntry* e = tree.FirstUnused()) {
    r.FailPlain(Status(StatusCode::kInvalidArgument, "unknown key", e->key),
                "unknown key (a typo? every key is listed in docs/configuration.md)");
    return r.status();
  }
  const Status cross = CheckCrossFields(r, c);
  if (!cross.ok()) return cross;
  const Status fits = config_detail::CheckTimingTarget(r, c);
  if (!fits.ok()) return fits;
  *out = c;
  return Status::Ok();
}

Status LoadConfig(const char* path, ConfigTree* tree, AppConfig* out, ConfigError* error) noexcept {
  const Status s = tree->Load(path);
  if (!s.ok()) {
    if (error != nullptr) {
      if (tree->failed_path()[0] != '\0') {
        FormatTo(error->text, sizeof(error->text), "%s: include '%s': %s", path, tree->failed_path(), s.message());
      } else {
        FormatTo(error->text, sizeof(error->text), "%s: %s", path, s.message());
      }
    }
    return s;
  }
  return ParseConfig(*tree, out, error);
}

Status LoadKalibrCamchain(const char* path, ConfigTree* scratch, StereoCalibration* out, ConfigError* error) noexcept {
  const Status s = scratch->Load(path);
  if (!s.ok()) {
    if (error != nullptr) FormatTo(error->text, sizeof(error->text), "%s: %s", path, s.message());
    return s;
  }
  Reader r(*scratch, error);
  StereoCalibration c;
  const char* const cams[2] = {"cam0", "cam1"};
  PinholeCamera* pins[2] = {&c.left, &c.right};
  for (int i = 0; i < 2; ++i) {
    char key[64];
    char text[64] = "";
    FormatTo(key, sizeof(key), "%s.camera_model", cams[i]);
    const ConfigEntry* model = scratch->Find(key);
    if (model == nullptr || std::strcmp(model->text, "pinhole") != 0) {
      r.FailPlain(Status(StatusCode::kNotSupported, "only the pinhole camera model is supported",
                         i == 0 ? "cam0.camera_model" : "cam1.camera_model"),
                  "camera_model must be 'pinhole'");
      return r.status();
    }
    FormatTo(key, sizeof(key), "%s.distortion_model", cams[i]);
    const ConfigEntry* dm = scratch->Find(key);
    // Kalibr's pinhole-radtan and pinhole-equi (Kannala-Brandt k1..k4) models.
    const bool equi = dm != nullptr && std::strcmp(dm->text, "equidistant") == 0;
    if (dm != nullptr && !equi && std::strcmp(dm->text, "radtan") != 0 && std::strcmp(dm->text, "none") != 0) {
      r.FailPlain(Status(StatusCode::kNotSupported, "only radtan and equidistant distortion are supported",
                         i == 0 ? "cam0.distortion_model" : "cam1.distortion_model"),
                  "distortion_model must be 'radtan', 'equidistant' (or 'none')");
      return r.status();
    }
    (void)text;
    double k[4], d[4] = {0, 0, 0, 0}, res[2];
    FormatTo(key, sizeof(key), "%s.intrinsics", cams[i]);
    if (!r.Numbers(i == 0 ? "cam0.intrinsics" : "cam1.intrinsics", 4, k)) {
      if (r.status().ok()) r.FailPlain(Status(StatusCode::kNotFound, "missing key", i == 0 ? "cam0.intrinsics" : "cam1.intrinsics"), "missing");
      return r.status();
    }
    if (dm != nullptr && (equi || std::strcmp(dm->text, "radtan") == 0)) {
      if (!r.Numbers(i == 0 ? "cam0.distortion_coeffs" : "cam1.distortion_coeffs", 4, d)) {
        if (r.status().ok()) r.FailPlain(Status(StatusCode::kNotFound, "missing key", i == 0 ? "cam0.distortion_coeffs" : "cam1.distortion_coeffs"), "missing");
        return r.status();
      }
    }
    if (!r.Numbers(i == 0 ? "cam0.resolution" : "cam1.resolution", 2, res)) {
      if (r.status().ok()) r.FailPlain(Status(StatusCode::kNotFound, "missing key", i == 0 ? "cam0.resolution" : "cam1.resolution"), "missing");
      return r.status();
    }
    PinholeCamera& p = *pins[i];
    p.fx = k[0];
    p.fy = k[1];
    p.cx = k[2];
    p.cy = k[3];
    p.k1 = d[0];
    p.k2 = d[1];
    if (equi) {
      p.model = DistortionModel::kEquidistant;
      p.k3 = d[2];
      p.k4 = d[3];
    } else {
      p.p1 = d[2];
      p.p2 = d[3];
    }
    p.width = static_cast<int>(res[0]);
    p.height = static_cast<int>(res[1]);
  }
  double m[16];
  // T_cn_cnm1 maps cam0 coordinates into cam1 coordinates: that is T_right_left.
  if (!r.Numbers("cam1.T_cn_cnm1", 16, m)) {
    if (r.status().ok()) r.FailPlain(Status(StatusCode::kNotFound, "missing key", "cam1.T_cn_cnm1"), "the stereo extrinsic is missing");
    return r.status();
  }
  if (!ToSE3(m, &c.T_right_left)) {
    r.FailPlain(Status(StatusCode::kInvalidArgument, "not a rigid transform", "cam1.T_cn_cnm1"),
                "a 4x4 [R t; 0 0 0 1] with R a rotation");
    return r.status();
  }
  // T_cam_imu maps IMU (body) coordinates into the camera: T_body_cam is its inverse.
  SE3 T_cam_imu;
  if (r.Has("cam0.T_cam_imu") && r.Numbers("cam0.T_cam_imu", 16, m) && ToSE3(m, &T_cam_imu)) {
    c.T_body_left = T_cam_imu.Inverse();
    c.T_body_right = c.T_body_left * c.T_right_left.Inverse();
  }
  // Keys Kalibr writes that swba does not need.
  for (const char* k : {"cam0.cam_overlaps", "cam1.cam_overlaps", "cam0.rostopic", "cam1.rostopic",
                        "cam1.T_cam_imu", "cam0.timeshift_cam_imu", "cam1.timeshift_cam_imu"}) {
    (void)scratch->Find(k);
  }
  if (!r.status().ok()) return r.status();
  if (const ConfigEntry* e = scratch->FirstUnused()) {
    r.FailPlain(Status(StatusCode::kInvalidArgument, "unknown key", e->key), "unknown key in a camchain.yaml");
    return r.status();
  }
  const Status v = c.Validate();
  if (!v.ok()) {
    if (error != nullptr) FormatTo(error->text, sizeof(error->text), "%s: %s: %s", path, v.key() ? v.key() : "", v.message());
    return v;
  }
  *out = c;
  return Status::Ok();
}

Status ResolveCalibration(AppConfig* config, ConfigTree* scratch, ConfigError* error) noexcept {
  CalibrationConfig& cal = config->calibration;
  auto fail = [&](const Status& st, const char* what, const char* detail) {
    if (error != nullptr) {
      FormatTo(error->text, sizeof(error->text), "%s: %s%s%s", what, st.key() ? st.key() : "",
               st.key() ? ": " : "", detail);
    }
    return st;
  };
  const char* source = CalibrationSourceName(cal.source);
  if (cal.source != CalibrationSource::kBoard && cal.source != CalibrationSource::kInline) {
    const bool euroc = cal.source == CalibrationSource::kEuroc;
    if (cal.file[0] == '\0' || (euroc && cal.file_right[0] == '\0')) {
      const char* key = cal.file[0] == '\0' ? "calibration.file" : "calibration.file_right";
      if (error != nullptr) {
        FormatTo(error->text, sizeof(error->text), "%s: calibration.source '%s' needs %s", key, source,
                 euroc ? "calibration.file and calibration.file_right (cam0 and cam1 sensor.yaml)"
                 : cal.source == CalibrationSource::kKalibr ? "calibration.file (a Kalibr camchain.yaml)"
                 : cal.source == CalibrationSource::kKitti  ? "calibration.file (a KITTI calib.txt)"
                                                            : "calibration.file (an OpenCV stereo calibration YAML)");
      }
      return Status(StatusCode::kInvalidArgument, "missing calibration file", key);
    }
  }
  StereoCalibration c;
  Status s;
  switch (cal.source) {
    case CalibrationSource::kBoard:
      return Status::Ok();
    case CalibrationSource::kInline:
      c = cal.inline_calibration;
      // A camera's own check names its field (intrinsics, distortion_coefficients); the
      // config key is calibration.<side>.intrinsics or .distortion.
      for (int side = 0; side < 2; ++side) {
        s = side == 0 ? c.left.Validate() : c.right.Validate();
        if (s.ok()) continue;
        const bool intr = s.key() != nullptr && std::strcmp(s.key(), "intrinsics") == 0;
        static const char* const kKeys[2][2] = {{"calibration.left.distortion", "calibration.left.intrinsics"},
                                                {"calibration.right.distortion", "calibration.right.intrinsics"}};
        const char* key = kKeys[side][intr ? 1 : 0];
        if (error != nullptr) {
          FormatTo(error->text, sizeof(error->text), "%s: %s (element %d)", key, s.message(), s.index());
        }
        return Status(s.code(), s.message(), key, s.index());
      }
      s = c.Validate();
      if (!s.ok()) return fail(s, "calibration", s.message());
      break;
    case CalibrationSource::kKalibr:
      if (error != nullptr) error->text[0] = '\0';
      s = LoadKalibrCamchain(cal.file, scratch, &c, error);
      if (s.code() == StatusCode::kNotFound && s.key() == nullptr) {
        if (error != nullptr) {
          FormatTo(error->text, sizeof(error->text), "calibration.file = '%.200s': cannot open the file", cal.file);
        }
        return Status(StatusCode::kNotFound, "cannot open the calibration file", "calibration.file");
      }
      if (!s.ok()) return s;
      c.rate_hz = config->fps;
      break;
    case CalibrationSource::kEuroc:
      s = LoadEurocStereoCalibration(cal.file, cal.file_right, &c);
      break;
    case CalibrationSource::kKitti:
      s = LoadKittiCalibration(cal.file, config->width, config->height, &c);
      break;
    case CalibrationSource::kOpenCv:
    case CalibrationSource::kOpenCvFisheye:
      s = LoadOpenCvStereoCalibration(
          cal.file, cal.source == CalibrationSource::kOpenCv ? OpenCvModel::kRadTan : OpenCvModel::kFisheye,
          config->width, config->height, &c);
      c.rate_hz = config->fps;
      break;
  }
  if (!s.ok()) {
    char what[320];
    FormatTo(what, sizeof(what), "calibration.file = '%.200s' (%s)", cal.file, source);
    (void)fail(s, what, s.message());
    // The file loader's key names the field inside the file (in the text); the config's key
    // is calibration.file.
    return Status(s.code(), s.message(), "calibration.file");
  }
  cal.inline_calibration = c;
  return Status::Ok();
}

}  // namespace swba::app
