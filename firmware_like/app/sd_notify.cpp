#include "firmware_like/app/sd_notify.hpp"

#include <errno.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace swba::app {

static_assert(sizeof(sockaddr_un) <= 110, "address_ holds a sockaddr_un");

Status SdNotifier::Open(const char* notify_socket, const char* watchdog_usec, const char* watchdog_pid) noexcept {
  Close();
  if (notify_socket == nullptr || notify_socket[0] == '\0') return Status::Ok();  // not under systemd
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  const std::size_t n = std::strlen(notify_socket);
  if (n >= sizeof(a.sun_path)) return Status(StatusCode::kInvalidArgument, "NOTIFY_SOCKET path too long", "NOTIFY_SOCKET");
  if (notify_socket[0] != '/' && notify_socket[0] != '@') {
    return Status(StatusCode::kInvalidArgument, "NOTIFY_SOCKET is neither a path nor an abstract name", "NOTIFY_SOCKET");
  }
  std::memcpy(a.sun_path, notify_socket, n);
  if (a.sun_path[0] == '@') a.sun_path[0] = '\0';  // abstract namespace
  address_length_ = static_cast<unsigned>(offsetof(sockaddr_un, sun_path) + n);
  std::memcpy(address_, &a, sizeof(a));
  interval_ns_ = 0;
  if (watchdog_usec != nullptr) {
    char* end = nullptr;
    const unsigned long long us = std::strtoull(watchdog_usec, &end, 10);
    const bool ours = watchdog_pid == nullptr ||
                      std::strtoll(watchdog_pid, nullptr, 10) == static_cast<long long>(::getpid());
    // Half the period, as sd_watchdog_enabled(3) advises; at most a day.
    if (end != watchdog_usec && *end == '\0' && us > 0 && us <= 86400000000ull && ours) {
      interval_ns_ = static_cast<std::int64_t>(us) * 1000 / 2;
    }
  }
  // Non-blocking: a full receive queue (systemd not reading) must not stall the frame loop;
  // the send fails with EAGAIN and is counted.
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return Status(StatusCode::kIoError, "cannot create the notify socket", "NOTIFY_SOCKET", errno);
  fd_ = fd;
  watchdog_pending_first_ = true;
  return Status::Ok();
}

Status SdNotifier::OpenFromEnvironment() noexcept {
  return Open(std::getenv("NOTIFY_SOCKET"), std::getenv("WATCHDOG_USEC"), std::getenv("WATCHDOG_PID"));
}

void SdNotifier::Close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  interval_ns_ = 0;
}

Status SdNotifier::Send(const char* message) noexcept {
  if (fd_ < 0) return Status::Ok();
  ssize_t r;
  do {
    r = ::sendto(fd_, message, std::strlen(message), MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(address_),
                 static_cast<socklen_t>(address_length_));
  } while (r < 0 && errno == EINTR);
  if (r < 0) {
    ++send_errors_;
    return Status(StatusCode::kIoError, "sd_notify: sendto failed", "NOTIFY_SOCKET", errno);
  }
  return Status::Ok();
}

void SdNotifier::Tick(std::int64_t now_ns) noexcept {
  if (fd_ < 0 || interval_ns_ <= 0) return;
  if (!watchdog_pending_first_ && now_ns - last_watchdog_ns_ < interval_ns_) return;
  if (Send("WATCHDOG=1").ok()) ++watchdog_sent_;
  // A failed send is counted and tried again at the next interval, not at every frame.
  last_watchdog_ns_ = now_ns;
  watchdog_pending_first_ = false;
}

}  // namespace swba::app
