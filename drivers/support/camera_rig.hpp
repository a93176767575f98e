// CameraRig: a stereo camera and the trigger line that fires it, started and stopped as one.
//
//   Start        the trigger first (the first exposure then has its pulse record), then the
//                cameras; when the cameras refuse, the trigger is stopped again, so a failed
//                Start leaves nothing running.
//   StopTrigger  the trigger only: frames already exposed can still be drained.
//   Stop         the trigger if it still runs, then the cameras.
//
// Stop -> Start always restarts both, whether or not StopTrigger came first: the loop's
// recovery from a wedged stream (App::Run's Stop/Start) depends on it. Both the simulated
// rig and the Linux rig sequence their devices through this class, and the contract suite
// (tests/test_hal_contract.cpp, "contract rig") holds both to it.
#pragma once

#include "common/status.hpp"
#include "hal/stereo_camera.hpp"
#include "hal/trigger_output.hpp"

namespace swba::drivers {

class CameraRig {
 public:
  // trigger may be null (free-running cameras). Attach while stopped.
  void Attach(hal::StereoCamera* camera, hal::TriggerOutput* trigger) noexcept {
    camera_ = camera;
    trigger_ = trigger;
  }
  Status Start() noexcept {
    if (camera_ == nullptr) return Status(StatusCode::kFailedPrecondition, "rig has no camera");
    const bool started_trigger = trigger_ != nullptr && !trigger_running_;
    if (started_trigger) {
      SWBA_RETURN_IF_ERROR(trigger_->Start());
      trigger_running_ = true;
    }
    const Status s = camera_->Start();
    if (!s.ok() && started_trigger) StopTrigger();
    return s;
  }
  void StopTrigger() noexcept {
    if (trigger_ != nullptr && trigger_running_) (void)trigger_->Stop();
    trigger_running_ = false;
  }
  Status Stop() noexcept {
    StopTrigger();
    if (camera_ == nullptr) return Status(StatusCode::kFailedPrecondition, "rig has no camera");
    return camera_->Stop();
  }
  bool trigger_running() const noexcept { return trigger_running_; }

 private:
  hal::StereoCamera* camera_ = nullptr;
  hal::TriggerOutput* trigger_ = nullptr;
  bool trigger_running_ = false;
};

}  // namespace swba::drivers
