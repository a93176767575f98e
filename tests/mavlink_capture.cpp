// swba_mavlink_capture OUT_DIR [FRAMES]: runs the loop on the sim board with the MAVLink
// output enabled towards a UDP socket bound here on the loopback, and writes what went out
// for an independent decoder (tests/mavlink_decode.cjs, node-mavlink):
//   OUT_DIR/packets.bin     every datagram received: 2-byte little-endian length, bytes
//   OUT_DIR/published.csv   per packet sent, the fields swba put in it (floats as %.9g)
// Exit 0 when the run ended normally and every packet sent was received.
#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/app/app.hpp"

using namespace swba;
using namespace swba::app;

namespace {

struct Capture {
  int fd = -1;
  // Reserved before the run, so that the hook (the heap is forbidden there) never grows them.
  std::vector<std::uint8_t> bytes;  // kSlot bytes per packet
  std::vector<std::uint16_t> sizes;
  static constexpr std::size_t kSlot = 256;
  std::vector<mavlink::Odometry> published;
  std::vector<std::uint8_t> seqs;
  std::uint64_t sent_seen = 0;
  void Drain() {
    for (;;) {
      std::uint8_t b[kSlot];
      const ssize_t n = ::recv(fd, b, sizeof(b), 0);
      if (n < 0) break;
      if (sizes.size() < sizes.capacity()) {
        std::copy(b, b + n, bytes.begin() + static_cast<std::ptrdiff_t>(kSlot * sizes.size()));
        sizes.push_back(static_cast<std::uint16_t>(n));
      }
    }
  }
};

void Hook(void* ctx, App& app, const FrameRecord&) {
  auto* c = static_cast<Capture*>(ctx);
  const MavlinkOutput& m = app.mavlink();
  if (m.health().sent != c->sent_seen && c->published.size() < c->published.capacity()) {
    c->sent_seen = m.health().sent;
    c->published.push_back(m.last_message());
    c->seqs.push_back(m.last_packet()[4]);
  }
  c->Drain();
}

void PrintFloat(std::FILE* f, float v) {
  if (std::isnan(v)) std::fputs(",nan", f);
  else std::fprintf(f, ",%.9g", static_cast<double>(v));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: swba_mavlink_capture OUT_DIR [FRAMES]\n");
    return 2;
  }
  const std::string out = argv[1];
  const std::uint64_t frames = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 400;
  Capture cap;
  cap.fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  if (cap.fd < 0 || ::bind(cap.fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(cap.fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    std::perror("swba_mavlink_capture: socket");
    return 1;
  }
  AppConfig c;
  c.board = BoardKind::kSim;
  // The textureless corridor, and at frame 100 a jump to the start of its blank stretch: good poses,
  // then degraded ones and re-initialisations until the texture is back, then good again.
  c.sim.scenario = 4;
  c.sim.kidnap_at_frame = 100;
  c.sim.kidnap_jump_s = 14.0;
  c.loop.max_frames = frames;
  c.loop.reinit_after_degraded = 10;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.loop.deterministic = true;
  c.output.quiet = true;
  c.output.record_capacity = 10;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out.c_str());
  c.mavlink.enabled = true;
  c.mavlink.port = ntohs(a.sin_port);
  c.mavlink.rate_hz = 10.0;  // half the frames at 20 Hz: the pacing is exercised too
  c.mavlink.system_id = 7;
  c.mavlink.component_id = 197;
  c.mavlink.T_body_camera = SE3(SO3::Exp(Vec3(0.02, -0.05, 0.01)), Vec3(0.12, 0.0, -0.03)) * c.mavlink.T_body_camera;
  cap.bytes.assign((frames + 16) * Capture::kSlot, 0);
  cap.sizes.reserve(frames + 16);
  cap.published.reserve(frames + 16);
  cap.seqs.reserve(frames + 16);
  auto app = std::make_unique<App>();
  app->SetFrameHook(Hook, &cap);
  ConfigError err;
  Status s = app->Init(c, &err);
  if (!s.ok()) {
    std::fprintf(stderr, "swba_mavlink_capture: %s\n", err.text);
    return 1;
  }
  s = app->Arm();
  if (!s.ok()) return 1;
  app->Run();
  (void)app->Shutdown();
  cap.Drain();
  ::close(cap.fd);

  std::FILE* bin = std::fopen((out + "/packets.bin").c_str(), "wb");
  std::FILE* csv = std::fopen((out + "/published.csv").c_str(), "w");
  if (bin == nullptr || csv == nullptr) return 1;
  for (std::size_t k = 0; k < cap.sizes.size(); ++k) {
    const std::uint16_t size = cap.sizes[k];
    const std::uint8_t n[2] = {static_cast<std::uint8_t>(size & 0xFF), static_cast<std::uint8_t>(size >> 8)};
    std::fwrite(n, 1, 2, bin);
    std::fwrite(cap.bytes.data() + Capture::kSlot * k, 1, size, bin);
  }
  std::fprintf(csv, "seq,sysid,compid,time_usec,x,y,z,q0,q1,q2,q3,vx,vy,vz,rollspeed,pitchspeed,yawspeed");
  for (int i = 0; i < 21; ++i) std::fprintf(csv, ",pc%d", i);
  for (int i = 0; i < 21; ++i) std::fprintf(csv, ",vc%d", i);
  std::fprintf(csv, ",frame_id,child_frame_id,reset_counter,estimator_type,quality\n");
  for (std::size_t k = 0; k < cap.published.size(); ++k) {
    const mavlink::Odometry& m = cap.published[k];
    std::fprintf(csv, "%u,%u,%u,%" PRIu64, cap.seqs[k], c.mavlink.system_id, c.mavlink.component_id, m.time_usec);
    for (float v : {m.x, m.y, m.z, m.q[0], m.q[1], m.q[2], m.q[3], m.vx, m.vy, m.vz, m.rollspeed, m.pitchspeed,
                    m.yawspeed}) {
      PrintFloat(csv, v);
    }
    for (float v : m.pose_covariance) PrintFloat(csv, v);
    for (float v : m.velocity_covariance) PrintFloat(csv, v);
    std::fprintf(csv, ",%u,%u,%u,%u,%d\n", m.frame_id, m.child_frame_id, m.reset_counter, m.estimator_type, m.quality);
  }
  std::fclose(bin);
  std::fclose(csv);
  const MavlinkHealth& h = app->mavlink().health();
  std::printf("swba_mavlink_capture: %llu frames, %llu reinitialisations, %llu sent, %zu received, %zu published, "
              "%llu heap allocations after init\n",
              static_cast<unsigned long long>(app->health().frames),
              static_cast<unsigned long long>(app->health().reinitialisations),
              static_cast<unsigned long long>(h.sent), cap.sizes.size(), cap.published.size(),
              static_cast<unsigned long long>(app->allocations_after_init()));
  return h.sent == cap.sizes.size() && cap.sizes.size() == cap.published.size() ? 0 : 1;
}
