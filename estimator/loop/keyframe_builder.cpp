#include "estimator/loop/keyframe_builder.hpp"

#include "estimator/frontend/brief.hpp"

namespace swba::loop {

Status BuildLoopKeyframe(const FrameObservations& obs, const ImageView& level1, const StereoPinhole& camera,
                         std::uint64_t id, const SE3& T_wc, LoopKeyframe* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null output", "loop.keyframe");
  out->num_points = 0;
  out->id = id;
  out->timestamp_ns = obs.timestamp_ns;
  out->T_wc = T_wc;
  if (level1.data == nullptr || level1.width <= 0 || level1.height <= 0) {
    return Status(StatusCode::kInvalidArgument, "empty level-1 image", "loop.level1");
  }
  if (!T_wc.translation().allFinite() || !T_wc.rotation().Matrix().allFinite()) {
    return Status(StatusCode::kInvalidArgument, "pose is not finite", "keyframe.T_wc");
  }
  int stereo = 0;
  for (const StereoObservation& o : obs.observations) stereo += o.stereo() ? 1 : 0;
  // Keep observation k of the stereo ones when floor(k * kept / stereo) advances.
  const int keep = stereo < static_cast<int>(kMaxLoopPoints) ? stereo : static_cast<int>(kMaxLoopPoints);
  int k = 0;
  for (const StereoObservation& o : obs.observations) {
    if (!o.stereo()) continue;
    const bool take = stereo == 0 || (static_cast<long long>(k + 1) * keep / stereo !=
                                      static_cast<long long>(k) * keep / stereo);
    ++k;
    if (!take || out->num_points >= static_cast<int>(kMaxLoopPoints)) continue;
    Vec3 p;
    if (!camera.Triangulate(Vec3(o.u_left, o.v_left, o.u_right), &p).ok()) continue;
    if (!(p.z() > StereoPinhole::kMinDepth)) continue;
    frontend::Descriptor d;
    if (!frontend::ComputeBrief(level1, static_cast<float>(o.u_left), static_cast<float>(o.v_left), &d)) continue;
    const int i = out->num_points++;
    out->descriptors[i] = d;
    out->points[i] = Point3f{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
  }
  return Status::Ok();
}

}  // namespace swba::loop
