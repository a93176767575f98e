// StaticVector<T, N>: a vector with its storage inline; it never allocates.
//
// Signatures take the capacity-erased base `VectorRef<T>` (ETL's ivector<T>), so a
// function can fill a StaticVector of any capacity without being a template.
// Policy when full: push_back/emplace_back do nothing and report it (false / null);
// the caller applies its documented drop policy and counts it.
#pragma once

#include <cstddef>
#include <new>
#include <type_traits>
#include <utility>

#include "common/assert.hpp"

namespace swba {

template <typename T>
class VectorRef {
 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  VectorRef(const VectorRef&) = delete;
  VectorRef& operator=(const VectorRef&) = delete;

  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  bool empty() const noexcept { return size_ == 0; }
  bool full() const noexcept { return size_ == capacity_; }

  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  T* begin() noexcept { return data_; }
  T* end() noexcept { return data_ + size_; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }

  T& operator[](std::size_t i) noexcept {
    SWBA_ASSERT_MSG(i < size_, "StaticVector index out of range");
    return data_[i];
  }
  const T& operator[](std::size_t i) const noexcept {
    SWBA_ASSERT_MSG(i < size_, "StaticVector index out of range");
    return data_[i];
  }
  T& front() noexcept { return (*this)[0]; }
  T& back() noexcept { return (*this)[size_ - 1]; }
  const T& front() const noexcept { return (*this)[0]; }
  const T& back() const noexcept { return (*this)[size_ - 1]; }

  // Returns false (and changes nothing) when full.
  [[nodiscard]] bool push_back(const T& value) noexcept {
    if (full()) return false;
    new (data_ + size_) T(value);
    ++size_;
    return true;
  }
  [[nodiscard]] bool push_back(T&& value) noexcept {
    if (full()) return false;
    new (data_ + size_) T(std::move(value));
    ++size_;
    return true;
  }
  // Returns the new element, or null (and changes nothing) when full.
  template <typename... Args>
  [[nodiscard]] T* emplace_back(Args&&... args) noexcept {
    if (full()) return nullptr;
    T* p = new (data_ + size_) T(std::forward<Args>(args)...);
    ++size_;
    return p;
  }
  void pop_back() noexcept {
    SWBA_ASSERT_MSG(size_ > 0, "pop_back on an empty StaticVector");
    --size_;
    data_[size_].~T();
  }
  void clear() noexcept {
    while (size_ > 0) pop_back();
  }
  // Grows with value-initialised elements or shrinks; false (unchanged) above capacity.
  [[nodiscard]] bool resize(std::size_t n) noexcept {
    if (n > capacity_) return false;
    while (size_ > n) pop_back();
    while (size_ < n) {
      new (data_ + size_) T();
      ++size_;
    }
    return true;
  }
  // O(1): moves the last element into slot i. Order is not kept.
  void erase_unordered(std::size_t i) noexcept {
    SWBA_ASSERT_MSG(i < size_, "erase_unordered index out of range");
    if (i != size_ - 1) data_[i] = std::move(data_[size_ - 1]);
    pop_back();
  }
  // O(n): keeps order.
  void erase(std::size_t i) noexcept {
    SWBA_ASSERT_MSG(i < size_, "erase index out of range");
    for (std::size_t k = i + 1; k < size_; ++k) data_[k - 1] = std::move(data_[k]);
    pop_back();
  }
  // Keeps the elements for which keep(x) is true, in order; returns how many were removed.
  template <typename Pred>
  std::size_t erase_if_not(Pred keep) noexcept {
    std::size_t w = 0;
    const std::size_t n = size_;
    for (std::size_t r = 0; r < n; ++r) {
      if (keep(data_[r])) {
        if (w != r) data_[w] = std::move(data_[r]);
        ++w;
      }
    }
    const std::size_t removed = n - w;
    while (size_ > w) pop_back();
    return removed;
  }

 protected:
  VectorRef(T* data, std::size_t capacity) noexcept : data_(data), capacity_(capacity) {}
  ~VectorRef() = default;

  T* data_;
  std::size_t size_ = 0;
  std::size_t capacity_;
};

template <typename T, std::size_t N>
class StaticVector final : public VectorRef<T> {
  static_assert(N > 0, "StaticVector needs a capacity");

 public:
  static constexpr std::size_t kCapacity = N;

  StaticVector() noexcept : VectorRef<T>(Storage(), N) {}
  StaticVector(const StaticVector& other) noexcept : VectorRef<T>(Storage(), N) {
    for (const T& x : other) (void)this->push_back(x);
  }
  StaticVector& operator=(const StaticVector& other) noexcept {
    if (this != &other) {
      this->clear();
      for (const T& x : other) (void)this->push_back(x);
    }
    return *this;
  }
  ~StaticVector() { this->clear(); }

 private:
  T* Storage() noexcept { return std::launder(reinterpret_cast<T*>(storage_)); }
  alignas(T) unsigned char storage_[N * sizeof(T)];
};

}  // namespace swba
