// RecordStorage: the write layer under the EuRoC writer, an interface so that a test can
// fail any single write (disk full, I/O error) and check what the folder holds afterwards.
//
// PosixStorage is the real one: open/write/fsync/close on file descriptors (stdio's fopen
// allocates; these calls do not). Every call reports errno at the boundary: the Status
// carries the message, errno() the number of the last failure.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"

namespace swba::drivers {

class RecordStorage {
 public:
  virtual ~RecordStorage() = default;
  // mkdir -p.
  virtual Status MakeDirectories(const char* path) noexcept = 0;
  // Creates (or replaces) `path` with exactly these bytes, fsyncs and closes it. On failure
  // the partial file is removed.
  virtual Status WriteFile(const char* path, const std::uint8_t* data, std::size_t size) noexcept = 0;
  // Removes a file (a pair's first image when its second could not be written).
  virtual void Remove(const char* path) noexcept = 0;
  // fsync of a directory: the names of the files just written are on disk too.
  virtual Status SyncDirectory(const char* path) noexcept = 0;
  // An append-only text file (created empty, or truncated); a handle >= 0 in *handle.
  virtual Status OpenLog(const char* path, int* handle) noexcept = 0;
  // Appends the whole text or nothing: a short write is cut back to the previous end.
  virtual Status Append(int handle, const char* text, std::size_t size) noexcept = 0;
  // Cuts a log back to `size` bytes (undoing a row whose partner could not be written).
  virtual Status Truncate(int handle, std::size_t size) noexcept = 0;
  virtual void Close(int handle) noexcept = 0;
  // errno of the last failure (0: none).
  virtual int error_number() const noexcept = 0;
};

class PosixStorage final : public RecordStorage {
 public:
  static constexpr int kMaxLogs = 8;

  ~PosixStorage() override;
  Status MakeDirectories(const char* path) noexcept override;
  Status WriteFile(const char* path, const std::uint8_t* data, std::size_t size) noexcept override;
  void Remove(const char* path) noexcept override;
  Status SyncDirectory(const char* path) noexcept override;
  Status OpenLog(const char* path, int* handle) noexcept override;
  Status Append(int handle, const char* text, std::size_t size) noexcept override;
  Status Truncate(int handle, std::size_t size) noexcept override;
  void Close(int handle) noexcept override;
  int error_number() const noexcept override { return errno_; }

 private:
  Status Fail(const char* message) noexcept;

  int fds_[kMaxLogs] = {-1, -1, -1, -1, -1, -1, -1, -1};
  std::size_t sizes_[kMaxLogs] = {};
  int errno_ = 0;
};

// The Status code for an errno: kCapacityExceeded for a full disk or quota, else kIoError.
StatusCode StatusCodeForErrno(int error_number) noexcept;

}  // namespace swba::drivers
