// StaticSlot<T>: storage for one T in static memory, constructed when the board's Init
// knows its configuration (drivers take their config in the constructor) and destroyed
// at exit. No heap: the object lives in the program's .bss.
#pragma once

#include <new>
#include <utility>

namespace swba::app {

template <typename T>
class StaticSlot {
 public:
  StaticSlot() noexcept = default;
  StaticSlot(const StaticSlot&) = delete;
  StaticSlot& operator=(const StaticSlot&) = delete;
  ~StaticSlot() { Reset(); }

  template <typename... Args>
  T& Emplace(Args&&... args) noexcept {
    Reset();
    ptr_ = new (storage_) T(std::forward<Args>(args)...);
    return *ptr_;
  }
  void Reset() noexcept {
    if (ptr_ != nullptr) ptr_->~T();
    ptr_ = nullptr;
  }
  T* get() noexcept { return ptr_; }
  const T* get() const noexcept { return ptr_; }
  T* operator->() noexcept { return ptr_; }
  const T* operator->() const noexcept { return ptr_; }
  explicit operator bool() const noexcept { return ptr_ != nullptr; }

 private:
  alignas(T) unsigned char storage_[sizeof(T)];
  T* ptr_ = nullptr;
};

}  // namespace swba::app
