// Board "linux": two V4L2 cameras (mmap capture) and, in external-trigger mode, a libgpiod
// output line that fires both exposures. The calibration comes from the config (inline,
// Kalibr camchain, EuRoC sensor.yaml pair or KITTI calib.txt): a real camera does not know it.
#include <cstdio>

#include "drivers/linux/gpiod_trigger.hpp"
#include "drivers/linux/monotonic_clock.hpp"
#include "drivers/linux/v4l2_stereo_camera.hpp"
#include "firmware_like/app/text.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/static_slot.hpp"

namespace swba::app {
namespace {

class LinuxBoardImpl final : public Board {
 public:
  const char* name() const noexcept override { return "linux"; }

  Status Init(const AppConfig& config) noexcept override {
    const LinuxBoardConfig& lc = config.linux_board;
    if (config.calibration.source == CalibrationSource::kBoard) {
      return Status(StatusCode::kInvalidArgument,
                    "board 'linux' needs a calibration: source inline, kalibr, euroc or kitti",
                    "calibration.source");
    }
    calibration_ = config.calibration.inline_calibration;
    hal::TriggerOutput* trigger = nullptr;
    if (lc.external_trigger) {
      drivers::GpiodTriggerConfig tc;
      tc.chip_path = lc.trigger_chip;
      tc.line_offset = lc.trigger_line;
      tc.realtime_priority = lc.trigger_priority;
      drivers::GpiodTrigger& t = trigger_.Emplace(tc);
      SWBA_RETURN_IF_ERROR(t.Open());
      hal::TriggerConfig trc;
      trc.rate_hz = config.fps;
      SWBA_RETURN_IF_ERROR(t.Configure(trc));
      trigger = &t;
    }
    drivers::V4l2StereoConfig vc;
    vc.left_path = lc.left_device;
    vc.right_path = lc.right_device;
    vc.v4l2_buffers = lc.v4l2_buffers;
    vc.trigger_control_id = lc.trigger_control_id;
    if (!lc.external_trigger) vc.sync.mode = hal::TriggerMode::kFreeRunning;
    drivers::V4l2StereoCamera& cam = camera_.Emplace(vc, &clock_, trigger);
    SWBA_RETURN_IF_ERROR(cam.Open());
    hal::CameraConfig cc;
    cc.width = config.width;
    cc.height = config.height;
    cc.fps = config.fps;
    cc.trigger_mode = lc.external_trigger ? hal::TriggerMode::kExternal : hal::TriggerMode::kFreeRunning;
    SWBA_RETURN_IF_ERROR(cam.Configure(cc));
    FormatTo(description_, sizeof(description_), "linux: %s + %s, %dx%d at %.0f Hz, %s", lc.left_device,
                  lc.right_device, config.width, config.height, config.fps,
                  lc.external_trigger ? "gpio trigger" : "free-running");
    return Status::Ok();
  }
  Status Start() noexcept override {
    if (trigger_) SWBA_RETURN_IF_ERROR(trigger_->Start());
    return camera_->Start();
  }
  void StopTrigger() noexcept override {
    if (trigger_) (void)trigger_->Stop();
  }
  Status Stop() noexcept override { return camera_->Stop(); }
  hal::StereoCamera& camera() noexcept override { return *camera_.get(); }
  const hal::Clock& clock() const noexcept override { return clock_; }
  const StereoCalibration& calibration() const noexcept override { return calibration_; }
  std::uint64_t trigger_pulses() const noexcept override { return trigger_ ? trigger_->Stats().pulses_issued : 0; }
  const char* description() const noexcept override { return description_; }

 private:
  drivers::MonotonicClock clock_;
  StaticSlot<drivers::GpiodTrigger> trigger_;
  StaticSlot<drivers::V4l2StereoCamera> camera_;
  StereoCalibration calibration_;
  char description_[400] = {};
};

LinuxBoardImpl g_linux_board;

}  // namespace

Board* LinuxBoard() noexcept { return &g_linux_board; }

Board* BoardFor(BoardKind kind) noexcept {
  switch (kind) {
    case BoardKind::kSim: return SimBoard();
    case BoardKind::kReplay: return ReplayBoard();
    case BoardKind::kLinux: return LinuxBoard();
  }
  return nullptr;
}

}  // namespace swba::app
