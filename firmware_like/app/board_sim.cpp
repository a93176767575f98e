// Board "sim": the simulated stereo rig (drivers/sim) — a rendered world with ground
// truth, a virtual clock, the trigger line and seeded faults. The loop charges its
// processing time to the virtual clock, so the rig runs "in real time" reproducibly. With
// loop.realtime the loop is also held to the wall clock at the rig's frame rate.
#include <cstdio>

#include "drivers/sim/sim_rig.hpp"
#include "firmware_like/app/text.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/static_slot.hpp"
#include "firmware_like/app/wall_pacer.hpp"

namespace swba::app {
namespace {

class SimBoardImpl final : public Board {
 public:
  const char* name() const noexcept override { return "sim"; }

  Status Init(const AppConfig& config) noexcept override {
    drivers::SimRigConfig rc;
    rc.scenario = static_cast<drivers::SimScenario>(config.sim.scenario);
    rc.world_seed = config.sim.world_seed;
    rc.noise_amplitude = config.sim.noise_amplitude;
    rc.calibration.width = config.width;
    rc.calibration.height = config.height;
    drivers::SimFaults& f = rc.faults;
    f.seed = config.sim.fault_seed;
    f.drop_left = config.sim.drop_left;
    f.drop_right = config.sim.drop_right;
    f.drop_both = config.sim.drop_both;
    f.missed_pulse = config.sim.missed_pulse;
    f.duplicate_buffer = config.sim.duplicate_buffer;
    f.black_frame = config.sim.black_frame;
    f.saturated_frame = config.sim.saturated_frame;
    f.timestamp_jump = config.sim.timestamp_jump;
    f.timestamp_jitter_ns = config.sim.timestamp_jitter_ns;
    f.vanish_at_pulse = config.sim.vanish_at_pulse;
    f.vanish_pulses = config.sim.vanish_pulses;
    f.kidnap_at_frame = config.sim.kidnap_at_frame;
    f.kidnap_jump_s = config.sim.kidnap_jump_s;
    if (!config.sim.external_trigger) rc.sync.mode = hal::TriggerMode::kFreeRunning;
    realtime_ = config.loop.realtime;
    drivers::SimRig& rig = rig_.Emplace(rc);
    rig_ptr_ = &rig;
    SWBA_RETURN_IF_ERROR(rig.Open());
    hal::CameraConfig cc;
    cc.width = config.width;
    cc.height = config.height;
    cc.fps = config.fps;
    cc.trigger_mode = config.sim.external_trigger ? hal::TriggerMode::kExternal : hal::TriggerMode::kFreeRunning;
    SWBA_RETURN_IF_ERROR(rig.Configure(cc));

    const drivers::StereoRigCalibration& r = rig.camera().calibration();
    calibration_ = CalibrationOfSimRig(r.fx, r.fy, r.cx, r.cy, r.baseline_m, r.width, r.height, config.fps);
    FormatTo(description_, sizeof(description_), "sim: %s, %dx%d at %.0f Hz, %s trigger",
                  drivers::SimScenarioName(rc.scenario), r.width, r.height, config.fps,
                  config.sim.external_trigger ? "hardware" : "free-running (no)");
    return Status::Ok();
  }
  Status Start() noexcept override {
    pacer_.Restart();
    return rig_->Start();
  }
  void StopTrigger() noexcept override { rig_->StopTrigger(); }
  Status Stop() noexcept override { return rig_->Stop(); }
  hal::StereoCamera& camera() noexcept override { return rig_->camera(); }
  const hal::Clock& clock() const noexcept override { return rig_ptr_->clock(); }
  bool virtual_time() const noexcept override { return true; }
  void ChargeProcessing(std::int64_t ns) noexcept override { rig_->clock().Advance(ns); }
  void PaceFrame() noexcept override {
    if (realtime_) pacer_.PaceTo(rig_ptr_->clock().NowNs());
  }
  const StereoCalibration& calibration() const noexcept override { return calibration_; }
  bool GroundTruth(const hal::StereoFrame& frame, SE3* T_wc) const noexcept override {
    drivers::SimGroundTruth gt;
    if (!rig_ptr_->camera().GroundTruth(frame, &gt).ok()) return false;
    *T_wc = SE3(SO3::FromQuaternion(gt.pose.rotation_wc), gt.pose.position_w);
    return true;
  }
  DeviceCounters device_counters() const noexcept override {
    DeviceCounters d;
    d.has_trigger = true;
    d.trigger = rig_ptr_->trigger().Stats();
    return d;
  }
  const char* description() const noexcept override { return description_; }

 private:
  StaticSlot<drivers::SimRig> rig_;
  drivers::SimRig* rig_ptr_ = nullptr;  // = rig_.get(), mutable through const accessors
  bool realtime_ = false;               // loop.realtime: paced at the rig's frame rate
  WallPacer pacer_;
  StereoCalibration calibration_;
  char description_[160] = {};
};

SimBoardImpl g_sim_board;

}  // namespace

Board* SimBoard() noexcept { return &g_sim_board; }

StereoCalibration CalibrationOfSimRig(double fx, double fy, double cx, double cy, double baseline_m, int width,
                                      int height, double rate_hz) noexcept {
  StereoCalibration c;
  c.rectified = true;
  PinholeCamera pin;
  pin.fx = fx;
  pin.fy = fy;
  pin.cx = cx;
  pin.cy = cy;
  pin.width = width;
  pin.height = height;
  c.left = c.right = pin;
  // The right camera sits at +baseline along the left x axis: x_right = x_left - b.
  c.T_right_left = SE3(SO3(), Vec3(-baseline_m, 0.0, 0.0));
  c.rate_hz = rate_hz;
  return c;
}

}  // namespace swba::app
