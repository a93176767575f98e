#include "png_reader.hpp"

#include <cstdio>
#include <fstream>
#include <map>
#include <spng.h>
#include <sstream>
#include <sys/stat.h>

namespace swba::test {

bool ReadPngGrey(const std::string& path, GreyImage* out, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = "cannot open " + path;
    return false;
  }
  spng_ctx* ctx = spng_ctx_new(0);
  bool ok = false;
  do {
    if (spng_set_png_file(ctx, f) != 0) { *error = "spng_set_png_file"; break; }
    spng_ihdr ihdr{};
    if (int r = spng_get_ihdr(ctx, &ihdr); r != 0) { *error = spng_strerror(r); break; }
    const bool grey8 = ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE && ihdr.bit_depth == 8;
    const int fmt = grey8 ? SPNG_FMT_G8 : SPNG_FMT_RGB8;
    std::size_t size = 0;
    if (int r = spng_decoded_image_size(ctx, fmt, &size); r != 0) { *error = spng_strerror(r); break; }
    std::vector<std::uint8_t> buf(size);
    if (int r = spng_decode_image(ctx, buf.data(), size, fmt, 0); r != 0) { *error = spng_strerror(r); break; }
    out->width = static_cast<int>(ihdr.width);
    out->height = static_cast<int>(ihdr.height);
    if (grey8) {
      out->pixels = std::move(buf);
    } else {
      out->pixels.resize(static_cast<std::size_t>(out->width) * static_cast<std::size_t>(out->height));
      for (std::size_t i = 0; i < out->pixels.size(); ++i) {
        const int r = buf[3 * i], g = buf[3 * i + 1], b = buf[3 * i + 2];
        out->pixels[i] = static_cast<std::uint8_t>((77 * r + 150 * g + 29 * b + 128) >> 8);
      }
    }
    ok = true;
  } while (false);
  spng_ctx_free(ctx);
  std::fclose(f);
  return ok;
}

namespace {
bool Exists(const std::string& p) {
  struct stat st{};
  return ::stat(p.c_str(), &st) == 0;
}
// Rows "timestamp,filename" of an ASL data.csv (comment lines start with '#').
bool ReadCsv(const std::string& path, std::vector<std::pair<std::int64_t, std::string>>* rows) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    rows->emplace_back(std::stoll(line.substr(0, comma)), name);
  }
  return true;
}
}  // namespace

bool LoadEurocPairs(const std::string& root, std::size_t max_pairs,
                    std::vector<StereoPairImages>* out, int* skipped, std::string* error) {
  std::vector<std::pair<std::int64_t, std::string>> c0, c1;
  if (!ReadCsv(root + "/mav0/cam0/data.csv", &c0) || !ReadCsv(root + "/mav0/cam1/data.csv", &c1)) {
    *error = "cannot read " + root + "/mav0/cam{0,1}/data.csv";
    return false;
  }
  std::map<std::int64_t, std::string> right;
  for (const auto& r : c1) right[r.first] = r.second;
  *skipped = 0;
  for (const auto& r : c0) {
    if (max_pairs != 0 && out->size() >= max_pairs) break;
    const auto it = right.find(r.first);
    const std::string lp = root + "/mav0/cam0/data/" + r.second;
    if (it == right.end() || !Exists(lp) || !Exists(root + "/mav0/cam1/data/" + it->second)) {
      ++*skipped;
      continue;
    }
    StereoPairImages p;
    p.timestamp_ns = r.first;
    if (!ReadPngGrey(lp, &p.left, error) ||
        !ReadPngGrey(root + "/mav0/cam1/data/" + it->second, &p.right, error)) {
      return false;
    }
    out->push_back(std::move(p));
  }
  // Rows of cam1 without a pair in cam0 count as skipped too.
  for (const auto& r : c1) {
    bool paired = false;
    for (const auto& q : *out) paired = paired || q.timestamp_ns == r.first;
    if (!paired && (max_pairs == 0 || out->size() < max_pairs)) ++*skipped;
  }
  return true;
}

bool LoadKittiPairs(const std::string& root, std::size_t max_pairs,
                    std::vector<StereoPairImages>* out, std::string* error) {
  for (int i = 0; max_pairs == 0 || out->size() < max_pairs; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    const std::string l = root + "/image_l/" + name, r = root + "/image_r/" + name;
    if (!Exists(l) || !Exists(r)) break;
    StereoPairImages p;
    p.timestamp_ns = static_cast<std::int64_t>(i) * 100000000;
    if (!ReadPngGrey(l, &p.left, error) || !ReadPngGrey(r, &p.right, error)) return false;
    out->push_back(std::move(p));
  }
  if (out->empty()) {
    *error = "no KITTI pairs under " + root;
    return false;
  }
  return true;
}

}  // namespace swba::test
