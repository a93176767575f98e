// LinuxRig: the Linux board's devices wired as one rig — two V4L2 cameras (V4l2StereoCamera),
// in external-trigger mode the libgpiod trigger line that fires them (GpiodTrigger), and
// CLOCK_MONOTONIC. The Linux counterpart of SimRig: Open -> Configure -> Start -> ... ->
// StopTrigger -> (drain) -> Stop -> [Start ...] -> Close, sequenced by CameraRig, so a Stop
// followed by a Start restarts the trigger and the cameras alike.
#pragma once

#include "common/status.hpp"
#include "drivers/linux/gpiod_trigger.hpp"
#include "drivers/linux/monotonic_clock.hpp"
#include "drivers/linux/v4l2_stereo_camera.hpp"
#include "drivers/support/camera_rig.hpp"
#include "hal/stereo_camera.hpp"
#include "hal/trigger_output.hpp"

namespace swba::drivers {

struct LinuxRigConfig {
  V4l2StereoConfig camera;
  bool external_trigger = true;   // false: no trigger line, frames paired by timestamp
  GpiodTriggerConfig trigger;
  std::int64_t pulse_width_ns = 1000000;  // trigger high time [ns]; the rate is the camera's fps
};

class LinuxRig {
 public:
  explicit LinuxRig(const LinuxRigConfig& config) noexcept
      : config_(config), trigger_(config.trigger),
        camera_(config.camera, &clock_, config.external_trigger ? &trigger_ : nullptr) {
    rig_.Attach(&camera_, config.external_trigger ? &trigger_ : nullptr);
  }
  LinuxRig(const LinuxRig&) = delete;
  LinuxRig& operator=(const LinuxRig&) = delete;

  // The trigger line (external mode), then both capture nodes.
  Status Open() noexcept {
    if (config_.external_trigger) SWBA_RETURN_IF_ERROR(trigger_.Open());
    return camera_.Open();
  }
  // The trigger at the camera's frame rate (external mode), then the cameras. The camera
  // config's trigger mode follows external_trigger.
  Status Configure(const hal::CameraConfig& config) noexcept {
    hal::CameraConfig c = config;
    c.trigger_mode = config_.external_trigger ? hal::TriggerMode::kExternal : hal::TriggerMode::kFreeRunning;
    if (config_.external_trigger) {
      hal::TriggerConfig t;
      t.rate_hz = c.fps;
      t.pulse_width_ns = config_.pulse_width_ns;
      SWBA_RETURN_IF_ERROR(trigger_.Configure(t));
    }
    return camera_.Configure(c);
  }
  Status Start() noexcept { return rig_.Start(); }
  void StopTrigger() noexcept { rig_.StopTrigger(); }
  Status Stop() noexcept { return rig_.Stop(); }
  void Close() noexcept {
    rig_.StopTrigger();
    camera_.Close();
    trigger_.Close();
  }

  V4l2StereoCamera& camera() noexcept { return camera_; }
  const V4l2StereoCamera& camera() const noexcept { return camera_; }
  // The trigger line; null in free-running mode.
  const GpiodTrigger* trigger() const noexcept { return config_.external_trigger ? &trigger_ : nullptr; }
  const hal::Clock& clock() const noexcept { return clock_; }
  const LinuxRigConfig& config() const noexcept { return config_; }

 private:
  LinuxRigConfig config_;
  MonotonicClock clock_;
  GpiodTrigger trigger_;
  V4l2StereoCamera camera_;
  CameraRig rig_;
};

}  // namespace swba::drivers
