#include "firmware_like/app/mavlink_output.hpp"

#include <arpa/inet.h>
#include <errno.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <limits>

#include "firmware_like/app/mavlink_frames.hpp"

namespace swba::app {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void SetUnknown(float cov[21]) noexcept {
  for (int i = 0; i < 21; ++i) cov[i] = 0.0f;
  cov[0] = kNaN;  // "If unknown, assign NaN value to first element in the array."
}

std::int8_t QualityPercent(PoseQuality q) noexcept {
  switch (q) {
    case PoseQuality::kGood: return 100;
    case PoseQuality::kInitial: return 0;
    case PoseQuality::kDegraded: return -1;
  }
  return 0;
}
}  // namespace

Status MavlinkOutput::Open(const MavlinkConfig& config, const SE3& T_raw_rect) noexcept {
  Close();
  config_ = config;
  T_raw_rect_ = T_raw_rect;
  if (!config_.enabled) return Status::Ok();
  dest_ = sockaddr_in{};
  dest_.sin_family = AF_INET;
  dest_.sin_port = htons(static_cast<std::uint16_t>(config_.port));
  if (inet_pton(AF_INET, config_.address, &dest_.sin_addr) != 1) {
    return Status(StatusCode::kInvalidArgument, "not an IPv4 address", "mavlink.address");
  }
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) return Status(StatusCode::kIoError, "cannot open a UDP socket", "mavlink.enabled");
  return Status::Ok();
}

void MavlinkOutput::Close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void MavlinkOutput::Fill(std::int64_t t_ns, const SE3& T_wc, const FrameResult& res,
                         std::uint64_t reinitialisations) noexcept {
  mavlink::Odometry& m = msg_;
  const SE3& T_bc = config_.T_body_camera;
  if (!have_local_) {
    T_local_world_ = mavlink::LocalFrameAt(T_wc, T_bc);
    have_local_ = true;
  }
  const SE3 T_lb = mavlink::BodyInLocal(T_local_world_, T_wc, T_bc);
  m.time_usec = t_ns > 0 ? static_cast<std::uint64_t>(t_ns / 1000) : 0;
  m.frame_id = config_.frame == MavlinkFrame::kLocalNed ? mavlink::kFrameLocalNed : mavlink::kFrameLocalFrd;
  m.child_frame_id = mavlink::kFrameBodyFrd;
  m.x = static_cast<float>(T_lb.translation().x());
  m.y = static_cast<float>(T_lb.translation().y());
  m.z = static_cast<float>(T_lb.translation().z());
  const Quat& q = T_lb.rotation().quaternion();
  const double sign = q.w() < 0.0 ? -1.0 : 1.0;  // one of the two: w >= 0
  m.q[0] = static_cast<float>(sign * q.w());
  m.q[1] = static_cast<float>(sign * q.x());
  m.q[2] = static_cast<float>(sign * q.y());
  m.q[3] = static_cast<float>(sign * q.z());

  // A re-initialisation starts the velocity over: the pose may have jumped.
  if (reinitialisations != last_reinit_) have_last_ = false;
  last_reinit_ = reinitialisations;
  const double dt = have_last_ ? static_cast<double>(t_ns - last_t_ns_) * 1e-9 : 0.0;
  if (dt > 0.0) {
    const Vec3 v_body = T_lb.rotation().Inverse() * (T_lb.translation() - last_T_lb_.translation()) / dt;
    const Vec3 w_body = (last_T_lb_.rotation().Inverse() * T_lb.rotation()).Log() / dt;
    m.vx = static_cast<float>(v_body.x());
    m.vy = static_cast<float>(v_body.y());
    m.vz = static_cast<float>(v_body.z());
    m.rollspeed = static_cast<float>(w_body.x());
    m.pitchspeed = static_cast<float>(w_body.y());
    m.yawspeed = static_cast<float>(w_body.z());
  } else {
    m.vx = m.vy = m.vz = m.rollspeed = m.pitchspeed = m.yawspeed = kNaN;
  }
  last_T_lb_ = T_lb;
  last_t_ns_ = t_ns;
  have_last_ = true;

  // The estimator's covariance is in rectified camera coordinates: T_cw_raw = T_raw_rect
  // T_cw_rect, so d_raw = Ad(T_raw_rect) d_rect.
  Mat6 cov;
  bool has_cov = res.has_covariance;
  if (has_cov) {
    const Mat6 Ad = T_raw_rect_.Adjoint();
    has_cov = mavlink::ToMavlinkPoseCovariance(Ad * res.covariance * Ad.transpose(), T_lb, T_bc, &cov);
  }
  if (has_cov) {
    mavlink::PackUpperTriangle(cov, m.pose_covariance);
  } else {
    SetUnknown(m.pose_covariance);
    ++health_.no_covariance;
  }
  SetUnknown(m.velocity_covariance);
  m.reset_counter = static_cast<std::uint8_t>(reinitialisations & 0xFFu);
  m.estimator_type = mavlink::kEstimatorVision;
  m.quality = QualityPercent(res.quality);
}

void MavlinkOutput::Publish(std::int64_t t_ns, const SE3& T_wc, const FrameResult& res,
                            std::uint64_t reinitialisations) noexcept {
  if (fd_ < 0) return;
  // Paced by stream time: the first frame sends, then the first at or after each period
  // (a slot missed is not made up). Every frame updates the velocity's previous pose.
  const bool due = !have_next_ || t_ns >= next_send_ns_;
  Fill(t_ns, T_wc, res, reinitialisations);
  if (!due) return;
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / config_.rate_hz);
  next_send_ns_ = (have_next_ && t_ns - next_send_ns_ < period_ns ? next_send_ns_ : t_ns) + period_ns;
  have_next_ = true;
  packet_size_ = mavlink::EncodeOdometry(msg_, seq_++, static_cast<std::uint8_t>(config_.system_id),
                                         static_cast<std::uint8_t>(config_.component_id), packet_);
  const ssize_t n = ::sendto(fd_, packet_, packet_size_, MSG_DONTWAIT | MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(&dest_), sizeof(dest_));
  if (n == static_cast<ssize_t>(packet_size_)) {
    ++health_.sent;
  } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    ++health_.dropped;
  } else {
    ++health_.errors;
  }
}

}  // namespace swba::app
