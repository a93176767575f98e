#include "estimator/frontend/rectifier.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>

namespace swba::frontend {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Status ComputeStereoRectification(const StereoCalibration& calib,
                                  StereoRectification* out) noexcept {
  SWBA_RETURN_IF_ERROR(calib.Validate());
  const Mat4 T = calib.T_right_left.Matrix();
  if (!T.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "must be finite", "T_right_left");
  }
  StereoRectification r;
  if (calib.rectified) {
    r.model = calib.Rectified();
    r.pass_through = true;
    SWBA_RETURN_IF_ERROR(r.model.Validate());
    *out = r;
    return Status::Ok();
  }
  // Right camera centre in left coordinates: p_right = R p_left + t  =>  c = -R^T t.
  const Mat3 R = T.block<3, 3>(0, 0);
  const Vec3 t = T.block<3, 1>(0, 3);
  const Vec3 c_right = -R.transpose() * t;
  const double b = c_right.norm();
  // Fusiello's construction: x along the baseline (the right camera sits at +b on x),
  // z the mean optical axis made orthogonal to x, y = z cross x.
  const Vec3 e_x = c_right / b;
  const Vec3 z_mean = (Vec3(0.0, 0.0, 1.0) + R.transpose() * Vec3(0.0, 0.0, 1.0)).normalized();
  Vec3 e_y = z_mean.cross(e_x);
  if (!(e_y.norm() > 1e-6)) {
    return Status(StatusCode::kInvalidArgument, "baseline parallel to the optical axis",
                  "T_right_left");
  }
  e_y.normalize();
  const Vec3 e_z = e_x.cross(e_y);
  r.R_rect_left.row(0) = e_x.transpose();
  r.R_rect_left.row(1) = e_y.transpose();
  r.R_rect_left.row(2) = e_z.transpose();
  // p_rect = R_rect_left p_left = R_rect_left R^T (p_right - t).
  r.R_rect_right = r.R_rect_left * R.transpose();

  // Common pinhole: the mean focal length keeps the resolution of the raw images at the
  // centre; the principal point puts the mean of the two raw image centres (seen through
  // the rectifying rotations) at the rectified image centre, so the field is cropped
  // symmetrically (Bouguet's alpha = 0 idea without the search). A wide lens (a fisheye's
  // f is pixels per radian) would give a pinhole field near 180 degrees whose border is
  // stretched by 1 / cos^2 of the angle: the focal length grows instead until the wider
  // image side spans kMaxRectifiedFovDeg (docs/frontend.md, "Camera models").
  const double f_mean = 0.25 * (calib.left.fx + calib.left.fy + calib.right.fx + calib.right.fy);
  const double half_side = 0.5 * std::max(calib.left.width, calib.left.height);
  const double f_min = half_side / std::tan(0.5 * kMaxRectifiedFovDeg * (kPi / 180.0));
  const double f = std::max(f_mean, f_min);
  const PinholeCamera* raw[2] = {&calib.left, &calib.right};
  const Mat3* rot[2] = {&r.R_rect_left, &r.R_rect_right};
  Vec2 mean_centre = Vec2::Zero();
  for (int i = 0; i < 2; ++i) {
    Vec2 m;
    SWBA_RETURN_IF_ERROR(raw[i]->Unproject(
        Vec2(0.5 * (raw[i]->width - 1), 0.5 * (raw[i]->height - 1)), &m));
    const Vec3 ray = *rot[i] * Vec3(m.x(), m.y(), 1.0);
    mean_centre += 0.5 * Vec2(ray.x() / ray.z(), ray.y() / ray.z());
  }
  r.model.fx = f;
  r.model.fy = f;
  r.model.width = calib.left.width;
  r.model.height = calib.left.height;
  r.model.cx = 0.5 * (r.model.width - 1) - f * mean_centre.x();
  r.model.cy = 0.5 * (r.model.height - 1) - f * mean_centre.y();
  r.model.baseline = b;
  SWBA_RETURN_IF_ERROR(r.model.Validate());
  *out = r;
  return Status::Ok();
}

bool RectifiedToRaw(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                    double u, double v, double* u_raw, double* v_raw) noexcept {
  const Vec3 ray_rect((u - rect.cx) / rect.fx, (v - rect.cy) / rect.fy, 1.0);
  const Vec3 ray_raw = R_rect_raw.transpose() * ray_rect;
  Vec2 uv;
  if (!raw.Project(ray_raw, &uv).ok()) return false;
  *u_raw = uv.x();
  *v_raw = uv.y();
  return std::isfinite(uv.x()) && std::isfinite(uv.y());
}

Status RawToRectified(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                      double u_raw, double v_raw, double* u, double* v) noexcept {
  Vec2 m;
  SWBA_RETURN_IF_ERROR(raw.Unproject(Vec2(u_raw, v_raw), &m));
  const Vec3 p = R_rect_raw * Vec3(m.x(), m.y(), 1.0);
  if (!(p.z() > 1e-9)) return Status(StatusCode::kOutOfRange, "ray behind the rectified camera");
  *u = rect.fx * p.x() / p.z() + rect.cx;
  *v = rect.fy * p.y() / p.z() + rect.cy;
  return Status::Ok();
}

namespace {

constexpr int kG = RemapTable::kGridStep;
constexpr int kS = RemapTable::kGridShift;
// A pixel's coordinate in a cell is c = xa G + (xb - xa) k + kRound [2^-(kNodeBits + kS) px],
// rounded to 1/256 px by >> kDown.
constexpr int kDown = RemapTable::kNodeBits + kS - RemapTable::kFractionBits;
constexpr std::int32_t kRound = std::int32_t{1} << (kDown - 1);
// A cell without a source: a node value (|.| <= 2^24 as any) whose pixels all lie below 0.
constexpr std::int32_t kNoSource = -(std::int32_t{1} << 24);

// The row's point between node rows j (weight G - fy) and j + 1 (fy) [1/1024 px]. |a|, |b|
// <= 2^24 (kMaxNodePx 2^14 px): the sum stays below 2^29.
inline std::int32_t RowLerp(std::int32_t a, std::int32_t b, std::int32_t fy) noexcept {
  return (a * (kG - fy) + b * fy + kG / 2) >> kS;
}

}  // namespace

Status RemapTable::Init(const StereoPinhole& rect, const Mat3& R_rect_raw,
                        const PinholeCamera& raw) noexcept {
  if (rect.width <= 1 || rect.height <= 1 || raw.width <= 1 || raw.height <= 1 ||
      rect.width > kMaxSide || rect.height > kMaxSide || raw.width > kMaxSide || raw.height > kMaxSide) {
    return Status(StatusCode::kInvalidArgument, "image size out of range", "resolution");
  }
  width_ = rect.width;
  height_ = rect.height;
  src_width_ = raw.width;
  src_height_ = raw.height;
  // Nodes at u = i G for i in [0, grid_w_): the last one at or beyond the last column, so
  // every pixel has the two node columns of its cell (the same for rows).
  grid_w_ = ((width_ - 1) >> kS) + 2;
  grid_h_ = ((height_ - 1) >> kS) + 2;
  const std::size_t nodes = static_cast<std::size_t>(grid_w_) * static_cast<std::size_t>(grid_h_);
  node_x_.assign(nodes, 0);
  node_y_.assign(nodes, 0);
  std::vector<std::uint8_t> usable(nodes, 0);  // Init-time only
  constexpr double kNodeScale = 1 << kNodeBits;
  for (int j = 0; j < grid_h_; ++j) {
    for (int i = 0; i < grid_w_; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_w_) +
                            static_cast<std::size_t>(i);
      double xs = 0.0, ys = 0.0;
      if (!RectifiedToRaw(rect, R_rect_raw, raw, i * kG, j * kG, &xs, &ys)) continue;
      if (!(std::fabs(xs) <= kMaxNodePx && std::fabs(ys) <= kMaxNodePx)) continue;
      node_x_[k] = static_cast<std::int32_t>(std::lround(xs * kNodeScale));
      node_y_[k] = static_cast<std::int32_t>(std::lround(ys * kNodeScale));
      usable[k] = 1;
    }
  }
  const int cw = grid_w_ - 1, ch = grid_h_ - 1;
  cell_ok_.assign(static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), 0);
  for (int j = 0; j < ch; ++j) {
    for (int i = 0; i < cw; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_w_) +
                            static_cast<std::size_t>(i);
      const std::size_t below = k + static_cast<std::size_t>(grid_w_);
      cell_ok_[static_cast<std::size_t>(j * cw + i)] =
          static_cast<std::uint8_t>(usable[k] & usable[k + 1] & usable[below] & usable[below + 1]);
    }
  }
  valid_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0);
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      int x = 0, y = 0;
      valid_[static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(u)] =
          SourcePoint(u, v, &x, &y) ? 1 : 0;
    }
  }
  return Status::Ok();
}

bool RemapTable::SourcePoint(int u, int v, int* x256, int* y256) const noexcept {
  *x256 = 0;
  *y256 = 0;
  if (u < 0 || v < 0 || u >= width_ || v >= height_) return false;
  const int j = v >> kS, c = u >> kS;
  const std::int32_t fy = v & (kG - 1), k = u & (kG - 1);
  if (!cell_ok_[static_cast<std::size_t>(j * (grid_w_ - 1) + c)]) return false;
  const std::size_t n = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_w_) +
                        static_cast<std::size_t>(c);
  const std::size_t nb = n + static_cast<std::size_t>(grid_w_);
  const std::int32_t xa = RowLerp(node_x_[n], node_x_[nb], fy);
  const std::int32_t xb = RowLerp(node_x_[n + 1], node_x_[nb + 1], fy);
  const std::int32_t ya = RowLerp(node_y_[n], node_y_[nb], fy);
  const std::int32_t yb = RowLerp(node_y_[n + 1], node_y_[nb + 1], fy);
  const std::int32_t x = (xa * kG + kRound + (xb - xa) * k) >> kDown;
  const std::int32_t y = (ya * kG + kRound + (yb - ya) * k) >> kDown;
  *x256 = x;
  *y256 = y;
  return x >= 0 && y >= 0 && x < (src_width_ - 1) * 256 && y < (src_height_ - 1) * 256;
}

namespace {

// Load16's word holds the left tap in its low byte only in little-endian memory order.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "RemapTable reads taps little-endian");
static_assert(RemapTable::kChunk % RemapTable::kGridStep == 0, "chunks start on a cell");

inline std::uint16_t Load16(const std::uint8_t* p) noexcept {
  std::uint16_t v;
  std::memcpy(&v, p, sizeof(v));  // one unaligned 16-bit load
  return v;
}

// Pass 1a, one cell of kG pixels: the cell's line from its row's points a (left node
// column) and b (right), SourcePoint's integers before the rounding shift [2^-(kNodeBits +
// kS) px]; a fixed trip count, one vector multiply-add per quantity (GCC: SLP).
inline void CellLine(std::int32_t a, std::int32_t b, std::int32_t* __restrict out) noexcept {
  const std::int32_t base = a * kG + kRound, d = b - a;
  for (std::int32_t k = 0; k < kG; ++k) out[k] = base + d * k;
}

// Pass 1b, vectorised in 32-bit lanes over the chunk: the points in 1/256 px, the tap
// address, the fractions and the validity byte; a pixel without a source gets tap 0 and
// fractions 0. The right shift of a negative coordinate is arithmetic (GCC); such a pixel
// is outside and masked.
inline void Taps(const std::int32_t* __restrict xs, const std::int32_t* __restrict ys, int n, std::int32_t xlim,
                 std::int32_t ylim, std::int32_t stride, std::int32_t* __restrict tap,
                 std::uint16_t* __restrict frac, std::uint8_t* __restrict valid) noexcept {
  for (int i = 0; i < n; ++i) {
    const std::int32_t x = xs[i] >> kDown;
    const std::int32_t y = ys[i] >> kDown;
    const std::int32_t in = static_cast<std::int32_t>(x >= 0) & static_cast<std::int32_t>(y >= 0) &
                            static_cast<std::int32_t>(x < xlim) & static_cast<std::int32_t>(y < ylim);
    const std::int32_t mask = -in;
    tap[i] = ((y >> 8) * stride + (x >> 8)) & mask;
    frac[i] = static_cast<std::uint16_t>((((x & 0xff) << 8) | (y & 0xff)) & mask);
    valid[i] = static_cast<std::uint8_t>(in);
  }
}

// Pass 2, scalar (NEON has no gather; AVX2's cannot load bytes): the two taps of the top
// row as one 16-bit word (p00 in the low byte on a little-endian target), and those of the
// bottom row.
inline void Gather(const std::uint8_t* __restrict src, int stride, const std::int32_t* __restrict tap, int n,
                   std::uint16_t* __restrict top, std::uint16_t* __restrict bottom) noexcept {
  const std::uint8_t* below = src + stride;
  for (int i = 0; i < n; ++i) {
    top[i] = Load16(src + tap[i]);
    bottom[i] = Load16(below + tap[i]);
  }
}

// Pass 3, vectorised in 16-bit lanes (GCC: 16 pixels per AVX2 op, 8 per NEON op), the
// integers of the header's formula exactly:
//   top = 256 p00 + ax (p01 - p00)   in [0, 65280]: computed modulo 2^16, exact
//   with top = 256 th + tl, bottom = 256 bh + bl (high and low bytes):
//   top (256 - ay) + bottom ay = 256 A + B,  A = th (256 - ay) + bh ay,
//                                            B = tl (256 - ay) + bl ay,  both <= 65280
//   (256 A + B + 2^15) >> 16 = (A + (B >> 8) + 128) >> 8   (A integer: the floors nest)
// and the last sum stays below 2^16 because the result is at most 255. Pixels without a
// source are multiplied by their validity byte 0.
inline void Blend(const std::uint16_t* __restrict top_pair, const std::uint16_t* __restrict bottom_pair,
                  const std::uint16_t* __restrict frac, const std::uint8_t* __restrict valid, int n,
                  std::uint8_t* __restrict out) noexcept {
  for (int i = 0; i < n; ++i) {
    const auto ax = static_cast<std::uint16_t>(frac[i] >> 8);
    const auto ay = static_cast<std::uint16_t>(frac[i] & 0xff);
    const auto ry = static_cast<std::uint16_t>(256 - ay);
    const auto p00 = static_cast<std::uint16_t>(top_pair[i] & 0xff);
    const auto p01 = static_cast<std::uint16_t>(top_pair[i] >> 8);
    const auto p10 = static_cast<std::uint16_t>(bottom_pair[i] & 0xff);
    const auto p11 = static_cast<std::uint16_t>(bottom_pair[i] >> 8);
    const auto top = static_cast<std::uint16_t>(p00 * 256 + ax * (p01 - p00));
    const auto bottom = static_cast<std::uint16_t>(p10 * 256 + ax * (p11 - p10));
    const auto a = static_cast<std::uint16_t>((top >> 8) * ry + (bottom >> 8) * ay);
    const auto b = static_cast<std::uint16_t>((top & 0xff) * ry + (bottom & 0xff) * ay);
    const auto value = static_cast<std::uint16_t>((a + (b >> 8) + 128) >> 8);
    out[i] = static_cast<std::uint8_t>(value * valid[i]);
  }
}

}  // namespace

void RemapTable::Apply(const ImageView& src, const MutableImageView& dst) const noexcept {
  assert(src.stride >= src_width_ && src.stride <= kMaxStride);
  // kG more than a chunk: the last cell of a partial chunk is written whole.
  std::int32_t xs[kChunk + kG], ys[kChunk + kG], tap[kChunk];
  std::uint16_t frac[kChunk], top[kChunk], bottom[kChunk];
  std::uint8_t valid[kChunk];
  const std::int32_t xlim = (src_width_ - 1) * 256, ylim = (src_height_ - 1) * 256;
  const int cells_per_row = grid_w_ - 1;
  for (int v = 0; v < height_; ++v) {
    std::uint8_t* out = dst.Row(v);
    const int j = v >> kS;
    const std::int32_t fy = v & (kG - 1);
    const std::int32_t* xt = node_x_.data() + static_cast<std::ptrdiff_t>(j) * grid_w_;
    const std::int32_t* yt = node_y_.data() + static_cast<std::ptrdiff_t>(j) * grid_w_;
    const std::uint8_t* ok = cell_ok_.data() + static_cast<std::ptrdiff_t>(j) * cells_per_row;
    for (int u0 = 0; u0 < width_; u0 += kChunk) {
      const int n = width_ - u0 < kChunk ? width_ - u0 : kChunk;
      const int c0 = u0 >> kS, c1 = (u0 + n + kG - 1) >> kS;
      // The row's points at the chunk's node columns, shared by neighbouring cells.
      std::int32_t xa = RowLerp(xt[c0], xt[c0 + grid_w_], fy);
      std::int32_t ya = RowLerp(yt[c0], yt[c0 + grid_w_], fy);
      for (int c = c0; c < c1; ++c) {
        const std::int32_t xb = RowLerp(xt[c + 1], xt[c + 1 + grid_w_], fy);
        const std::int32_t yb = RowLerp(yt[c + 1], yt[c + 1 + grid_w_], fy);
        const int o = (c - c0) * kG;
        if (ok[c]) {
          CellLine(xa, xb, xs + o);
          CellLine(ya, yb, ys + o);
        } else {
          CellLine(kNoSource, kNoSource, xs + o);
          CellLine(kNoSource, kNoSource, ys + o);
        }
        xa = xb;
        ya = yb;
      }
      Taps(xs, ys, n, xlim, ylim, src.stride, tap, frac, valid);
      Gather(src.data, src.stride, tap, n, top, bottom);
      Blend(top, bottom, frac, valid, n, out + u0);
    }
  }
}

}  // namespace swba::frontend
