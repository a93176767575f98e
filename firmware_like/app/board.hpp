// Board: the devices one kind of hardware (or its stand-in) provides, wired in one file
// per board as ArduPilot's HAL_<board>_Class.cpp does:
//   board_sim.cpp     the simulated rig (rendered world, trigger simulation, faults)
//   board_replay.cpp  a recorded EuRoC or KITTI dataset
//   board_linux.cpp   V4L2 cameras and a libgpiod trigger line
// Each file owns its driver objects in static storage, constructed at Init; BoardFor picks
// one by config. The loop sees hal interfaces only.
#pragma once

#include <cstdint>

#include "common/status.hpp"
#include "estimator/camera/calibration.hpp"
#include "estimator/geometry/se3.hpp"
#include "firmware_like/app/config.hpp"
#include "hal/clock.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::app {

class Board {
 public:
  virtual ~Board() = default;
  virtual const char* name() const noexcept = 0;
  // Constructs and configures the devices (all their allocation happens here).
  virtual Status Init(const AppConfig& config) noexcept = 0;
  virtual Status Start() noexcept = 0;
  // Stops the trigger only: frames already exposed can still be drained with WaitPair.
  virtual void StopTrigger() noexcept = 0;
  // Stops the cameras (after StopTrigger and the drain).
  virtual Status Stop() noexcept = 0;
  virtual hal::StereoCamera& camera() noexcept = 0;
  // The clock the frames are stamped in (virtual for sim and replay).
  virtual const hal::Clock& clock() const noexcept = 0;
  // True when the board's clock is virtual: the loop charges its processing time to it, so
  // a slow frame makes the next ones late exactly as on hardware, reproducibly.
  virtual bool virtual_time() const noexcept { return false; }
  virtual void ChargeProcessing(std::int64_t ns) noexcept { (void)ns; }
  // The calibration of the images the camera delivers (valid after Init).
  virtual const StereoCalibration& calibration() const noexcept = 0;
  // Left-camera-to-world ground truth for a held frame, when the board has it.
  virtual bool GroundTruth(const hal::StereoFrame& frame, SE3* T_wc) const noexcept {
    (void)frame;
    (void)T_wc;
    return false;
  }
  // Trigger statistics when the board drives a trigger line (else zeros).
  virtual std::uint64_t trigger_pulses() const noexcept { return 0; }
  // Text for the report header: the board's devices and settings.
  virtual const char* description() const noexcept { return name(); }
};

// The simulated rig's rectified stereo calibration as the estimator's type (board_sim.cpp;
// tools that drive the rig directly use it too).
StereoCalibration CalibrationOfSimRig(double fx, double fy, double cx, double cy, double baseline_m, int width,
                                      int height, double rate_hz) noexcept;

// The board object for `kind` (static storage; not yet initialised).
Board* BoardFor(BoardKind kind) noexcept;
Board* SimBoard() noexcept;
Board* ReplayBoard() noexcept;
Board* LinuxBoard() noexcept;

}  // namespace swba::app
