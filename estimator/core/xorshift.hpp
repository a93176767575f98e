// Marsaglia's 32-bit xorshift (13, 17, 5): the one pseudo-random sequence of the estimator
// (RANSAC samples, the BRIEF pattern, the loop vocabulary). Fixed and seeded by the caller,
// so every run, build and board draws the same numbers. constexpr: the BRIEF pattern is
// drawn at compile time.
#pragma once

#include <cstdint>

namespace swba {

constexpr std::uint32_t XorShift(std::uint32_t* s) noexcept {
  std::uint32_t x = *s;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  *s = x;
  return x;
}

}  // namespace swba
