// SdNotifier: the systemd notification protocol (sd_notify(3)) without libsystemd.
//
// systemd passes a unix datagram socket in $NOTIFY_SOCKET (a path, or an abstract name
// written with a leading '@') and, with WatchdogSec= set, the watchdog period in
// $WATCHDOG_USEC (and the pid it is meant for in $WATCHDOG_PID). swba_fw sends "READY=1"
// once Init and Arm succeeded (Type=notify: the unit is started when the cameras stream) and
// "WATCHDOG=1" from the frame loop at half the period, so a loop that hangs (a wedged ioctl,
// a deadlock) is killed and restarted by systemd. Without $NOTIFY_SOCKET every call is a
// no-op. The socket is opened at Open (Init time); sending is one sendto, no allocation.
#pragma once

#include <cstdint>

#include "common/status.hpp"

namespace swba::app {

class SdNotifier {
 public:
  SdNotifier() noexcept = default;
  ~SdNotifier() { Close(); }
  SdNotifier(const SdNotifier&) = delete;
  SdNotifier& operator=(const SdNotifier&) = delete;

  // The environment's values (null = unset): OpenFromEnvironment passes getenv's. A
  // watchdog_pid other than ours disables the watchdog (it is meant for another process).
  Status Open(const char* notify_socket, const char* watchdog_usec, const char* watchdog_pid) noexcept;
  Status OpenFromEnvironment() noexcept;
  void Close() noexcept;

  // "READY=1".
  Status Ready() noexcept { return Send("READY=1"); }
  // Sends "WATCHDOG=1" when half the watchdog period has passed since the last one (or none
  // was sent yet). now_ns: CLOCK_MONOTONIC [ns].
  void Tick(std::int64_t now_ns) noexcept;
  Status Send(const char* message) noexcept;

  bool enabled() const noexcept { return fd_ >= 0; }
  std::int64_t watchdog_interval_ns() const noexcept { return interval_ns_; }  // 0: no watchdog
  std::uint64_t watchdog_sent() const noexcept { return watchdog_sent_; }
  std::uint64_t send_errors() const noexcept { return send_errors_; }

 private:
  int fd_ = -1;
  unsigned char address_[110] = {};  // sockaddr_un
  unsigned address_length_ = 0;
  std::int64_t interval_ns_ = 0;      // half of WATCHDOG_USEC [ns]
  std::int64_t last_watchdog_ns_ = 0;
  bool watchdog_pending_first_ = true;
  std::uint64_t watchdog_sent_ = 0;
  std::uint64_t send_errors_ = 0;
};

}  // namespace swba::app
