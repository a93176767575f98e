#include "drivers/support/spng_arena.hpp"

#include <spng.h>

#include <cstring>

namespace swba::drivers {
namespace {

thread_local SpngArena* t_arena = nullptr;

constexpr std::size_t kAlign = 16;
constexpr std::size_t kHeader = 16;  // holds the block size, keeps payloads aligned

std::size_t RoundUp(std::size_t n) { return (n + kAlign - 1) & ~(kAlign - 1); }

void* ArenaMalloc(std::size_t size) {
  SpngArena* a = t_arena;
  if (a == nullptr) return nullptr;
  const std::size_t need = kHeader + RoundUp(size);
  if (a->used + need > a->capacity) {
    a->exhausted = true;
    return nullptr;
  }
  std::uint8_t* block = a->base + a->used;
  std::memcpy(block, &size, sizeof(size));
  a->last_block = a->used;
  a->used += need;
  if (a->used > a->high_water) a->high_water = a->used;
  return block + kHeader;
}

std::size_t BlockSize(void* p) {
  std::size_t size = 0;
  std::memcpy(&size, static_cast<std::uint8_t*>(p) - kHeader, sizeof(size));
  return size;
}

void ArenaFree(void* p) {
  SpngArena* a = t_arena;
  if (a == nullptr || p == nullptr) return;
  // Only the newest block can be given back (stack order); the rest goes at the rewind.
  const std::size_t offset = static_cast<std::size_t>(static_cast<std::uint8_t*>(p) - a->base) - kHeader;
  if (offset == a->last_block) a->used = offset;
}

void* ArenaRealloc(void* p, std::size_t size) {
  if (p == nullptr) return ArenaMalloc(size);
  SpngArena* a = t_arena;
  if (a == nullptr) return nullptr;
  const std::size_t old = BlockSize(p);
  const std::size_t offset = static_cast<std::size_t>(static_cast<std::uint8_t*>(p) - a->base) - kHeader;
  if (offset == a->last_block && offset + kHeader + RoundUp(size) <= a->capacity) {
    std::memcpy(static_cast<std::uint8_t*>(p) - kHeader, &size, sizeof(size));
    a->used = offset + kHeader + RoundUp(size);
    if (a->used > a->high_water) a->high_water = a->used;
    return p;
  }
  void* q = ArenaMalloc(size);
  if (q != nullptr) std::memcpy(q, p, old < size ? old : size);
  return q;
}

void* ArenaCalloc(std::size_t count, std::size_t size) {
  if (size != 0 && count > static_cast<std::size_t>(-1) / size) return nullptr;
  void* p = ArenaMalloc(count * size);
  if (p != nullptr) std::memset(p, 0, count * size);
  return p;
}

}  // namespace

void SpngArenaAllocator(spng_alloc* out) noexcept { *out = spng_alloc{&ArenaMalloc, &ArenaRealloc, &ArenaCalloc, &ArenaFree}; }

SpngArenaScope::SpngArenaScope(SpngArena* a) noexcept {
  a->used = 0;
  a->last_block = 0;
  a->exhausted = false;
  t_arena = a;
}

SpngArenaScope::~SpngArenaScope() { t_arena = nullptr; }

}  // namespace swba::drivers
