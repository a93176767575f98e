#include "firmware_like/app/config_tree.hpp"

#include <cstdio>
#include <cstring>

namespace swba::app {

ConfigEntry* ConfigTree::Add(const char* key) noexcept {
  if (count_ >= kMaxEntries) return nullptr;
  ConfigEntry* e = &entries_[count_++];
  *e = ConfigEntry{};
  std::snprintf(e->key, sizeof(e->key), "%s", key);
  return e;
}

const ConfigEntry* ConfigTree::Find(const char* key) const noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    if (std::strcmp(entries_[i].key, key) == 0) {
      entries_[i].used = true;
      return &entries_[i];
    }
  }
  return nullptr;
}

bool ConfigTree::HasSection(const char* prefix) const noexcept {
  const std::size_t n = std::strlen(prefix);
  for (std::size_t i = 0; i < count_; ++i) {
    if (std::strncmp(entries_[i].key, prefix, n) == 0 && entries_[i].key[n] == '.') return true;
  }
  return false;
}

const ConfigEntry* ConfigTree::FirstUnused() const noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    if (!entries_[i].used) return &entries_[i];
  }
  return nullptr;
}

}  // namespace swba::app
