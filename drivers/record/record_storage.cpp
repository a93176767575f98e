#include "drivers/record/record_storage.hpp"

#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace swba::drivers {
namespace {

// write(2) until done; false with errno set on failure.
bool WriteAll(int fd, const void* data, std::size_t size) noexcept {
  const std::uint8_t* p = static_cast<const std::uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) {
      errno = EIO;
      return false;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

StatusCode StatusCodeForErrno(int error_number) noexcept {
  return error_number == ENOSPC || error_number == EDQUOT || error_number == EFBIG ? StatusCode::kCapacityExceeded
                                                                                  : StatusCode::kIoError;
}

PosixStorage::~PosixStorage() {
  for (int i = 0; i < kMaxLogs; ++i) Close(i);
}

Status PosixStorage::Fail(const char* message) noexcept {
  errno_ = errno;
  return Status(StatusCodeForErrno(errno_), message);
}

Status PosixStorage::MakeDirectories(const char* path) noexcept {
  char buf[1024];
  const int n = std::snprintf(buf, sizeof(buf), "%s", path);
  if (n < 0 || static_cast<std::size_t>(n) >= sizeof(buf)) return Status(StatusCode::kInvalidArgument, "path too long");
  for (int i = 1; i <= n; ++i) {
    if (buf[i] != '/' && buf[i] != '\0') continue;
    const char keep = buf[i];
    buf[i] = '\0';
    if (::mkdir(buf, 0755) != 0 && errno != EEXIST) return Fail("cannot create the directory");
    buf[i] = keep;
  }
  return Status::Ok();
}

Status PosixStorage::WriteFile(const char* path, const std::uint8_t* data, std::size_t size) noexcept {
  int fd;
  do {
    fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) return Fail("cannot create the file");
  if (!WriteAll(fd, data, size) || ::fsync(fd) != 0) {
    const Status s = Fail("write failed");
    ::close(fd);
    ::unlink(path);
    return s;
  }
  if (::close(fd) != 0) {
    const Status s = Fail("close failed");
    ::unlink(path);
    return s;
  }
  return Status::Ok();
}

void PosixStorage::Remove(const char* path) noexcept { (void)::unlink(path); }

Status PosixStorage::SyncDirectory(const char* path) noexcept {
  const int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return Fail("cannot open the directory");
  const int r = ::fsync(fd);
  const Status s = r == 0 ? Status::Ok() : Fail("directory fsync failed");
  ::close(fd);
  return s;
}

Status PosixStorage::OpenLog(const char* path, int* handle) noexcept {
  int slot = -1;
  for (int i = 0; i < kMaxLogs && slot < 0; ++i) slot = fds_[i] < 0 ? i : -1;
  if (slot < 0) return Status(StatusCode::kCapacityExceeded, "too many open logs");
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Fail("cannot create the file");
  fds_[slot] = fd;
  sizes_[slot] = 0;
  *handle = slot;
  return Status::Ok();
}

Status PosixStorage::Append(int handle, const char* text, std::size_t size) noexcept {
  if (handle < 0 || handle >= kMaxLogs || fds_[handle] < 0) return Status(StatusCode::kNotFound, "no such log");
  const int fd = fds_[handle];
  if (!WriteAll(fd, text, size)) {
    const Status s = Fail("write failed");
    // A row is written whole or not at all: a reader never sees half a line.
    if (::ftruncate(fd, static_cast<off_t>(sizes_[handle])) == 0) (void)::lseek(fd, 0, SEEK_END);
    return s;
  }
  sizes_[handle] += size;
  return Status::Ok();
}

Status PosixStorage::Truncate(int handle, std::size_t size) noexcept {
  if (handle < 0 || handle >= kMaxLogs || fds_[handle] < 0) return Status(StatusCode::kNotFound, "no such log");
  if (::ftruncate(fds_[handle], static_cast<off_t>(size)) != 0) return Fail("truncate failed");
  (void)::lseek(fds_[handle], 0, SEEK_END);
  sizes_[handle] = size;
  return Status::Ok();
}

void PosixStorage::Close(int handle) noexcept {
  if (handle < 0 || handle >= kMaxLogs || fds_[handle] < 0) return;
  (void)::fsync(fds_[handle]);
  ::close(fds_[handle]);
  fds_[handle] = -1;
}

}  // namespace swba::drivers
