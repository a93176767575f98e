// The simulated stereo rig: a virtual clock, a trigger line and a stereo camera rendering a
// scenario world, with seeded fault injection. Deterministic: the same config gives the same
// images, stamps and faults on every run and platform.
//
//   SimRigConfig config;                       // corridor loop, 752x480, 20 Hz
//   config.faults.drop_left = 0.01;            // seeded faults
//   SimRig rig(config);
//   rig.Open();                                // builds the world (allocates)
//   rig.Configure(hal::CameraConfig{});        // buffers (allocates), trigger rate
//   rig.Start();                               // trigger, then camera
//   hal::StereoFrame f;
//   rig.camera().WaitPair(100'000'000, &f);    // virtual time: returns at once
//   rig.camera().GroundTruth(f, &gt);          // true left pose (camera-to-world)
//   rig.camera().Release(f);
#pragma once

#include <cstdint>

#include "common/ring_buffer.hpp"
#include "common/static_vector.hpp"
#include "drivers/sim/sim_clock.hpp"
#include "drivers/sim/sim_trigger.hpp"
#include "drivers/sim/sim_types.hpp"
#include "drivers/sim/sim_world.hpp"
#include "drivers/support/camera_rig.hpp"
#include "drivers/support/frame_pool.hpp"
#include "drivers/sync/pair_sync.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

// Probabilities are per frame (or per pulse) in [0, 1]; times in [ns].
struct SimFaults {
  std::uint64_t seed = 1;
  double drop_left = 0.0;          // left frame exposed but lost (sequence gap)
  double drop_right = 0.0;
  double drop_both = 0.0;
  double missed_pulse = 0.0;       // the cameras do not see the pulse: no exposure at all
  double lost_pulse_record = 0.0;  // the pulse fires but its record is lost
  double duplicate_buffer = 0.0;   // a frame delivered twice (one side, chosen at random)
  double black_frame = 0.0;        // one side delivers an all-black image
  double saturated_frame = 0.0;    // one side delivers an all-white image
  double timestamp_jump = 0.0;     // one side's stamp is off by timestamp_jump_ns
  std::int64_t timestamp_jump_ns = 30000000;
  std::int64_t timestamp_jitter_ns = 0;      // uniform in [-j, +j] on every stamp
  std::int64_t right_delivery_delay_ns = 0;  // right frames arrive this much later
  std::int64_t vanish_at_pulse = -1;         // the device disappears at this pulse index...
  std::int64_t vanish_pulses = 0;            // ...for this many periods, then comes back
  // Kidnapping: from this exposure on (pulse or free-running frame index) the rig is
  // carried kidnap_jump_s further along its path, instantly (ground truth follows).
  std::int64_t kidnap_at_frame = -1;
  double kidnap_jump_s = 0.0;                // [s] of scenario time
};

// What was injected, to compare with what the sync and the camera counted.
struct SimFaultCounters {
  std::uint64_t dropped_left = 0;
  std::uint64_t dropped_right = 0;
  std::uint64_t dropped_both = 0;
  std::uint64_t missed_pulses = 0;
  std::uint64_t lost_pulse_records = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t black = 0;
  std::uint64_t saturated = 0;
  std::uint64_t timestamp_jumps = 0;
  std::uint64_t vanished = 0;
  std::uint64_t kidnapped = 0;
};

struct SimRigConfig {
  SimScenario scenario = SimScenario::kCorridorLoop;
  std::uint64_t world_seed = 1;
  StereoRigCalibration calibration;
  int buffers_per_side = 6;
  std::int64_t start_time_ns = 1000000000;    // virtual clock at construction [ns]
  std::int64_t exposure_delay_ns = 100000;    // trigger edge to exposure start, left [ns]
  std::int64_t right_extra_delay_ns = 30000;  // the right sensor starts this much later [ns]
  std::int64_t exposure_ns = 4000000;         // [ns]
  std::int64_t readout_ns = 12000000;         // exposure end to buffer delivered [ns]
  std::int64_t free_running_offset_ns = 300000;  // right vs left when not triggered [ns]
  // Triggered: stamp both images pulse + this, as V4l2StereoConfig does; negative keeps the
  // simulated start-of-exposure stamps [ns]
  std::int64_t trigger_stamp_offset_ns = -1;
  int noise_amplitude = 0;                    // uniform pixel noise +-[grey levels]
  bool render = true;                         // false: skip rendering (timing-only tests)
  PairSyncConfig sync{hal::TriggerMode::kExternal, 0, 2000000, 2000000, 20000000};
  SimFaults faults;
};

class SimStereoCamera final : public hal::StereoCamera {
 public:
  SimStereoCamera(const SimRigConfig& config, SimClock* clock, SimTrigger* trigger) noexcept;

  Status Open() noexcept override;
  Status Configure(const hal::CameraConfig& config) noexcept override;
  Status Start() noexcept override;
  Status Stop() noexcept override;
  void Close() noexcept override;
  Status WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept override;
  Status Release(const hal::StereoFrame& frame) noexcept override;
  hal::CameraStats Stats() const noexcept override;
  hal::CameraConfig Config() const noexcept override { return camera_config_; }

  // Ground truth of a frame the caller holds: the true left pose at mid-exposure.
  Status GroundTruth(const hal::StereoFrame& frame, SimGroundTruth* out) const noexcept;
  // Visible world points of a held frame, projected with the rig calibration.
  Status Observations(const hal::StereoFrame& frame, VectorRef<GtObservation>& out) const noexcept;
  const StereoRigCalibration& calibration() const noexcept { return config_.calibration; }
  const SimWorld& world() const noexcept { return world_; }
  SimFaultCounters InjectedFaults() const noexcept { return injected_; }
  // Scenario time [s] of a virtual timestamp [ns].
  double ScenarioTimeS(std::int64_t t_ns) const noexcept {
    return static_cast<double>(t_ns - config_.start_time_ns) * 1e-9;
  }

 private:
  struct Delivery {
    std::int64_t at_ns;
    int slot;
  };
  struct SlotInfo {
    hal::ImageMeta meta;
    SimGroundTruth truth;
  };
  static void OnRelease(void* context, Side side, std::uint32_t buffer) noexcept;
  double Roll() noexcept;
  void Expose(std::int64_t trigger_ns, bool triggered) noexcept;
  void Flush() noexcept;
  // Applies the vanish fault at pulse (or free-running frame) `index`; true when it fired.
  bool Vanish(std::uint64_t index, std::int64_t t_ns) noexcept;
  bool TakePair(hal::StereoFrame* out) noexcept;
  bool HeldSlots(const hal::StereoFrame& frame, int* left_slot) const noexcept;

  SimRigConfig config_;
  SimClock* clock_;
  SimTrigger* trigger_;
  SimWorld world_;
  FramePool pool_;
  PairSync sync_;
  hal::CameraConfig camera_config_;
  hal::CameraStats stats_;
  SimFaultCounters injected_;
  SlotInfo info_[2][FramePool::kMaxSlotsPerSide] = {};
  RingBuffer<Delivery, 2 * FramePool::kMaxSlotsPerSide> deliveries_[2];
  std::uint64_t camera_sequence_[2] = {0, 0};
  std::uint64_t fault_state_ = 1;
  std::uint64_t pulses_seen_ = 0;
  std::int64_t period_ns_ = 50000000;
  std::int64_t next_free_frame_ns_ = 0;
  std::int64_t device_back_ns_ = 0;
  std::uint64_t pair_index_ = 0;
  std::uint64_t exposures_ = 0;  // exposures started (pulses seen or free-running frames)
  bool opened_ = false;
  bool configured_ = false;
  bool streaming_ = false;
  bool device_gone_ = false;
  bool report_device_lost_ = false;
};

class SimRig {
 public:
  explicit SimRig(const SimRigConfig& config) noexcept
      : clock_(config.start_time_ns), trigger_(&clock_), camera_(config, &clock_, &trigger_) {
    rig_.Attach(&camera_, &trigger_);
  }
  Status Open() noexcept { return camera_.Open(); }
  // Configures the camera and, in external-trigger mode, the trigger at the camera's rate.
  Status Configure(const hal::CameraConfig& config) noexcept {
    const bool external = config.trigger_mode == hal::TriggerMode::kExternal;
    if (external) {
      hal::TriggerConfig t;
      t.rate_hz = config.fps;
      SWBA_RETURN_IF_ERROR(trigger_.Configure(t));
    }
    rig_.Attach(&camera_, external ? &trigger_ : nullptr);
    return camera_.Configure(config);
  }
  // Trigger, then camera; Stop: trigger (if still running), then camera (CameraRig).
  Status Start() noexcept { return rig_.Start(); }
  void StopTrigger() noexcept { rig_.StopTrigger(); }
  Status Stop() noexcept { return rig_.Stop(); }
  SimClock& clock() noexcept { return clock_; }
  SimTrigger& trigger() noexcept { return trigger_; }
  SimStereoCamera& camera() noexcept { return camera_; }

 private:
  SimClock clock_;
  SimTrigger trigger_;
  SimStereoCamera camera_;
  CameraRig rig_;
};

}  // namespace swba::drivers
