// The systemd notification protocol (firmware_like/app/sd_notify.hpp) against a unix
// datagram socket bound by the test, as systemd binds $NOTIFY_SOCKET.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "drivers/linux/monotonic_clock.hpp"
#include "test_length.hpp"
#include "firmware_like/app/app.hpp"
#include "firmware_like/app/sd_notify.hpp"
#include "test_support.hpp"

using swba::StatusCode;
using swba::app::SdNotifier;

namespace {

// The receiving end: a bound, non-blocking datagram socket.
struct Listener {
  int fd = -1;
  std::string name;  // what goes into NOTIFY_SOCKET
  explicit Listener(bool abstract) {
    fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    REQUIRE(fd >= 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    char path[64];
    std::snprintf(path, sizeof(path), "%sswba-notify-test-%d", abstract ? "@" : "/tmp/", static_cast<int>(::getpid()));
    name = path;
    std::memcpy(a.sun_path, path, name.size());
    if (abstract) a.sun_path[0] = '\0';
    if (!abstract) ::unlink(path);
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size())) == 0);
  }
  ~Listener() {
    ::close(fd);
    if (name[0] == '/') ::unlink(name.c_str());
  }
  std::vector<std::string> Drain() {
    std::vector<std::string> got;
    char buf[256];
    for (;;) {
      const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
      if (n < 0) break;
      got.emplace_back(buf, static_cast<std::size_t>(n));
    }
    return got;
  }
};

}  // namespace

TEST_CASE("sd_notify: READY=1, then WATCHDOG=1 at half the period, on a path socket") {
  Listener l(false);
  SdNotifier n;
  REQUIRE_OK(n.Open(l.name.c_str(), "200000", nullptr));  // WatchdogSec=200ms
  CHECK(n.enabled());
  CHECK(n.watchdog_interval_ns() == 100000000);
  REQUIRE_OK(n.Ready());
  CHECK(l.Drain() == std::vector<std::string>{"READY=1"});
  // A loop turning every 10 ms for 1 s: the first tick sends, then one every 100 ms.
  // (Drained as it goes: a unix datagram queue holds 10 by default, as systemd reads them.)
  const std::int64_t t0 = 5000000000;
  std::vector<std::string> got;
  for (int i = 0; i <= 100; ++i) {
    n.Tick(t0 + static_cast<std::int64_t>(i) * 10000000);
    for (const std::string& m : l.Drain()) got.push_back(m);
  }
  CHECK(got.size() == 11);  // t0, t0 + 100 ms, ..., t0 + 1 s
  for (const std::string& m : got) CHECK(m == "WATCHDOG=1");
  CHECK(n.watchdog_sent() == 11);
  CHECK(n.send_errors() == 0);
}

TEST_CASE("sd_notify: an abstract socket name, and no watchdog without WATCHDOG_USEC") {
  Listener l(true);
  SdNotifier n;
  REQUIRE_OK(n.Open(l.name.c_str(), nullptr, nullptr));
  REQUIRE_OK(n.Ready());
  n.Tick(1000000000);
  CHECK(l.Drain() == std::vector<std::string>{"READY=1"});
  CHECK(n.watchdog_interval_ns() == 0);
  // A watchdog meant for another process is not ours to feed.
  REQUIRE_OK(n.Open(l.name.c_str(), "1000000", "1"));
  CHECK(n.watchdog_interval_ns() == 0);
  REQUIRE_OK(n.Open(l.name.c_str(), "1000000", std::to_string(::getpid()).c_str()));
  CHECK(n.watchdog_interval_ns() == 500000000);
}

TEST_CASE("sd_notify: not under systemd every call is a no-op, bad values are refused") {
  SdNotifier n;
  REQUIRE_OK(n.Open(nullptr, "1000000", nullptr));
  CHECK_FALSE(n.enabled());
  REQUIRE_OK(n.Ready());
  n.Tick(0);
  CHECK(n.watchdog_sent() == 0);
  CHECK(n.Open("relative/path", nullptr, nullptr).code() == StatusCode::kInvalidArgument);
  CHECK(n.Open(std::string(200, '/').c_str(), nullptr, nullptr).code() == StatusCode::kInvalidArgument);
  // A socket nobody listens on: the send fails, is counted, and the loop goes on.
  REQUIRE_OK(n.Open("/tmp/swba-notify-test-nobody", "100000", nullptr));
  CHECK(n.Ready().code() == StatusCode::kIoError);
  n.Tick(0);
  CHECK(n.send_errors() == 2);
  CHECK(n.watchdog_sent() == 0);
  // Garbage in WATCHDOG_USEC: no watchdog.
  REQUIRE_OK(n.Open("/tmp/swba-notify-test-nobody", "12ms", nullptr));
  CHECK(n.watchdog_interval_ns() == 0);
}

// Counts what arrived without allocating (the loop's allocation guard is on).
struct Received {
  Listener* listener;
  int watchdog = 0;
  int other = 0;
  void Drain() {
    char buf[64];
    for (;;) {
      const ssize_t n = ::recv(listener->fd, buf, sizeof(buf), 0);
      if (n < 0) break;
      (n == 10 && std::memcmp(buf, "WATCHDOG=1", 10) == 0 ? watchdog : other) += 1;
    }
  }
};

void DrainHook(void* ctx, swba::app::App&, const swba::app::FrameRecord&) { static_cast<Received*>(ctx)->Drain(); }

TEST_CASE("sd_notify: the frame loop feeds the watchdog") {
  Listener l(false);
  SdNotifier n;
  REQUIRE_OK(n.Open(l.name.c_str(), "20000", nullptr));  // 20 ms: WATCHDOG=1 every 10 ms
  swba::app::AppConfig c;
  c.board = swba::app::BoardKind::kSim;
  c.loop.max_frames = swba::test::kSlowBuild ? 10 : 40;  // seconds per frame under qemu
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", "test_sd_notify_out");
  auto app = std::make_unique<swba::app::App>();
  app->SetWatchdog(&n);
  Received got{&l};
  app->SetFrameHook(DrainHook, &got);
  REQUIRE_OK(app->Init(c));
  REQUIRE_OK(app->Arm());
  const std::int64_t t0 = swba::drivers::MonotonicClock().NowNs();
  CHECK(app->Run(nullptr) == swba::app::RunEnd::kMaxFrames);
  const std::int64_t elapsed = swba::drivers::MonotonicClock().NowNs() - t0;
  REQUIRE_OK(app->Shutdown());
  got.Drain();
  INFO("run " << elapsed / 1000000 << " ms, " << n.watchdog_sent() << " sent, " << n.send_errors() << " errors");
  CHECK(n.send_errors() == 0);
  CHECK(n.watchdog_sent() >= 2);  // the first turn of the loop, and later ones
  // At most one per 10 ms (the loop also turns while it waits for a frame, so per frame
  // there can be several).
  CHECK(n.watchdog_sent() <= static_cast<std::uint64_t>(elapsed / 10000000) + 1);
  CHECK(got.watchdog == static_cast<int>(n.watchdog_sent()));
  CHECK(got.other == 0);
  CHECK(app->allocations_after_init() == 0);
}
