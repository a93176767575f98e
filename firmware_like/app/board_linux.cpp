// Board "linux": two V4L2 cameras (mmap capture) and, in external-trigger mode, a libgpiod
// output line that fires both exposures. The calibration comes from the config (inline,
// Kalibr camchain, EuRoC sensor.yaml pair or KITTI calib.txt): a real camera does not know it.
#include <cstdio>

#include "drivers/linux/linux_rig.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/board_linux.hpp"
#include "firmware_like/app/text.hpp"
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
    LinuxBoardSetup setup;
    SWBA_RETURN_IF_ERROR(LinuxBoardSetupFor(config, &setup));
    drivers::LinuxRig& rig = rig_.Emplace(setup.rig);
    SWBA_RETURN_IF_ERROR(rig.Open());
    SWBA_RETURN_IF_ERROR(rig.Configure(setup.camera));
    FormatTo(description_, sizeof(description_), "linux: %s + %s, %s %dx%d at %.0f Hz, %s", lc.left_device,
             lc.right_device, hal::PixelFormatName(lc.pixel_format), config.width, config.height, config.fps,
             lc.external_trigger ? "gpio trigger" : "free-running");
    return Status::Ok();
  }
  // Trigger, then cameras; Stop: the trigger if it still runs, then the cameras
  // (drivers::CameraRig), so App::Run's Stop/Start recovery restarts both.
  Status Start() noexcept override { return rig_->Start(); }
  void StopTrigger() noexcept override { rig_->StopTrigger(); }
  Status Stop() noexcept override { return rig_->Stop(); }
  hal::StereoCamera& camera() noexcept override { return rig_->camera(); }
  const hal::Clock& clock() const noexcept override { return rig_->clock(); }
  const StereoCalibration& calibration() const noexcept override { return calibration_; }
  std::uint64_t trigger_pulses() const noexcept override {
    return rig_ && rig_->trigger() != nullptr ? rig_->trigger()->Stats().pulses_issued : 0;
  }
  const char* description() const noexcept override { return description_; }

 private:
  StaticSlot<drivers::LinuxRig> rig_;
  StereoCalibration calibration_;
  char description_[400] = {};
};

LinuxBoardImpl g_linux_board;

}  // namespace

Status LinuxBoardSetupFor(const AppConfig& config, LinuxBoardSetup* out) noexcept {
  const LinuxBoardConfig& lc = config.linux_board;
  LinuxBoardSetup s;
  drivers::LinuxRigConfig& rc = s.rig;
  rc.external_trigger = lc.external_trigger;
  rc.trigger.chip_path = lc.trigger_chip;
  rc.trigger.line_offset = lc.trigger_line;
  rc.trigger.realtime_priority = lc.trigger_priority;
  rc.camera.left_path = lc.left_device;
  rc.camera.right_path = lc.right_device;
  rc.camera.v4l2_buffers = lc.v4l2_buffers;
  rc.camera.trigger_control_id = lc.trigger_control_id;
  hal::CameraConfig& cc = s.camera;
  cc.format = lc.pixel_format;
  cc.width = config.width;
  cc.height = config.height;
  cc.fps = config.fps;
  cc.trigger_mode = lc.external_trigger ? hal::TriggerMode::kExternal : hal::TriggerMode::kFreeRunning;
  *out = s;
  return Status::Ok();
}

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
