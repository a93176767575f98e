// The flight-controller output (firmware_like/app/mavlink_*.hpp): the MAVLink 2 checksum
// against the published check value, the ODOMETRY framing and its CRC_EXTRA derived from
// the message definition, the frame conversion and its covariance Jacobian against finite
// differences, the mavlink.* keys, and the loop sending over UDP to a socket bound here
// with no heap after init (test_app's 2000-frame run has the output on as well). node-mavlink decodes the packets in
// the mavlink_node_decode test (tests/mavlink_decode.cjs).
#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "firmware_like/app/app.hpp"
#include "firmware_like/app/config.hpp"
#include "firmware_like/app/mavlink_encode.hpp"
#include "firmware_like/app/mavlink_frames.hpp"
#include "app_run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;
namespace mav = swba::mavlink;

namespace {

std::uint16_t Crc(const char* s, std::uint16_t crc = 0xFFFF) {
  return mav::Crc16Mcrf4xx(reinterpret_cast<const std::uint8_t*>(s), std::strlen(s), crc);
}

// A bound, non-blocking UDP socket on the loopback; its port is where swba sends.
struct Receiver {
  int fd = -1;
  std::uint16_t port = 0;
  Receiver() {
    fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    REQUIRE(fd >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0);
    socklen_t n = sizeof(a);
    REQUIRE(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) == 0);
    port = ntohs(a.sin_port);
  }
  ~Receiver() { ::close(fd); }
};

// What the loop's packets look like, checked as they arrive (no allocation: the frame
// hook runs with the heap forbidden).
struct Packets {
  Receiver* rx = nullptr;
  const App* app = nullptr;
  std::uint64_t received = 0, bad = 0, seq_gaps = 0, with_covariance = 0;
  std::uint64_t quality_good = 0, quality_degraded = 0, max_reset = 0;
  int last_seq = -1;
  std::uint8_t last[300] = {};
  std::size_t last_size = 0;
  void Drain() {
    for (;;) {
      std::uint8_t b[300];
      const ssize_t n = ::recv(rx->fd, b, sizeof(b), 0);
      if (n < 0) break;
      ++received;
      const std::size_t len = static_cast<std::size_t>(n);
      if (len < mav::kHeaderBytes + 3 || b[0] != mav::kMagicV2 || b[1] > mav::kOdometryPayloadBytes ||
          len != mav::kHeaderBytes + b[1] + 2 ||
          (b[7] | (b[8] << 8) | (b[9] << 16)) != 331) {
        ++bad;
        continue;
      }
      std::uint16_t crc = mav::Crc16Mcrf4xx(b + 1, len - 3);
      crc = mav::Crc16Mcrf4xx(&mav::kOdometryCrcExtra, 1, crc);
      if ((b[len - 2] | (b[len - 1] << 8)) != crc) ++bad;
      if (last_seq >= 0 && b[4] != static_cast<std::uint8_t>(last_seq + 1)) ++seq_gaps;
      last_seq = b[4];
      // The payload past the truncation reads as zero (MAVLink 2).
      std::uint8_t payload[mav::kOdometryPayloadBytes] = {};
      std::memcpy(payload, b + mav::kHeaderBytes, b[1]);
      float cov0;
      std::memcpy(&cov0, payload + 60, 4);
      if (!std::isnan(cov0)) ++with_covariance;
      const auto quality = static_cast<std::int8_t>(payload[232]);
      if (quality == 100) ++quality_good;
      if (quality == -1) ++quality_degraded;
      if (payload[230] > max_reset) max_reset = payload[230];
      std::memcpy(last, b, len);
      last_size = len;
    }
  }
};
void DrainHook(void* ctx, App&, const FrameRecord&) { static_cast<Packets*>(ctx)->Drain(); }

AppConfig SimConfig(const char* out, std::uint64_t frames) {
  AppConfig c;
  c.board = BoardKind::kSim;
  c.loop.max_frames = frames;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.loop.charge_processing_time = !swba::test::kEmulated;
  c.output.quiet = true;
  c.output.record_capacity = 100;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  return c;
}

// State = (x, y, z, roll, pitch, yaw) of the body in the local frame, for a camera pose.
Vec6 MavState(const SE3& T_lw, const SE3& T_cw, const SE3& T_bc) {
  const SE3 T_lb = mav::BodyInLocal(T_lw, T_cw.Inverse(), T_bc);
  Vec6 s;
  s.head<3>() = T_lb.translation();
  s.tail<3>() = mav::EulerZyx(T_lb.rotation().Matrix());
  return s;
}

}  // namespace

TEST_CASE("CRC-16/MCRF4XX: the catalogue's check value and MAVLink's CRC_EXTRA of ODOMETRY") {
  // The CRC catalogue's check value of CRC-16/MCRF4XX: "123456789" -> 0x6F91.
  CHECK(Crc("123456789") == 0x6F91);
  CHECK(Crc("") == 0xFFFF);
  // CRC_EXTRA: the CRC of "NAME " and, per base field in wire order, "type name " (and the
  // array length as one byte), folded: low ^ high. ODOMETRY's base fields (common.xml; the
  // extensions reset_counter, estimator_type, quality are not in it).
  std::uint16_t c = Crc("ODOMETRY ");
  struct Field { const char* type; const char* name; std::uint8_t array; };
  const Field fields[] = {{"uint64_t", "time_usec", 0}, {"float", "x", 0}, {"float", "y", 0}, {"float", "z", 0},
                          {"float", "q", 4}, {"float", "vx", 0}, {"float", "vy", 0}, {"float", "vz", 0},
                          {"float", "rollspeed", 0}, {"float", "pitchspeed", 0}, {"float", "yawspeed", 0},
                          {"float", "pose_covariance", 21}, {"float", "velocity_covariance", 21},
                          {"uint8_t", "frame_id", 0}, {"uint8_t", "child_frame_id", 0}};
  for (const Field& f : fields) {
    c = Crc(f.type, c);
    c = Crc(" ", c);
    c = Crc(f.name, c);
    c = Crc(" ", c);
    if (f.array != 0) c = mav::Crc16Mcrf4xx(&f.array, 1, c);
  }
  CHECK(static_cast<std::uint8_t>((c & 0xFF) ^ (c >> 8)) == mav::kOdometryCrcExtra);
}

TEST_CASE("ODOMETRY framing: header, wire order, little endian, trailing-zero truncation, checksum") {
  mav::Odometry m;
  m.time_usec = 0x0102030405060708ull;
  m.x = 1.5f;
  m.q[0] = 1.0f;
  m.pose_covariance[0] = 2.0f;
  m.velocity_covariance[20] = -4.0f;
  m.frame_id = mav::kFrameLocalNed;
  m.child_frame_id = mav::kFrameBodyFrd;
  m.reset_counter = 7;
  m.estimator_type = mav::kEstimatorVision;
  m.quality = -1;
  std::uint8_t pkt[mav::kMaxOdometryPacket];
  std::size_t n = mav::EncodeOdometry(m, 42, 1, 197, pkt);
  REQUIRE(n == mav::kMaxOdometryPacket);  // quality != 0: nothing to truncate
  CHECK(pkt[0] == 0xFD);
  CHECK(pkt[1] == 233);
  CHECK(pkt[2] == 0);
  CHECK(pkt[3] == 0);
  CHECK(pkt[4] == 42);
  CHECK(pkt[5] == 1);
  CHECK(pkt[6] == 197);
  CHECK((pkt[7] | (pkt[8] << 8) | (pkt[9] << 16)) == 331);
  const std::uint8_t* p = pkt + mav::kHeaderBytes;
  CHECK(p[0] == 0x08);  // little endian
  CHECK(p[7] == 0x01);
  float f;
  std::memcpy(&f, p + 8, 4);
  CHECK(f == 1.5f);   // x
  std::memcpy(&f, p + 20, 4);
  CHECK(f == 1.0f);   // q[0] = w
  std::memcpy(&f, p + 60, 4);
  CHECK(f == 2.0f);   // pose_covariance[0]
  std::memcpy(&f, p + 144 + 80, 4);
  CHECK(f == -4.0f);  // velocity_covariance[20]
  CHECK(p[228] == 1);
  CHECK(p[229] == 12);
  CHECK(p[230] == 7);
  CHECK(p[231] == 2);
  CHECK(p[232] == 0xFF);
  std::uint16_t crc = mav::Crc16Mcrf4xx(pkt + 1, 9 + 233);
  crc = mav::Crc16Mcrf4xx(&mav::kOdometryCrcExtra, 1, crc);
  CHECK(pkt[243] == (crc & 0xFF));
  CHECK(pkt[244] == (crc >> 8));
  // Quality 0 and estimator type 0: both trailing bytes go; the CRC covers what is sent.
  m.quality = 0;
  m.estimator_type = 0;
  n = mav::EncodeOdometry(m, 43, 1, 197, pkt);
  CHECK(pkt[1] == 231);
  CHECK(n == 10 + 231 + 2);
  crc = mav::Crc16Mcrf4xx(pkt + 1, 9 + 231);
  crc = mav::Crc16Mcrf4xx(&mav::kOdometryCrcExtra, 1, crc);
  CHECK((pkt[n - 2] | (pkt[n - 1] << 8)) == crc);
  // An all-zero message keeps its first byte.
  // A default message ends at estimator_type (offset 231): quality 0 is not sent.
  n = mav::EncodeOdometry(mav::Odometry{}, 0, 1, 1, pkt);
  CHECK(pkt[1] == 232);
  mav::Odometry zero;
  zero.q[0] = 0.0f;
  zero.frame_id = zero.child_frame_id = zero.estimator_type = 0;
  n = mav::EncodeOdometry(zero, 0, 1, 1, pkt);
  CHECK(pkt[1] == 1);
  CHECK(n == 13);
}

TEST_CASE("Frames: a forward camera's pose in the body FRD / local frame, and Euler angles") {
  const SE3 T_bc = MavlinkConfig{}.T_body_camera;  // camera z forward = body x
  // The body at the first pose is the local frame's origin, level.
  const SE3 T_wc0(SO3::Exp(Vec3(0.1, -0.2, 0.3)), Vec3(1, 2, 3));
  const SE3 T_lw = mav::LocalFrameAt(T_wc0, T_bc);
  const SE3 T_lb0 = mav::BodyInLocal(T_lw, T_wc0, T_bc);
  CHECK(T_lb0.translation().norm() < 1e-12);
  CHECK(T_lb0.rotation().Log().norm() < 1e-12);
  // The camera moves 2 m along its optical axis and 1 m along its y (down): the body goes
  // 2 m forward (x) and 1 m down (z).
  const SE3 T_c0c1(SO3(), Vec3(0.0, 1.0, 2.0));
  const SE3 T_lb1 = mav::BodyInLocal(T_lw, T_wc0 * T_c0c1, T_bc);
  CHECK((T_lb1.translation() - Vec3(2.0, 0.0, 1.0)).norm() < 1e-12);
  // The camera turns right (about its y axis, down): the body yaws +0.3 (FRD: yaw right +).
  const SE3 T_c0c2(SO3::Exp(Vec3(0.0, 0.3, 0.0)), Vec3::Zero());
  const Vec3 rpy = mav::EulerZyx(mav::BodyInLocal(T_lw, T_wc0 * T_c0c2, T_bc).rotation().Matrix());
  CHECK(std::fabs(rpy(0)) < 1e-12);
  CHECK(std::fabs(rpy(1)) < 1e-12);
  CHECK(rpy(2) == Approx(0.3).epsilon(1e-12));
  // Euler angles round trip: R = Rz(yaw) Ry(pitch) Rx(roll).
  const double r = 0.4, pt = -0.7, y = 2.5;
  const Mat3 R = (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(pt, Vec3::UnitY()) *
                  Eigen::AngleAxisd(r, Vec3::UnitX())).toRotationMatrix();
  const Vec3 e = mav::EulerZyx(R);
  CHECK((e - Vec3(r, pt, y)).norm() < 1e-12);
}

TEST_CASE("Frames: the covariance Jacobian G matches finite differences of (x y z roll pitch yaw)") {
  // An extrinsic with a lever arm and a tilt, and a pose away from the origin.
  const SE3 T_bc = SE3(SO3::Exp(Vec3(0.05, -0.1, 0.02)), Vec3(0.1, -0.03, 0.05)) * MavlinkConfig{}.T_body_camera;
  const SE3 T_lw(SO3::Exp(Vec3(-0.3, 0.2, 0.1)), Vec3(0.5, -1.0, 2.0));
  const SE3 T_cw = SE3(SO3::Exp(Vec3(0.2, 0.5, -0.4)), Vec3(3.0, -2.0, 1.0));
  const SE3 T_lb = mav::BodyInLocal(T_lw, T_cw.Inverse(), T_bc);
  Mat6 G;
  REQUIRE(mav::PoseCovarianceJacobian(T_lb, T_bc, &G));
  Mat6 G_num;
  const double h = 1e-6;
  for (int i = 0; i < 6; ++i) {
    Vec6 d = Vec6::Zero();
    d(i) = h;
    const Vec6 plus = MavState(T_lw, SE3::Exp(d) * T_cw, T_bc);
    const Vec6 minus = MavState(T_lw, SE3::Exp(-d) * T_cw, T_bc);
    G_num.col(i) = (plus - minus) / (2.0 * h);
  }
  INFO("G\n" << G << "\nnumeric\n" << G_num);
  CHECK((G - G_num).norm() < 1e-6 * G.norm());
  // A covariance through it: symmetric, and the upper triangle packed row by row.
  Mat6 A = Mat6::Random();
  const Mat6 cov = A * A.transpose();
  Mat6 out;
  REQUIRE(mav::ToMavlinkPoseCovariance(cov, T_lb, T_bc, &out));
  CHECK((out - G * cov * G.transpose()).norm() < 1e-9 * out.norm());
  float packed[21];
  mav::PackUpperTriangle(out, packed);
  CHECK(packed[0] == static_cast<float>(out(0, 0)));
  CHECK(packed[5] == static_cast<float>(out(0, 5)));
  CHECK(packed[6] == static_cast<float>(out(1, 1)));
  CHECK(packed[15] == static_cast<float>(out(3, 3)));
  CHECK(packed[20] == static_cast<float>(out(5, 5)));
  // At pitch 90 degrees the Euler angles' covariance is not defined.
  const SE3 T_up(SO3::Exp(Vec3(0.0, 1.5707963267948966, 0.0)), Vec3::Zero());
  CHECK_FALSE(mav::PoseCovarianceJacobian(T_up, T_bc, &G));
}

TEST_CASE("mavlink.* keys: defaults, values, and errors naming the key") {
  auto tree = std::make_unique<ConfigTree>();
  auto parse = [&](const char* yaml, AppConfig* out, ConfigError* err) {
    const Status l = tree->LoadFromString((std::string("%YAML:1.0\n") + yaml).c_str());
    if (!l.ok()) return l;
    return ParseConfig(*tree, out, err);
  };
  AppConfig c;
  ConfigError err;
  REQUIRE_OK(parse("mavlink:\n  enabled: true\n  address: \"10.0.0.2\"\n  port: 14550\n  rate_hz: 15\n"
                   "  system_id: 2\n  component_id: 100\n  frame: local_frd\n"
                   "  T_body_camera: [0, 0, 1, 0.1, 1, 0, 0, 0, 0, 1, 0, -0.02, 0, 0, 0, 1]\n",
                   &c, &err));
  CHECK(c.mavlink.enabled);
  CHECK(std::string(c.mavlink.address) == "10.0.0.2");
  CHECK(c.mavlink.port == 14550);
  CHECK(c.mavlink.rate_hz == 15.0);
  CHECK(c.mavlink.system_id == 2);
  CHECK(c.mavlink.component_id == 100);
  CHECK(c.mavlink.frame == MavlinkFrame::kLocalFrd);
  CHECK((c.mavlink.T_body_camera.translation() - Vec3(0.1, 0.0, -0.02)).norm() < 1e-12);
  CHECK((c.mavlink.T_body_camera.rotation().Matrix() - MavlinkConfig{}.T_body_camera.rotation().Matrix()).norm() < 1e-12);
  struct Bad { const char* yaml; const char* key; };
  const Bad bad[] = {{"mavlink:\n  address: px4.local\n", "mavlink.address"},
                     {"mavlink:\n  port: 0\n", "mavlink.port"},
                     {"mavlink:\n  port: 70000\n", "mavlink.port"},
                     {"mavlink:\n  rate_hz: 0\n", "mavlink.rate_hz"},
                     {"mavlink:\n  system_id: 256\n", "mavlink.system_id"},
                     {"mavlink:\n  component_id: 0\n", "mavlink.component_id"},
                     {"mavlink:\n  frame: enu\n", "mavlink.frame"},
                     {"mavlink:\n  T_body_camera: [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n", "mavlink.T_body_camera"},
                     {"mavlink:\n  T_body_camera: [1, 0, 0]\n", "mavlink.T_body_camera"}};
  for (const Bad& b : bad) {
    INFO(b.yaml);
    AppConfig d;
    ConfigError e;
    const Status s = parse(b.yaml, &d, &e);
    CHECK_FALSE(s.ok());
    REQUIRE(s.key() != nullptr);
    CHECK(std::string(s.key()) == b.key);
    CHECK(std::string(e.text).find(b.key) != std::string::npos);
  }
}

TEST_CASE("GIVEN mavlink enabled WHEN the sim loop runs THEN every packet arrives well-formed and nothing allocates") {
  Receiver rx;
  // The corridor loop, with the light faults of `make run` (lost frames, stamp jitter). The
  // thousands of frames with the output on are test_app's 2000-frame run; here the packets.
  AppConfig c = SimConfig("test_mavlink_out", swba::test::Frames(200, 100, 10));  // seconds per frame under qemu
  c.sim.drop_left = c.sim.drop_right = 0.005;
  c.sim.timestamp_jitter_ns = 20000;
  c.mavlink.enabled = true;
  c.mavlink.port = rx.port;
  c.mavlink.rate_hz = 1000.0;  // every frame
  auto app = std::make_unique<App>();
  Packets got;
  got.rx = &rx;
  got.app = app.get();
  app->SetFrameHook(DrainHook, &got);
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  got.Drain();
  const MavlinkHealth& m = app->mavlink().health();
  INFO("sent " << m.sent << " dropped " << m.dropped << " errors " << m.errors << " no_cov " << m.no_covariance
               << " received " << got.received << " good " << got.quality_good << " degraded "
               << got.quality_degraded << " reinit " << app->health().reinitialisations);
  CHECK(app->allocations_after_init() == 0);
  CHECK(app->violations_after_init() == 0);
  CHECK(m.sent == app->health().frames);
  CHECK(m.errors == 0);
  CHECK(got.received == m.sent);  // the loopback drops nothing drained every frame
  CHECK(got.bad == 0);
  CHECK(got.seq_gaps == 0);
  CHECK(got.with_covariance == m.sent - m.no_covariance);
  // Good poses carry a covariance (all but a rare frame whose tracker Hessian is singular);
  // degraded and initial ones never.
  CHECK(got.with_covariance <= got.quality_good);
  CHECK(static_cast<double>(got.with_covariance) >= 0.95 * static_cast<double>(got.quality_good));
  REQUIRE(got.last_size == app->mavlink().last_packet_size());
  CHECK(std::memcmp(got.last, app->mavlink().last_packet(), got.last_size) == 0);
  CHECK(got.quality_good > 0);
  // The counters are on the health line.
  char line[1024];  // the loop's own buffer (App::LogPeriodic)
  app->FormatHealth(line, sizeof(line));
  INFO(std::strlen(line) << " characters: " << line);
  CHECK(std::string(line).find("mav_sent=") != std::string::npos);
  CHECK(std::strlen(line) < sizeof(line) - 1);
}

TEST_CASE("GIVEN a jump into a blank stretch WHEN tracking is lost THEN the packets say degraded, unknown covariance and count the resets") {
  if (swba::test::kSlowBuild) {
    std::printf("SWBA-SKIP: too long under emulation and the sanitizers (runs on the host)\n");
    return;
  }
  Receiver rx;
  // The textureless corridor; at frame 100 the rig is carried 14 m on, to the start of the
  // textureless stretch (20 m): degraded poses and re-initialisations until the texture is
  // back at 38 m.
  AppConfig c = SimConfig("test_mavlink_out/loss", 300);
  c.sim.scenario = 4;  // drivers::SimScenario::kTextureless
  c.sim.kidnap_at_frame = 100;
  c.sim.kidnap_jump_s = 14.0;
  c.loop.reinit_after_degraded = 10;
  c.loop.deterministic = true;
  c.mavlink.enabled = true;
  c.mavlink.port = rx.port;
  c.mavlink.rate_hz = 1000.0;
  auto app = std::make_unique<App>();
  Packets got;
  got.rx = &rx;
  got.app = app.get();
  app->SetFrameHook(DrainHook, &got);
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  got.Drain();
  const MavlinkHealth& m = app->mavlink().health();
  INFO("sent " << m.sent << " no_cov " << m.no_covariance << " good " << got.quality_good << " degraded "
               << got.quality_degraded << " reinit " << app->health().reinitialisations << " degraded frames "
               << app->health().degraded);
  CHECK(app->allocations_after_init() == 0);
  CHECK(got.received == m.sent);
  CHECK(got.bad == 0);
  CHECK(app->health().reinitialisations >= 1);
  CHECK(got.max_reset == (app->health().reinitialisations & 0xFF));
  CHECK(got.quality_degraded == app->health().degraded);  // every degraded pose is flagged -1
  CHECK(got.quality_good > 0);
  CHECK(got.with_covariance <= got.quality_good);  // never on a degraded pose
  CHECK(got.with_covariance + m.no_covariance == m.sent);
}

TEST_CASE("GIVEN a destination the socket refuses THEN every send is counted as an error and the loop goes on") {
  AppConfig c = SimConfig("test_mavlink_out/refused", swba::test::Frames(20, 20, 5));
  c.mavlink.enabled = true;
  std::snprintf(c.mavlink.address, sizeof(c.mavlink.address), "%s", "255.255.255.255");  // no SO_BROADCAST: EACCES
  auto app = std::make_unique<App>();
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  CHECK(app->health().frames == c.loop.max_frames);
  CHECK(app->mavlink().health().sent == 0);
  CHECK(app->mavlink().health().errors > 0);
  CHECK(app->allocations_after_init() == 0);
}

namespace {
// After each keyframe: the trajectory file on disk (read with open/read into static
// memory: the heap is forbidden here) ends with that frame's line.
struct TumCheck {
  const char* path = nullptr;
  int keyframes = 0, on_disk = 0;
  char buf[1 << 20];
};
void TumHook(void* ctx, App&, const FrameRecord& r) {
  auto* t = static_cast<TumCheck*>(ctx);
  if (!r.keyframe) return;
  ++t->keyframes;
  const int fd = ::open(t->path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  std::size_t n = 0;
  for (ssize_t k; n < sizeof(t->buf) - 1 && (k = ::read(fd, t->buf + n, sizeof(t->buf) - 1 - n)) > 0;) {
    n += static_cast<std::size_t>(k);
  }
  ::close(fd);
  t->buf[n] = '\0';
  const Vec3& p = r.T_wc.translation();
  const Quat& q = r.T_wc.rotation().quaternion();
  char line[192];
  std::snprintf(line, sizeof(line), "%lld.%09lld %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n",
                static_cast<long long>(r.t_ns / 1000000000LL), static_cast<long long>(r.t_ns % 1000000000LL), p.x(),
                p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
  const std::size_t m = std::strlen(line);
  if (n >= m && std::memcmp(t->buf + n - m, line, m) == 0) ++t->on_disk;
}
}  // namespace

TEST_CASE("GIVEN a keyframe THEN the trajectory file on disk already holds its pose") {
  AppConfig c = SimConfig("test_mavlink_out/tum", swba::test::Frames(60, 60, 12));
  auto app = std::make_unique<App>();
  static TumCheck t;
  t.keyframes = t.on_disk = 0;
  t.path = "test_mavlink_out/tum/trajectory.tum";
  app->SetFrameHook(TumHook, &t);
  REQUIRE_OK(app->Init(c));
  REQUIRE_OK(app->Arm());
  CHECK(app->Run() == RunEnd::kMaxFrames);
  REQUIRE_OK(app->Shutdown());  // before INFO: the heap is forbidden until then
  INFO("keyframes " << t.keyframes << ", on disk at the keyframe " << t.on_disk);
  CHECK(t.keyframes >= 2);  // the first, and one at least every window.max_frame_gap (8)
  CHECK(t.on_disk == t.keyframes);
  CHECK(app->allocations_after_init() == 0);
  // And after Shutdown every line is there.
  std::size_t lines = 0;
  for (char ch : swba::test::ReadFile(t.path)) lines += ch == '\n';
  CHECK(lines == c.loop.max_frames + 1);  // with its header
}
