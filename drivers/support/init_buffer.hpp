// InitBuffer<T>: an array allocated once at init (Open/Configure) and never resized.
//
// The only heap use drivers make. Allocation failure is a Status, not an exception.
#pragma once

#include <cstddef>
#include <new>

#include "common/status.hpp"

namespace swba::drivers {

template <typename T>
class InitBuffer {
 public:
  InitBuffer() = default;
  ~InitBuffer() { delete[] data_; }
  InitBuffer(const InitBuffer&) = delete;
  InitBuffer& operator=(const InitBuffer&) = delete;

  // Allocates n value-initialised elements (keeps the buffer when it is already that size).
  Status Allocate(std::size_t n) noexcept {
    if (n == size_ && data_ != nullptr) return Status::Ok();
    delete[] data_;
    data_ = nullptr;
    size_ = 0;
    if (n == 0) return Status::Ok();
    data_ = new (std::nothrow) T[n]();
    if (data_ == nullptr) return Status(StatusCode::kCapacityExceeded, "out of memory at init");
    size_ = n;
    return Status::Ok();
  }
  void Free() noexcept {
    delete[] data_;
    data_ = nullptr;
    size_ = 0;
  }
  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  std::size_t size() const noexcept { return size_; }
  T& operator[](std::size_t i) noexcept { return data_[i]; }
  const T& operator[](std::size_t i) const noexcept { return data_[i]; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace swba::drivers
