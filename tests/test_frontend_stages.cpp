// Unit tests of each front-end stage on synthetic data with a known answer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "estimator/frontend/lk_tracker.hpp"
#include "estimator/frontend/ransac.hpp"
#include "estimator/frontend/rectifier.hpp"
#include "estimator/frontend/stereo_matcher.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {
// A 3x3 box blur applied twice: an ideal checkerboard has a plateau of equal corner
// scores; a camera's blur gives it one peak at the corner.
void Blur(std::vector<std::uint8_t>* img, int w, int h) {
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::uint8_t> o(*img);
    for (int y = 1; y < h - 1; ++y) {
      for (int x = 1; x < w - 1; ++x) {
        int s = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) s += (*img)[static_cast<std::size_t>((y + dy) * w + x + dx)];
        }
        o[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>((s + 4) / 9);
      }
    }
    *img = o;
  }
}

// Field-by-field bit equality (the struct has padding; NaN != NaN under ==).
bool SameObservations(const FrameObservations& a, const FrameObservations& b) {
  if (a.observations.size() != b.observations.size()) return false;
  for (std::size_t i = 0; i < a.observations.size(); ++i) {
    const StereoObservation& x = a.observations[i];
    const StereoObservation& y = b.observations[i];
    if (x.track_id != y.track_id || std::memcmp(&x.u_left, &y.u_left, sizeof(double)) != 0 ||
        std::memcmp(&x.v_left, &y.v_left, sizeof(double)) != 0 ||
        std::memcmp(&x.u_right, &y.u_right, sizeof(double)) != 0) {
      return false;
    }
  }
  return true;
}
}  // namespace

TEST_CASE("rectification puts corresponding points on one row with the right disparity") {
  const StereoCalibration calib = test::RawCalibration();
  StereoRectification rect;
  REQUIRE_OK(ComputeStereoRectification(calib, &rect));
  CHECK(rect.model.baseline == Approx(calib.Baseline()).epsilon(1e-12));
  CHECK((rect.R_rect_left * rect.R_rect_left.transpose() - Mat3::Identity()).norm() < 1e-12);
  const Mat3 R = calib.T_right_left.rotation().Matrix();
  const Vec3 t = calib.T_right_left.translation();
  int checked = 0;
  for (double x = -1.2; x <= 1.2; x += 0.3) {
    for (double y = -0.8; y <= 0.8; y += 0.4) {
      const Vec3 p_left(x, y, 3.0);
      Vec2 uv_l, uv_r;
      if (!calib.left.Project(p_left, &uv_l).ok() || !calib.right.Project(R * p_left + t, &uv_r).ok()) continue;
      if (!rect.model.InImage(uv_l.x(), uv_l.y(), 20) || !rect.model.InImage(uv_r.x(), uv_r.y(), 20)) continue;
      double ul, vl, ur, vr;
      REQUIRE_OK(RawToRectified(rect.model, rect.R_rect_left, calib.left, uv_l.x(), uv_l.y(), &ul, &vl));
      REQUIRE_OK(RawToRectified(rect.model, rect.R_rect_right, calib.right, uv_r.x(), uv_r.y(), &ur, &vr));
      CHECK(std::fabs(vl - vr) < 1e-6);
      // Rectified depth of the point: z of R_rect_left p.
      const double z = (rect.R_rect_left * p_left).z();
      CHECK(ul - ur == Approx(rect.model.fx * rect.model.baseline / z).margin(1e-6));
      // The remap direction: rectified pixel -> raw pixel is the inverse.
      double u_raw, v_raw;
      REQUIRE(RectifiedToRaw(rect.model, rect.R_rect_left, calib.left, ul, vl, &u_raw, &v_raw));
      CHECK(u_raw == Approx(uv_l.x()).margin(1e-6));
      CHECK(v_raw == Approx(uv_l.y()).margin(1e-6));
      ++checked;
    }
  }
  CHECK(checked > 20);
}

TEST_CASE("the fixed-point remap reproduces a known raw image at the mapped position") {
  const StereoCalibration calib = test::RawCalibration();
  StereoRectification rect;
  REQUIRE_OK(ComputeStereoRectification(calib, &rect));
  RemapTable table;
  REQUIRE_OK(table.Init(rect.model, rect.R_rect_left, calib.left));
  // A smooth raw image, f(x, y) = 40 + 0.2 x + 0.15 y: bilinear interpolation is exact.
  std::vector<std::uint8_t> raw(752 * 480), out(752 * 480);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 752; ++x) {
      raw[static_cast<std::size_t>(y * 752 + x)] = static_cast<std::uint8_t>(std::lround(40 + 0.2 * x + 0.15 * y));
    }
  }
  table.Apply(test::View(raw, 752, 480), MutableImageView{out.data(), 752, 480, 752});
  int valid = 0;
  for (int v = 10; v < 480; v += 37) {
    for (int u = 10; u < 752; u += 41) {
      const std::size_t i = static_cast<std::size_t>(v * 752 + u);
      if (!table.valid()[i]) continue;
      double xs, ys;
      REQUIRE(RectifiedToRaw(rect.model, rect.R_rect_left, calib.left, u, v, &xs, &ys));
      CHECK(std::fabs(out[i] - (40 + 0.2 * xs + 0.15 * ys)) <= 1.0);
      ++valid;
    }
  }
  CHECK(valid > 150);
  // The centre is always valid; a far corner of a barrel-distorted pair is not.
  CHECK(table.valid()[240 * 752 + 376] == 1);
}

TEST_CASE("Shi-Tomasi finds the inner corners of a checkerboard, FAST the corners of squares") {
  constexpr int kW = 240, kH = 160, kSq = 20;
  std::vector<std::uint8_t> board(kW * kH), squares(kW * kH, 40);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      board[static_cast<std::size_t>(y * kW + x)] = ((x / kSq + y / kSq) % 2) ? 220 : 30;
      // Isolated squares [10, 30) + 40 k: L-shaped corners at 10 / 29 (+40 k).
      const bool in = (x % 40) >= 10 && (x % 40) < 30 && (y % 40) >= 10 && (y % 40) < 30;
      if (in) squares[static_cast<std::size_t>(y * kW + x)] = 200;
    }
  }
  Blur(&board, kW, kH);
  const ImageView b = test::View(board, kW, kH), s = test::View(squares, kW, kH);
  // Every inner checkerboard corner (between pixels kSq k - 1 and kSq k) is a local maximum
  // of the Shi-Tomasi score within 1 px.
  int found = 0;
  for (int cy = kSq; cy < kH - kSq / 2; cy += kSq) {
    for (int cx = kSq; cx < kW - kSq / 2; cx += kSq) {
      float best = 0.0f;
      int bx = 0, by = 0;
      for (int y = cy - 4; y <= cy + 3; ++y) {
        for (int x = cx - 4; x <= cx + 3; ++x) {
          const float v = ShiTomasiScore(b, x, y);
          if (v > best) { best = v; bx = x; by = y; }
        }
      }
      CHECK(best > 1000.0f);
      CHECK(std::fabs(bx + 0.5 - cx) <= 1.0);
      CHECK(std::fabs(by + 0.5 - cy) <= 1.0);
      ++found;
    }
  }
  CHECK(found == 77);
  // Flat areas and straight edges are not corners.
  CHECK(ShiTomasiScore(b, 10, 10) == Approx(0.0f).margin(1e-3));
  CHECK(ShiTomasiScore(b, kSq, 10) < 1.0f);
  CHECK(FastScore(s, 10, 10, 20) > 0);       // top-left corner pixel of a square
  CHECK(FastScore(s, 29, 29, 20) > 0);       // bottom-right
  CHECK(FastScore(s, 20, 10, 20) == 0);      // middle of an edge
  CHECK(FastScore(s, 20, 20, 20) == 0);      // inside
  CHECK(FastScore(s, 5, 5, 20) == 0);        // background
}

TEST_CASE("the front-end detects corners on a checkerboard pair with sub-pixel accuracy") {
  constexpr int kW = 320, kH = 240, kSq = 24;
  std::vector<std::uint8_t> img(kW * kH);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) img[static_cast<std::size_t>(y * kW + x)] = ((x / kSq + y / kSq) % 2) ? 210 : 40;
  }
  Blur(&img, kW, kH);
  StereoFrontend fe;
  FrontendConfig cfg;
  cfg.detector = DetectorKind::kShiTomasi;
  cfg.grid_cell_px = kSq;
  REQUIRE_OK(fe.Init(test::RectifiedCalibration(kW, kH, 300.0, 0.1), cfg));
  FrameObservations obs;
  REQUIRE_OK(fe.ProcessFrame(test::View(img, kW, kH), test::View(img, kW, kH), 0, &obs));
  REQUIRE(obs.observations.size() > 40);
  for (const StereoObservation& o : obs.observations) {
    // Nearest grid corner at (k kSq - 0.5): pixel centres of the two sides average there.
    const double ex = o.u_left + 0.5 - kSq * std::round((o.u_left + 0.5) / kSq);
    const double ey = o.v_left + 0.5 - kSq * std::round((o.v_left + 0.5) / kSq);
    CHECK(std::fabs(ex) < 0.6);
    CHECK(std::fabs(ey) < 0.6);
  }
}

TEST_CASE("stereo matching recovers a known sub-pixel shift along the row") {
  constexpr int kW = 320, kH = 120;
  const test::BlobTexture tex(kW + 40, kH, 420, 7);
  const double kShift = 13.37;
  const auto left = tex.Render(kW, kH, 0.0, 0.0);
  const auto right = tex.Render(kW, kH, kShift, 0.0);  // right(x) = left(x + d): disparity d
  StereoParams p;
  std::vector<double> err;
  int rejected = 0;
  for (int y = 20; y < kH - 20; y += 10) {
    for (int x = 60; x < kW - 20; x += 13) {
      float d = 0.0f;
      const StereoOutcome o = MatchAlongRow(test::View(left, kW, kH), test::View(right, kW, kH), x, y, 0, 48, p, &d);
      if (o != StereoOutcome::kOk) { ++rejected; continue; }
      err.push_back(std::fabs(static_cast<double>(d) - kShift));
    }
  }
  REQUIRE(err.size() > 100);
  std::sort(err.begin(), err.end());
  const double median = err[err.size() / 2];
  INFO("matches " << err.size() << " rejected " << rejected << " median error " << median << " max " << err.back());
  CHECK(median < 0.15);
  CHECK(err[err.size() * 9 / 10] < 0.35);
  CHECK(err.back() < 1.0);
  // A left patch with no texture is refused, not matched.
  std::vector<std::uint8_t> flat(kW * kH, 100);
  float d = 0.0f;
  CHECK(MatchAlongRow(test::View(flat, kW, kH), test::View(right, kW, kH), 100, 60, 0, 48, p, &d) == StereoOutcome::kFlat);
  // A repetitive row is ambiguous.
  std::vector<std::uint8_t> stripes(kW * kH);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) stripes[static_cast<std::size_t>(y * kW + x)] = (x / 4) % 2 ? 200 : 50;
  }
  const StereoOutcome o = MatchAlongRow(test::View(stripes, kW, kH), test::View(stripes, kW, kH), 100, 60, 0, 48, p, &d);
  CHECK((o == StereoOutcome::kAmbiguous || o == StereoOutcome::kLeftRight));
}

TEST_CASE("pyramidal inverse-compositional LK recovers a known translation") {
  constexpr int kW = 320, kH = 240;
  const test::BlobTexture tex(kW + 60, kH + 60, 900, 11);
  const double kDx = 7.6, kDy = -4.3;  // content motion between the frames [px]
  const auto a = tex.Render(kW, kH, 0.0, 0.0);
  const auto b = tex.Render(kW, kH, -kDx, -kDy);
  ImagePyramid pa, pb;
  REQUIRE_OK(pa.Init(kW, kH, 3));
  REQUIRE_OK(pb.Init(kW, kH, 3));
  std::memcpy(pa.Level(0).data, a.data(), a.size());
  std::memcpy(pb.Level(0).data, b.data(), b.size());
  pa.Build();
  pb.Build();
  LkParams lk;
  std::vector<double> err;
  for (int y = 30; y < kH - 30; y += 20) {
    for (int x = 30; x < kW - 30; x += 20) {
      float u = 0.0f, v = 0.0f;
      if (TrackPoint(pa, pb, static_cast<float>(x), static_cast<float>(y), static_cast<float>(x), static_cast<float>(y), lk, &u, &v) != LkOutcome::kOk) continue;
      err.push_back(std::hypot(static_cast<double>(u) - x - kDx, static_cast<double>(v) - y - kDy));
    }
  }
  REQUIRE(err.size() > 100);
  std::sort(err.begin(), err.end());
  INFO("tracked " << err.size() << " median error " << err[err.size() / 2] << " max " << err.back());
  CHECK(err[err.size() / 2] < 0.05);
  CHECK(err[err.size() * 9 / 10] < 0.2);
}

TEST_CASE("RANSAC on 3D-3D stereo points rejects injected outliers") {
  const StereoPinhole cam = test::RectifiedCalibration(752, 480, 450.0, 0.11).Rectified();
  const Mat3 R = SO3::Exp(Vec3(0.02, -0.05, 0.01)).Matrix();
  const Vec3 t(0.05, -0.02, 0.1);
  // Ten data sets: the check must not depend on one lucky draw.
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    StaticVector<PointPair, kMaxFeatures> pairs;
    Vec3 dst[kMaxFeatures];
    std::vector<bool> is_outlier;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(-2.0, 2.0), uz(1.5, 6.0), noise(-0.25, 0.25),
        bad(20.0, 60.0);
    while (pairs.size() < 120) {
      const Vec3 p(ux(rng), 0.6 * ux(rng), uz(rng));
      Vec3 uvu;
      if (!cam.Project(R * p + t, &uvu).ok() || !cam.InImage(uvu.x(), uvu.y())) continue;
      const bool outlier = pairs.size() % 3 == 0;  // a third of the points
      uvu += Vec3(noise(rng), noise(rng), noise(rng));
      if (outlier) uvu += Vec3(bad(rng), -bad(rng), bad(rng) * 0.5);
      Vec3 q;
      if (!cam.Triangulate(uvu, &q).ok()) continue;
      dst[pairs.size()] = q;
      (void)pairs.push_back(PointPair{p, uvu});
      is_outlier.push_back(outlier);
    }
    bool inlier[kMaxFeatures];
    const RansacResult r = RansacRigid(cam, pairs, dst, 2.0, 1234u, inlier);
    INFO("seed " << seed);
    REQUIRE(r.ok);
    CHECK(r.iterations == kRansacIterations);
    int missed_outliers = 0, lost_inliers = 0;
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      missed_outliers += (inlier[i] && is_outlier[i]) ? 1 : 0;
      lost_inliers += (!inlier[i] && !is_outlier[i]) ? 1 : 0;
    }
    CHECK(missed_outliers == 0);
    CHECK(lost_inliers <= 4);
    CHECK((r.R - R).norm() < 0.01);
    CHECK((r.t - t).norm() < 0.02);
    // Same input, same answer.
    bool inlier2[kMaxFeatures];
    const RansacResult r2 = RansacRigid(cam, pairs, dst, 2.0, 1234u, inlier2);
    CHECK(r2.inliers == r.inliers);
    CHECK(std::memcmp(inlier, inlier2, pairs.size()) == 0);
  }
}

namespace {
// A synthetic pass-through pair: textured, the right image shifted by 8 px.
struct SyntheticPair {
  static constexpr int kW = 320, kH = 240;
  test::BlobTexture tex{kW + 80, kH + 40, 1000, 5};
  std::vector<std::uint8_t> left = tex.Render(kW, kH, 0.0, 0.0);
  std::vector<std::uint8_t> right = tex.Render(kW, kH, 8.0, 0.0);
  std::vector<std::uint8_t> left2 = tex.Render(kW, kH, 1.5, 0.5);
  std::vector<std::uint8_t> right2 = tex.Render(kW, kH, 9.5, 0.5);
  ImageView L() const { return test::View(left, kW, kH); }
  ImageView R() const { return test::View(right, kW, kH); }
  ImageView L2() const { return test::View(left2, kW, kH); }
  ImageView R2() const { return test::View(right2, kW, kH); }
};
}  // namespace

TEST_CASE("bad input gives a Status and counters, and the next good frame tracks again") {
  const SyntheticPair s;
  constexpr int kW = SyntheticPair::kW, kH = SyntheticPair::kH;
  StereoFrontend fe;
  FrameObservations obs;
  // Before Init.
  CHECK(fe.ProcessFrame(s.L(), s.R(), 0, &obs).code() == StatusCode::kFailedPrecondition);
  // NaN in the calibration.
  StereoCalibration nan_calib = test::RectifiedCalibration(kW, kH, 300.0, 0.1);
  nan_calib.left.fx = std::nan("");
  CHECK_FALSE(fe.Init(nan_calib).ok());
  StereoCalibration nan_raw = test::RawCalibration();
  nan_raw.right.k1 = std::nan("");
  CHECK_FALSE(fe.Init(nan_raw).ok());
  nan_raw = test::RawCalibration();
  nan_raw.T_right_left = SE3(SO3(), Vec3(std::nan(""), 0.0, 0.0));
  CHECK_FALSE(fe.Init(nan_raw).ok());

  REQUIRE_OK(fe.Init(test::RectifiedCalibration(kW, kH, 300.0, 0.1)));
  REQUIRE_OK(fe.ProcessFrame(s.L(), s.R(), 1, &obs));
  REQUIRE(obs.observations.size() > 30);
  const std::uint32_t first_id = obs.observations[0].track_id;

  // Uninformative images (black, saturated, uniform, mostly clipped) on either side: the
  // frame is skipped with kDataLoss, every track and the reference image are kept.
  const std::size_t first_count = obs.observations.size();
  std::vector<std::uint8_t> black(kW * kH, 0), white(kW * kH, 255), grey(kW * kH, 117);
  std::vector<std::uint8_t> clipped = s.left;  // over-exposed: 95% of the rows at 255
  std::fill(clipped.begin(), clipped.begin() + static_cast<std::ptrdiff_t>(kW * (kH * 95 / 100)), std::uint8_t{255});
  Status st = fe.ProcessFrame(test::View(black, kW, kH), s.R(), 2, &obs);
  CHECK(st.code() == StatusCode::kDataLoss);
  CHECK(obs.observations.empty());
  CHECK(obs.timestamp_ns == 2);
  CHECK(fe.ProcessFrame(test::View(white, kW, kH), test::View(white, kW, kH), 3, &obs).code() == StatusCode::kDataLoss);
  CHECK(fe.ProcessFrame(s.L(), test::View(grey, kW, kH), 4, &obs).code() == StatusCode::kDataLoss);
  CHECK(fe.ProcessFrame(test::View(clipped, kW, kH), s.R(), 4, &obs).code() == StatusCode::kDataLoss);
  CHECK(fe.health().totals.bad_contrast == 3);
  CHECK(fe.health().totals.clipped == 1);
  CHECK(fe.health().totals.uninformative == 4);
  CHECK(fe.health().totals.resets == 0);
  // The next good frame is tracked against the last good one: the same ids, moved.
  REQUIRE_OK(fe.ProcessFrame(s.L2(), s.R2(), 5, &obs));
  CHECK(fe.health().last.tracked > static_cast<int>(first_count) * 8 / 10);
  bool first_id_kept = false;
  for (const StereoObservation& o : obs.observations) first_id_kept |= o.track_id == first_id;
  CHECK(first_id_kept);
  // Thresholds: with the checks off (contrast 0, clipped fraction 1) the clipped image
  // passes; a negative or > 1 threshold is refused at Init.
  {
    StereoFrontend lax;
    FrontendConfig fc;
    fc.min_contrast = 0.0f;
    fc.max_clipped_fraction = 1.0f;
    REQUIRE_OK(lax.Init(test::RectifiedCalibration(kW, kH, 300.0, 0.1), fc));
    CHECK(lax.ProcessFrame(test::View(clipped, kW, kH), s.R(), 1, &obs).ok());
    fc.max_clipped_fraction = 1.5f;
    CHECK(lax.Init(test::RectifiedCalibration(kW, kH, 300.0, 0.1), fc).code() == StatusCode::kOutOfRange);
    fc.max_clipped_fraction = 0.9f;
    fc.min_contrast = -1.0f;
    CHECK(lax.Init(test::RectifiedCalibration(kW, kH, 300.0, 0.1), fc).code() == StatusCode::kOutOfRange);
  }
  // Wrong size, and a pair of different sizes.
  std::vector<std::uint8_t> small(100 * 80, 50);
  CHECK(fe.ProcessFrame(test::View(small, 100, 80), test::View(small, 100, 80), 5, &obs).code() == StatusCode::kInvalidArgument);
  CHECK(fe.ProcessFrame(s.L(), test::View(small, 100, 80), 6, &obs).code() == StatusCode::kInvalidArgument);
  CHECK(fe.ProcessFrame(ImageView{}, s.R(), 7, &obs).code() == StatusCode::kInvalidArgument);
  CHECK(fe.health().totals.bad_size == 3);
  CHECK(fe.health().totals.resets >= 3);

  // Recovery: a good frame re-detects from scratch (new ids), the next one tracks them.
  REQUIRE_OK(fe.ProcessFrame(s.L(), s.R(), 8, &obs));
  REQUIRE(obs.observations.size() > 30);
  CHECK(obs.observations[0].track_id > first_id);
  CHECK(fe.health().last.tracked == 0);
  const FrameObservations before = obs;
  REQUIRE_OK(fe.ProcessFrame(s.L2(), s.R2(), 9, &obs));
  CHECK(fe.health().last.tracked > static_cast<int>(before.observations.size()) * 8 / 10);
  int stereo = 0;
  for (const StereoObservation& o : obs.observations) {
    for (const StereoObservation& p : before.observations) {
      if (p.track_id != o.track_id) continue;
      CHECK(o.u_left - p.u_left == Approx(-1.5).margin(0.1));
      CHECK(o.v_left - p.v_left == Approx(-0.5).margin(0.1));
      if (o.stereo()) {
        CHECK(o.u_left - o.u_right == Approx(8.0).margin(0.25));
        ++stereo;
      }
    }
  }
  CHECK(stereo > 20);
}

TEST_CASE("the front-end is deterministic and allocation-free on synthetic frames") {
  const SyntheticPair s;
  FrameObservations a[4], b[4];
  for (FrameObservations* out : {a, b}) {
    StereoFrontend fe;
    REQUIRE_OK(fe.Init(test::RectifiedCalibration(SyntheticPair::kW, SyntheticPair::kH, 300.0, 0.1)));
    alloc_guard::NoAllocScope scope;
    for (int k = 0; k < 4; ++k) {
      const bool odd = k % 2 == 1;
      (void)fe.ProcessFrame(odd ? s.L2() : s.L(), odd ? s.R2() : s.R(), k, &out[k]);
    }
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  for (int k = 0; k < 4; ++k) {
    CHECK(a[k].observations.size() > 30);
    CHECK(SameObservations(a[k], b[k]));
  }
}

TEST_CASE("the front-end's memory is allocated at Init and bounded (the docs/frontend.md table)") {
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(test::RawCalibration()));
  const double n = 752.0 * 480.0;
  const double mb = static_cast<double>(fe.MemoryBytes()) / 1e6;
  std::printf("front-end memory, 752x480 raw pair: %.2f MB (pyramids %.2f, right image %.2f, "
              "remap tables %.2f, masks %.2f, object %.3f)\n",
              mb, 2.0 * 4.0 / 3.0 * n / 1e6, n / 1e6, 14.0 * n / 1e6, 2.0 * n / 1e6,
              static_cast<double>(sizeof(StereoFrontend)) / 1e6);
  CHECK(mb < 8.0);
  StereoFrontend kitti;
  REQUIRE_OK(kitti.Init(test::RectifiedCalibration(1226, 370, 707.0, 0.54)));
  std::printf("front-end memory, 1226x370 rectified pair: %.2f MB\n",
              static_cast<double>(kitti.MemoryBytes()) / 1e6);
  CHECK(kitti.MemoryBytes() < fe.MemoryBytes());
}

TEST_CASE("the image shift between two frames is found on a coarse level") {
  constexpr int kW = 320, kH = 240;
  const test::BlobTexture tex(kW + 120, kH + 80, 1300, 17);
  ImagePyramid pa, pb;
  REQUIRE_OK(pa.Init(kW, kH, 3));
  REQUIRE_OK(pb.Init(kW, kH, 3));
  const auto a = tex.Render(kW, kH, 40.0, 20.0);
  std::memcpy(pa.Level(0).data, a.data(), a.size());
  pa.Build();
  // Content moves by (du, dv): image b(x) = texture(x + 40 - du, y + 20 - dv) = a(x - d).
  const double moves[3][2] = {{-37.3, 11.6}, {22.0, -15.2}, {3.4, 0.0}};
  for (const auto& m : moves) {
    auto b = tex.Render(kW, kH, 40.0 - m[0], 20.0 - m[1]);
    for (auto& p : b) p = static_cast<std::uint8_t>(std::min(255, p + 12));  // exposure change
    std::memcpy(pb.Level(0).data, b.data(), b.size());
    pb.Build();
    float dx = 0.0f, dy = 0.0f;
    REQUIRE(EstimateGlobalShift(pa.Level(2).View(), pb.Level(2).View(), 13, 1, &dx, &dy));
    INFO("move " << m[0] << ", " << m[1] << " found " << 4.0f * dx << ", " << 4.0f * dy);
    CHECK(std::fabs(4.0 * static_cast<double>(dx) - m[0]) < 2.0);  // level 2: 4 px per pixel
    CHECK(std::fabs(4.0 * static_cast<double>(dy) - m[1]) < 2.0);
  }
  // Beyond the searched range, and a flat image: no shift.
  float dx = 0.0f, dy = 0.0f;
  const auto far = tex.Render(kW, kH, 40.0 + 70.0, 20.0);
  std::memcpy(pb.Level(0).data, far.data(), far.size());
  pb.Build();
  CHECK_FALSE(EstimateGlobalShift(pa.Level(2).View(), pb.Level(2).View(), 13, 1, &dx, &dy));
  std::memset(pb.Level(0).data, 90, static_cast<std::size_t>(kW * kH));
  pb.Build();
  CHECK_FALSE(EstimateGlobalShift(pa.Level(2).View(), pb.Level(2).View(), 13, 1, &dx, &dy));
}

namespace {
// A stereo sequence of a fronto-parallel texture: frame k shows the content moved by
// (-shift_u[k], -shift_v[k]) px, the right image 8 px of disparity further.
struct ShiftSequence {
  static constexpr int kW = 320, kH = 240;
  test::BlobTexture tex{kW + 120, kH + 60, 1300, 23};
  std::vector<std::vector<std::uint8_t>> left, right;
  void Add(double su, double sv) {
    left.push_back(tex.Render(kW, kH, 10.0 + su, 10.0 + sv));
    right.push_back(tex.Render(kW, kH, 18.0 + su, 10.0 + sv));
  }
  ImageView L(std::size_t k) const { return test::View(left[k], kW, kH); }
  ImageView R(std::size_t k) const { return test::View(right[k], kW, kH); }
};

// Runs the sequence; returns the fraction of the previous frame's tracks kept in the last.
double KeptInLastFrame(const ShiftSequence& s, const FrontendConfig& cfg, const std::vector<std::int64_t>& t_ns,
                       FrontendHealth* health) {
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(test::RectifiedCalibration(ShiftSequence::kW, ShiftSequence::kH, 300.0, 0.1), cfg));
  FrameObservations obs;
  std::size_t before = 0;
  for (std::size_t k = 0; k < s.left.size(); ++k) {
    before = obs.observations.size();
    REQUIRE_OK(fe.ProcessFrame(s.L(k), s.R(k), t_ns[k], &obs));
  }
  *health = fe.health();
  return static_cast<double>(fe.health().last.tracked) / static_cast<double>(before);
}
}  // namespace

TEST_CASE("GIVEN steady tracking WHEN the image jumps 30 px (a turn starts) THEN relocalisation, or else the shift rescue, keeps the tracks") {
  ShiftSequence s;
  for (double su : {0.0, 2.0, 4.0, 34.0}) s.Add(su, su > 10.0 ? 3.0 : 0.0);
  const std::vector<std::int64_t> t{0, 50000000, 100000000, 150000000};
  FrontendConfig cfg;
  cfg.pyramid_levels = cfg.lk.levels = 3;  // 320x240: the top level is 80x60
  FrontendHealth reloc, with, without;
  // Nothing comes through to measure the motion: relocalisation runs first and measures it.
  const double kept_reloc = KeptInLastFrame(s, cfg, t, &reloc);
  cfg.relocalisation = false;
  const double kept = KeptInLastFrame(s, cfg, t, &with);
  cfg.rescue_failed_fraction = 0.0f;
  const double kept_without = KeptInLastFrame(s, cfg, t, &without);
  INFO("kept " << kept_reloc << " with relocalisation (" << reloc.totals.relocalisation_recovered
               << " recovered), " << kept << " with the rescue alone (" << with.totals.rescue_recovered
               << " recovered), " << kept_without << " with neither");
  // 30 of 320 columns leave the view: at most ~90% can stay.
  CHECK(kept_reloc > 0.75);
  CHECK(reloc.totals.relocalisation_recovered > 40);
  CHECK(reloc.totals.rescue_runs == 0);
  CHECK(kept > 0.75);
  CHECK(kept_without < 0.3);
  CHECK(with.totals.rescue_runs == 1);
  CHECK(with.totals.rescue_no_shift == 0);
  CHECK(with.totals.rescue_recovered > 40);
  CHECK(without.totals.rescue_runs == 0);
  CHECK(without.totals.relocalisation_runs == 0);
}

TEST_CASE("GIVEN steady motion WHEN a frame is dropped (twice the interval) THEN the motion prior is scaled by the timestamps") {
  // Accelerate gently to 8 px per 50 ms (each step within the single-level LK's reach
  // from the previous motion), then one frame 100 ms later: 16 px.
  ShiftSequence s;
  const std::vector<double> shifts{0.0, 1.0, 3.0, 6.0, 10.0, 15.0, 21.0, 28.0, 36.0, 44.0, 60.0};
  for (double su : shifts) s.Add(su, 0.0);
  std::vector<std::int64_t> t;
  for (std::size_t k = 0; k + 1 < shifts.size(); ++k) t.push_back(50000000LL * static_cast<std::int64_t>(k));
  t.push_back(t.back() + 100000000LL);
  FrontendConfig cfg;
  cfg.pyramid_levels = cfg.lk.levels = 1;  // no pyramid: the prior alone must be right
  cfg.rescue_failed_fraction = 0.0f;
  FrontendHealth h, h_wrong;
  const double kept = KeptInLastFrame(s, cfg, t, &h);
  // The same images with a 50 ms stamp: the prior expects 8 px, the image moved 16 px.
  std::vector<std::int64_t> t_wrong = t;
  t_wrong.back() = t[t.size() - 2] + 50000000LL;
  const double kept_wrong = KeptInLastFrame(s, cfg, t_wrong, &h_wrong);
  INFO("kept " << kept << " with the true stamps, " << kept_wrong << " with a 50 ms stamp");
  CHECK(kept > 0.85);
  CHECK(kept_wrong < kept - 0.3);
}
