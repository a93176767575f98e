// BRIEF descriptors and their mutual-ratio matching (estimator/frontend/brief.hpp) against
// synthetic truth: a blob texture seen again after a known shift, descriptor sets with a
// known correspondence.
#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "estimator/frontend/brief.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

constexpr int kW = 320, kH = 240;

struct Level1 {
  ImagePyramid pyr;
  explicit Level1(const std::vector<std::uint8_t>& img) {
    REQUIRE_OK(pyr.Init(kW, kH, 2));
    std::memcpy(pyr.Level(0).data, img.data(), img.size());
    pyr.Build();
  }
  ImageView View() const { return pyr.Level(1).View(); }
};

Descriptor Random(std::mt19937_64* rng) {
  Descriptor d;
  for (std::uint64_t& w : d.bits) w = (*rng)();
  return d;
}

Descriptor FlipBits(Descriptor d, int n, std::mt19937_64* rng) {
  std::uniform_int_distribution<int> bit(0, kBriefBits - 1);
  for (int k = 0; k < n; ++k) {
    const int b = bit(*rng);
    d.bits[b >> 6] ^= std::uint64_t{1} << (b & 63);
  }
  return d;
}

}  // namespace

TEST_CASE("a BRIEF descriptor is the same after an even shift and close after an odd one") {
  const test::BlobTexture tex(kW + 64, kH + 64, 1400, 3);
  const Level1 a(tex.Render(kW, kH, 0.0, 0.0));
  // Content moves by (-6, -4) px: level 1 moves by exactly (-3, -2) px.
  const Level1 even(tex.Render(kW, kH, 6.0, 4.0));
  const Level1 odd(tex.Render(kW, kH, 5.0, 3.0));
  int n = 0, worst_even = 0, worst_odd = 0;
  double sum_odd = 0.0;
  for (int y = 48; y < kH - 48; y += 16) {
    for (int x = 48; x < kW - 48; x += 16) {
      Descriptor d0, d_even, d_odd;
      REQUIRE(ComputeBrief(a.View(), static_cast<float>(x), static_cast<float>(y), &d0));
      REQUIRE(ComputeBrief(even.View(), static_cast<float>(x - 6), static_cast<float>(y - 4),
                           &d_even));
      REQUIRE(ComputeBrief(odd.View(), static_cast<float>(x - 5), static_cast<float>(y - 3),
                           &d_odd));
      worst_even = std::max(worst_even, Hamming(d0, d_even));
      const int h = Hamming(d0, d_odd);
      worst_odd = std::max(worst_odd, h);
      sum_odd += h;
      ++n;
    }
  }
  INFO(n << " points: worst distance after an even shift " << worst_even << ", after an odd one "
         << worst_odd << " (mean " << sum_odd / n << ") of 256 bits");
  CHECK(worst_even == 0);
  CHECK(sum_odd / n < 40.0);
  CHECK(worst_odd < DescriptorMatchParams{}.max_distance + 16);
}

TEST_CASE("BRIEF descriptors of different places differ in about half their bits") {
  const test::BlobTexture tex(kW, kH, 1400, 5);
  const Level1 a(tex.Render(kW, kH, 0.0, 0.0));
  std::vector<Descriptor> d;
  for (int y = 40; y < kH - 40; y += 24) {
    for (int x = 40; x < kW - 40; x += 24) {
      Descriptor one;
      REQUIRE(ComputeBrief(a.View(), static_cast<float>(x), static_cast<float>(y), &one));
      d.push_back(one);
    }
  }
  // Patches 24 px apart overlap (the pattern spans 48 px): a few neighbours come close.
  double sum = 0.0;
  int pairs = 0, close = 0, closest = kBriefBits;
  for (std::size_t i = 0; i < d.size(); ++i) {
    for (std::size_t j = i + 1; j < d.size(); ++j) {
      const int h = Hamming(d[i], d[j]);
      sum += h;
      closest = std::min(closest, h);
      close += h <= DescriptorMatchParams{}.max_distance ? 1 : 0;
      ++pairs;
    }
  }
  INFO(pairs << " pairs: mean distance " << sum / pairs << ", closest " << closest << ", "
             << close << " within the match distance");
  CHECK(sum / pairs > 110.0);
  CHECK(sum / pairs < 145.0);
  CHECK(close * 200 < pairs);  // under 0.5 %
}

TEST_CASE("BRIEF refuses a point whose pattern leaves the image") {
  const test::BlobTexture tex(kW, kH, 600, 7);
  const Level1 a(tex.Render(kW, kH, 0.0, 0.0));
  Descriptor d;
  d.bits[0] = 42;
  CHECK_FALSE(ComputeBrief(a.View(), 10.0f, 120.0f, &d));
  CHECK_FALSE(ComputeBrief(a.View(), 160.0f, static_cast<float>(kH - 12), &d));
  CHECK_FALSE(ComputeBrief(a.View(), std::numeric_limits<float>::quiet_NaN(), 120.0f, &d));
  CHECK(d.bits[0] == 42u);  // untouched
  CHECK(ComputeBrief(a.View(), 160.0f, 120.0f, &d));
}

TEST_CASE("Hamming distance counts differing bits") {
  Descriptor a, b;
  CHECK(Hamming(a, b) == 0);
  b.bits[0] = 0xffu;
  b.bits[3] = std::uint64_t{1} << 63;
  CHECK(Hamming(a, b) == 9);
  for (std::uint64_t& w : b.bits) w = ~std::uint64_t{0};
  CHECK(Hamming(a, b) == 256);
}

TEST_CASE("the matcher finds a known correspondence and refuses ambiguous and far queries") {
  std::mt19937_64 rng(11);
  // 200 train descriptors; the queries are 150 of them (permuted, 20 bits flipped) and 100
  // unrelated ones.
  std::vector<Descriptor> train(200), query;
  for (Descriptor& d : train) d = Random(&rng);
  std::vector<int> truth;
  std::vector<int> order(train.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  for (int k = 0; k < 150; ++k) {
    query.push_back(FlipBits(train[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])], 20, &rng));
    truth.push_back(order[static_cast<std::size_t>(k)]);
  }
  for (int k = 0; k < 100; ++k) {
    query.push_back(Random(&rng));
    truth.push_back(-1);
  }
  std::vector<int> match(query.size(), -7);
  const int n = MatchDescriptors(query.data(), static_cast<int>(query.size()), train.data(),
                                 static_cast<int>(train.size()), DescriptorMatchParams{},
                                 match.data());
  int right = 0, wrong = 0;
  for (std::size_t i = 0; i < query.size(); ++i) {
    if (match[i] < 0) continue;
    (match[i] == truth[i] ? right : wrong) += 1;
  }
  INFO(n << " matches: " << right << " right, " << wrong << " wrong");
  CHECK(n == right + wrong);
  CHECK(right == 150);
  CHECK(wrong == 0);

  // Two train descriptors equally near one query: no match (the ratio test).
  const Descriptor base = Random(&rng);
  const Descriptor twins[2] = {FlipBits(base, 3, &rng), FlipBits(base, 3, &rng)};
  Descriptor twin_query = base;
  int m = 5;
  const Descriptor same[2] = {base, base};
  CHECK(MatchDescriptors(&twin_query, 1, same, 2, DescriptorMatchParams{}, &m) == 0);
  CHECK(m == -1);
  // Two queries wanting the same train descriptor: only the nearer keeps it (mutual).
  const Descriptor one_train = base;
  const Descriptor queries[2] = {twins[0], FlipBits(base, 12, &rng)};
  int mm[2] = {5, 5};
  CHECK(MatchDescriptors(queries, 2, &one_train, 1, DescriptorMatchParams{}, mm) == 1);
  CHECK(mm[0] == 0);
  CHECK(mm[1] == -1);
  // Beyond max_distance: no match.
  const Descriptor far = FlipBits(base, 100, &rng);
  CHECK(MatchDescriptors(&far, 1, &one_train, 1, DescriptorMatchParams{}, &m) == 0);
  // Nothing to match against.
  CHECK(MatchDescriptors(&far, 1, &one_train, 0, DescriptorMatchParams{}, &m) == 0);
  CHECK(m == -1);
}
