// Board "replay": a recorded EuRoC (ASL) or KITTI odometry sequence, or the frame spool
// swba_replay writes from a ROS bag, played through the same loop. Its clock is virtual: it
// follows the recording's stamps, plus the processing time the loop charges, so frame
// dropping behaves as it would on the board at that rate.
// With loop.realtime the frames are also paced against the wall clock.
#include <cstdio>
#include <cstring>

#include "drivers/replay/dataset_replay.hpp"
#include "drivers/sim/sim_clock.hpp"
#include "firmware_like/app/text.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/static_slot.hpp"
#include "firmware_like/app/wall_pacer.hpp"

namespace swba::app {
namespace {

// The dataset as a camera whose WaitPair moves the virtual clock (and paces, when asked).
class PacedReplay final : public hal::StereoCamera {
 public:
  void Bind(drivers::DatasetReplay* replay, drivers::SimClock* clock, bool realtime) noexcept {
    replay_ = replay;
    clock_ = clock;
    realtime_ = realtime;
    pacer_.Restart();  // pacing starts over with the next recording
  }
  Status Open() noexcept override { return replay_->Open(); }
  Status Configure(const hal::CameraConfig& c) noexcept override { return replay_->Configure(c); }
  Status Start() noexcept override { return replay_->Start(); }
  Status Stop() noexcept override { return replay_->Stop(); }
  void Close() noexcept override { replay_->Close(); }
  Status WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept override {
    const Status s = replay_->WaitPair(timeout_ns, out);
    if (!s.ok()) return s;
    const std::int64_t stamp = out->left_meta.timestamp_ns;
    if (realtime_) pacer_.PaceTo(stamp);
    clock_->Set(stamp);  // the virtual clock follows the recording (never backwards)
    return s;
  }
  Status Release(const hal::StereoFrame& f) noexcept override { return replay_->Release(f); }
  hal::CameraStats Stats() const noexcept override { return replay_->Stats(); }
  hal::CameraConfig Config() const noexcept override { return replay_->Config(); }

 private:
  drivers::DatasetReplay* replay_ = nullptr;
  drivers::SimClock* clock_ = nullptr;
  bool realtime_ = false;
  WallPacer pacer_;
};

SE3 FromRowMajor(const double m[16]) noexcept {
  Mat3 R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = m[4 * i + j];
  }
  return SE3(SO3::FromMatrix(R), Vec3(m[3], m[7], m[11]));
}

class ReplayBoardImpl final : public Board {
 public:
  const char* name() const noexcept override { return "replay"; }

  Status Init(const AppConfig& config) noexcept override {
    const ReplayBoardConfig& rc = config.replay;
    drivers::ReplayConfig c;
    c.kind = rc.spool ? drivers::DatasetKind::kSpool : rc.kitti ? drivers::DatasetKind::kKitti : drivers::DatasetKind::kEuroc;
    if (rc.spool && config.calibration.source == CalibrationSource::kBoard) {
      return Status(StatusCode::kInvalidArgument,
                    "a ROS bag carries no stereo calibration: set calibration.source (inline, kalibr, euroc, kitti)",
                    "calibration.source");
    }
    c.root = rc.root;
    c.kitti_rate_hz = rc.kitti_rate_hz;
    c.playback.stride = rc.stride;
    c.playback.start = rc.start;
    c.playback.order = static_cast<drivers::PlaybackOrder>(rc.order);
    c.playback.gain = rc.gain;
    FormatTo(gt_path_, sizeof(gt_path_), "%s", rc.ground_truth);
    if (gt_path_[0] == '\0' && !rc.kitti && !rc.spool) {
      // The layout of ../shared/data: the OpenVINS ground truth beside mav0/.
      // Else EuRoC's own ground-truth csv (swba's recordings of the sim rig write one).
      static const char* const kDefaults[] = {"groundtruth_openvins/V1_01_easy.txt",
                                              "mav0/state_groundtruth_estimate0/data.csv"};
      for (const char* name : kDefaults) {
        FormatTo(gt_path_, sizeof(gt_path_), "%s/%s", rc.root, name);
        std::FILE* probe = std::fopen(gt_path_, "r");
        if (probe != nullptr) {
          std::fclose(probe);
          break;
        }
        gt_path_[0] = '\0';
      }
    }
    c.ground_truth_path = gt_path_[0] != '\0' ? gt_path_ : nullptr;
    drivers::DatasetReplay& replay = replay_.Emplace(c);
    replay_ptr_ = &replay;
    clock_.Reset(0);  // this object is static: a second Init must not inherit the last run's time
    paced_.Bind(&replay, &clock_, config.loop.realtime);
    SWBA_RETURN_IF_ERROR(replay.Open());
    SWBA_RETURN_IF_ERROR(replay.Configure(replay.NativeConfig()));
    if (config.calibration.source == CalibrationSource::kBoard) {
      char a[300], b[300];
      if (rc.kitti) {
        FormatTo(a, sizeof(a), "%s/calib.txt", rc.root);
        SWBA_RETURN_IF_ERROR(LoadKittiCalibration(a, replay.calibration().width, replay.calibration().height,
                                                  &calibration_));
      } else {
        FormatTo(a, sizeof(a), "%s/mav0/cam0/sensor.yaml", rc.root);
        FormatTo(b, sizeof(b), "%s/mav0/cam1/sensor.yaml", rc.root);
        SWBA_RETURN_IF_ERROR(LoadEurocStereoCalibration(a, b, &calibration_));
      }
    } else {
      calibration_ = config.calibration.inline_calibration;
    }
    if (calibration_.rate_hz <= 0.0) calibration_.rate_hz = replay.calibration().rate_hz;
    // A spool has no sensor.yaml: the body-to-left-camera transform is the calibration's.
    T_bs_left_ = rc.spool ? calibration_.T_body_left : FromRowMajor(replay.calibration().t_bs_left);
    FormatTo(description_, sizeof(description_), "replay: %s %s, %zu pairs, %dx%d%s%s",
                  rc.spool ? "rosbag" : rc.kitti ? "KITTI" : "EuRoC", rc.spool ? rc.source : rc.root,
                  replay.pair_count(), replay.calibration().width,
                  replay.calibration().height, replay.ground_truth_count() > 0 ? ", ground truth " : ", no ground truth",
                  replay.ground_truth_count() > 0 ? (rc.kitti ? "poses.txt" : gt_path_) : "");
    if (!c.playback.identity()) {
      const std::size_t used = std::strlen(description_);
      FormatTo(description_ + used, sizeof(description_) - used, "; playing %zu: stride %u, start %u, %s, gain %g",
               replay.played_count(), c.playback.stride, c.playback.start, drivers::PlaybackOrderName(c.playback.order),
               c.playback.gain);
    }
    return Status::Ok();
  }
  Status Start() noexcept override { return replay_ptr_->Start(); }
  void StopTrigger() noexcept override {}
  Status Stop() noexcept override { return replay_ptr_->Stop(); }
  hal::StereoCamera& camera() noexcept override { return paced_; }
  const hal::Clock& clock() const noexcept override { return clock_; }
  bool virtual_time() const noexcept override { return true; }
  void ChargeProcessing(std::int64_t ns) noexcept override { clock_.Advance(ns); }
  const StereoCalibration& calibration() const noexcept override { return calibration_; }
  bool GroundTruth(const hal::StereoFrame& frame, SE3* T_wc) const noexcept override {
    drivers::GroundTruthPose p;
    // By the recorded stamp: a reordered playback synthesises the frame's timestamp.
    if (!replay_ptr_->GroundTruthAt(replay_ptr_->RecordedStamp(frame), 5000000, &p).ok()) return false;
    const Quat q(p.orientation_xyzw[3], p.orientation_xyzw[0], p.orientation_xyzw[1], p.orientation_xyzw[2]);
    const SE3 T(SO3::FromQuaternion(q.normalized()), Vec3(p.position_m[0], p.position_m[1], p.position_m[2]));
    // EuRoC stores the body (IMU) pose: the left camera is body * T_BS(cam0).
    *T_wc = replay_ptr_->ground_truth_frame() == drivers::GroundTruthFrame::kBody ? T * T_bs_left_ : T;
    return true;
  }
  const char* description() const noexcept override { return description_; }

 private:
  StaticSlot<drivers::DatasetReplay> replay_;
  drivers::DatasetReplay* replay_ptr_ = nullptr;
  PacedReplay paced_;
  drivers::SimClock clock_{0};  // virtual: the recording's stamps plus charged processing
  StereoCalibration calibration_;
  SE3 T_bs_left_;
  char gt_path_[300] = {};
  char description_[400] = {};
};

ReplayBoardImpl g_replay_board;

}  // namespace

Board* ReplayBoard() noexcept { return &g_replay_board; }

}  // namespace swba::app
