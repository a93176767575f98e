// Shared by the recorder tests: synthetic pairs, a write layer that fails on demand, and
// reading an EuRoC folder back through the replay driver.
#pragma once

#include <errno.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "drivers/record/record_storage.hpp"
#include "drivers/replay/dataset_replay.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::test {

// 64-bit FNV-1a of an image's pixels (row by row: the stride is not hashed).
inline std::uint64_t HashImage(const ImageView& v) {
  std::uint64_t h = 1469598103934665603ull;
  for (int y = 0; y < v.height; ++y) {
    const std::uint8_t* row = v.Row(y);
    for (int x = 0; x < v.width; ++x) h = (h ^ row[x]) * 1099511628211ull;
  }
  return h;
}

struct PairDigest {
  std::int64_t left_ns = 0, right_ns = 0;
  std::uint64_t left_hash = 0, right_hash = 0;
  bool operator==(const PairDigest& o) const {
    return left_ns == o.left_ns && right_ns == o.right_ns && left_hash == o.left_hash && right_hash == o.right_hash;
  }
};

inline PairDigest DigestOf(const hal::StereoFrame& f) {
  return PairDigest{f.left_meta.timestamp_ns, f.right_meta.timestamp_ns, HashImage(f.left), HashImage(f.right)};
}

// Every pair an EuRoC folder replays (the replay driver, as swba_replay --euroc reads it).
inline std::vector<PairDigest> ReplayDigests(const std::string& root, std::string* error) {
  std::vector<PairDigest> out;
  drivers::ReplayConfig c;
  c.kind = drivers::DatasetKind::kEuroc;
  c.root = root.c_str();
  drivers::DatasetReplay replay(c);
  Status s = replay.Open();
  if (s.ok()) s = replay.Configure(replay.NativeConfig());
  if (s.ok()) s = replay.Start();
  if (!s.ok()) {
    *error = std::string(s.key() != nullptr ? s.key() : "") + ": " + s.message();
    return out;
  }
  for (;;) {
    hal::StereoFrame f;
    s = replay.WaitPair(0, &f);
    if (s.code() == StatusCode::kOutOfRange) break;
    if (!s.ok()) {
      *error = std::string("pair ") + std::to_string(out.size()) + ": " + s.message();
      break;
    }
    out.push_back(DigestOf(f));
    (void)replay.Release(f);
  }
  return out;
}

// Data rows (not '#') of a text file.
inline std::size_t CountRows(const std::string& path) {
  std::size_t n = 0;
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    char line[4096];
    while (std::fgets(line, sizeof(line), f) != nullptr) n += line[0] != '#' && line[0] != '\n' ? 1u : 0u;
    std::fclose(f);
  }
  return n;
}

// The POSIX layer with one injected failure: the `fail_at`-th call (0-based, counted from
// Arm) of one operation returns `error_number` without touching the disk.
class FaultyStorage final : public drivers::RecordStorage {
 public:
  enum class Op { kWriteFile, kAppend, kSyncDirectory };
  FaultyStorage(Op op, int fail_at, int error_number) : op_(op), fail_at_(fail_at), errno_fault_(error_number) {}
  void Arm() { armed_ = true; }

  Status MakeDirectories(const char* path) noexcept override { return real_.MakeDirectories(path); }
  Status WriteFile(const char* path, const std::uint8_t* data, std::size_t size) noexcept override {
    if (Hit(Op::kWriteFile)) return Injected();
    return real_.WriteFile(path, data, size);
  }
  void Remove(const char* path) noexcept override { real_.Remove(path); }
  Status SyncDirectory(const char* path) noexcept override {
    if (Hit(Op::kSyncDirectory)) return Injected();
    return real_.SyncDirectory(path);
  }
  Status OpenLog(const char* path, int* handle) noexcept override { return real_.OpenLog(path, handle); }
  Status Append(int handle, const char* text, std::size_t size) noexcept override {
    if (Hit(Op::kAppend)) return Injected();
    return real_.Append(handle, text, size);
  }
  Status Truncate(int handle, std::size_t size) noexcept override { return real_.Truncate(handle, size); }
  void Close(int handle) noexcept override { real_.Close(handle); }
  int error_number() const noexcept override { return injected_ ? errno_fault_ : real_.error_number(); }
  bool injected() const { return injected_; }

 private:
  bool Hit(Op op) {
    if (!armed_ || op != op_ || injected_) return false;
    if (calls_++ != fail_at_) return false;
    injected_ = true;
    return true;
  }
  Status Injected() const {
    return Status(drivers::StatusCodeForErrno(errno_fault_), errno_fault_ == ENOSPC ? "injected: disk full" : "injected: I/O error");
  }
  drivers::PosixStorage real_;
  Op op_;
  int fail_at_;
  int errno_fault_;
  int calls_ = 0;
  bool armed_ = false;
  bool injected_ = false;
};

inline std::string FreshDir(const std::string& name) {
  const std::string d = (std::filesystem::temp_directory_path() / ("swba_" + name + "_" + std::to_string(::getpid()))).string();
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace swba::test
