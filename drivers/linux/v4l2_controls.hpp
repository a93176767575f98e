// Exposure and gain on a V4L2 node or a sensor subdev (/dev/v4l-subdevN), set at Configure.
//
// Each is left as the device has it (kKeep), handed to the device's own loop (kAuto) or
// fixed (kManual, in the control's own units). Which controls a request takes depends on
// what the node offers (VIDIOC_QUERYCTRL), in this order:
//   exposure auto    V4L2_CID_EXPOSURE_AUTO = V4L2_EXPOSURE_AUTO
//   exposure value   V4L2_CID_EXPOSURE_AUTO = V4L2_EXPOSURE_MANUAL (when offered), then
//                    V4L2_CID_EXPOSURE (sensor subdevs: lines or driver units) if offered,
//                    else V4L2_CID_EXPOSURE_ABSOLUTE (UVC and others: 100 us units)
//   gain auto        V4L2_CID_AUTOGAIN = 1
//   gain value       V4L2_CID_AUTOGAIN = 0 (when offered), then V4L2_CID_GAIN if offered,
//                    else V4L2_CID_ANALOGUE_GAIN
// A request the node cannot take is kNotSupported; a value outside the control's
// [minimum, maximum] is kOutOfRange (the kernel would clamp it silently); the Status key is
// "exposure" or "gain". The plan is a pure function of what the node offers, so the mapping
// is unit-tested without a device.
#pragma once

#include <cstdint>

#include "common/status.hpp"

namespace swba::drivers {

struct ControlSetting {
  enum class Mode : std::uint8_t { kKeep, kAuto, kManual };
  Mode mode = Mode::kKeep;
  std::int32_t value = 0;  // kManual: in the control's units (see above)
};

struct ControlRange {
  std::int64_t minimum = 0;
  std::int64_t maximum = 0;
};

// True when the node offers control `id` (enabled); fills its range.
using ControlQuery = bool (*)(void* context, std::uint32_t id, ControlRange* range) noexcept;

struct ControlWrite {
  std::uint32_t id = 0;
  std::int32_t value = 0;
};

// At most two writes per setting (a mode control, then the value), in order.
struct ControlPlan {
  ControlWrite writes[2];
  int count = 0;
};

Status PlanExposure(const ControlSetting& setting, ControlQuery query, void* context, ControlPlan* plan) noexcept;
Status PlanGain(const ControlSetting& setting, ControlQuery query, void* context, ControlPlan* plan) noexcept;

// Plans and writes exposure, then gain, on an open V4L2 fd (video node or subdev) with
// VIDIOC_QUERYCTRL and VIDIOC_S_CTRL.
Status ApplyExposureGain(int fd, const ControlSetting& exposure, const ControlSetting& gain) noexcept;

}  // namespace swba::drivers
