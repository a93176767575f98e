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
#include "hal/trigger_output.hpp"

namespace swba::app {

// The board's own devices beyond hal::CameraStats, for the health line and the report:
// the trigger line and the capture driver. Zeros (and has_* false) where there is none.
struct DeviceCounters {
  bool has_trigger = false;
  hal::TriggerStats trigger;                 // pulses, record overruns, skipped deadlines, line errors, SCHED_FIFO
  bool has_capture = false;                  // a V4L2 capture driver (board linux)
  std::uint64_t buffers_dequeued = 0;        // both cameras
  std::uint64_t error_buffers = 0;           // V4L2_BUF_FLAG_ERROR: never paired
  std::uint64_t non_monotonic_stamps = 0;    // not CLOCK_MONOTONIC: never paired
  std::uint64_t conversion_errors = 0;       // too short for the pixel format: never paired
  std::uint64_t stream_restarts = 0;         // EIO: both streams restarted in place
  std::uint64_t reopen_attempts = 0;         // after a lost device
  bool frame_rate_set = false;               // the devices accepted camera.fps (S_PARM)
};

class Board {
 public:
  virtual ~Board() = default;
  virtual const char* name() const noexcept = 0;
  // Constructs and configures the devices (all their allocation happens here).
  virtual Status Init(const AppConfig& config) noexcept = 0;
  virtual Status Start() noexcept = 0;
  // Stops the trigger only: frames already exposed can still be drained with WaitPair.
  virtual void StopTrigger() noexcept = 0;
  // Stops the trigger if it still runs, then the cameras (at shutdown: after StopTrigger and
  // the drain). Stop then Start restarts both: App::Run's recovery from a wedged stream.
  virtual Status Stop() noexcept = 0;
  virtual hal::StereoCamera& camera() noexcept = 0;
  // The clock the frames are stamped in (virtual for sim and replay).
  virtual const hal::Clock& clock() const noexcept = 0;
  // True when the board's clock is virtual: the loop charges its processing time to it, so
  // a slow frame makes the next ones late exactly as on hardware, reproducibly.
  virtual bool virtual_time() const noexcept { return false; }
  virtual void ChargeProcessing(std::int64_t ns) noexcept { (void)ns; }
  // Called by the loop after every WaitPair. A virtual-time board run with loop.realtime
  // sleeps here until its clock's time has passed on the wall clock (wall_pacer.hpp).
  virtual void PaceFrame() noexcept {}
  // The calibration of the images the camera delivers (valid after Init).
  virtual const StereoCalibration& calibration() const noexcept = 0;
  // Left-camera-to-world ground truth for a held frame, when the board has it.
  virtual bool GroundTruth(const hal::StereoFrame& frame, SE3* T_wc) const noexcept {
    (void)frame;
    (void)T_wc;
    return false;
  }
  // Trigger and capture-driver counters (zeros where the board has no such device).
  virtual DeviceCounters device_counters() const noexcept { return DeviceCounters{}; }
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
