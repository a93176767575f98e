#include <thread>

#include "common/pool.hpp"
#include "common/ring_buffer.hpp"
#include "common/static_vector.hpp"
#include "test_support.hpp"

using swba::Pool;
using swba::RingBuffer;
using swba::SpscRing;
using swba::StaticVector;
using swba::VectorRef;

namespace {
// A capacity-erased signature: fills whatever StaticVector it is handed.
std::size_t FillSquares(VectorRef<int>& out, int n) {
  std::size_t dropped = 0;
  for (int i = 0; i < n; ++i) {
    if (!out.push_back(i * i)) ++dropped;
  }
  return dropped;
}
struct Tracked {
  static int live;
  int v;
  explicit Tracked(int x = 0) : v(x) { ++live; }
  Tracked(const Tracked& o) : v(o.v) { ++live; }
  Tracked& operator=(const Tracked& o) = default;
  ~Tracked() { --live; }
};
int Tracked::live = 0;
}  // namespace

TEST_CASE("StaticVector: push past capacity fails and changes nothing") {
  StaticVector<int, 4> v;
  CHECK(FillSquares(v, 6) == 2);
  REQUIRE(v.size() == 4);
  CHECK(v.full());
  CHECK(v[3] == 9);
  CHECK_FALSE(v.push_back(100));
  CHECK(v.emplace_back(5) == nullptr);
  CHECK(v.size() == 4);
  CHECK_FALSE(v.resize(5));
  CHECK(v.resize(2));
  CHECK(v.size() == 2);
  v.erase_unordered(0);
  CHECK(v.size() == 1);
  CHECK(v[0] == 1);
}

TEST_CASE("StaticVector: ordered erase, erase_if_not, copies and destructors") {
  StaticVector<int, 8> v;
  for (int i = 0; i < 6; ++i) REQUIRE(v.push_back(i));
  v.erase(1);
  CHECK(v[1] == 2);
  CHECK(v.erase_if_not([](int x) { return x % 2 == 0; }) == 2);
  REQUIRE(v.size() == 3);
  CHECK((v[0] == 0 && v[1] == 2 && v[2] == 4));
  StaticVector<int, 8> w = v;
  w[0] = 99;
  CHECK(v[0] == 0);
  {
    StaticVector<Tracked, 3> t;
    REQUIRE(t.emplace_back(1) != nullptr);
    REQUIRE(t.emplace_back(2) != nullptr);
    CHECK(Tracked::live == 2);
    StaticVector<Tracked, 3> u = t;
    CHECK(Tracked::live == 4);
    t.pop_back();
    CHECK(Tracked::live == 3);
  }
  CHECK(Tracked::live == 0);
}

TEST_CASE("RingBuffer: refuse-newest and drop-oldest policies") {
  RingBuffer<int, 3> r;
  CHECK(r.TryPush(1));
  CHECK(r.TryPush(2));
  CHECK(r.TryPush(3));
  CHECK_FALSE(r.TryPush(4));
  CHECK(r.size() == 3);
  int dropped = 0;
  CHECK(r.PushOverwrite(4, &dropped));
  CHECK(dropped == 1);
  CHECK(r.front() == 2);
  CHECK(r.back() == 4);
  r.Erase(1);
  CHECK((r.size() == 2 && r[0] == 2 && r[1] == 4));
  int out = 0;
  CHECK(r.TryPop(&out));
  CHECK(out == 2);
  CHECK(r.TryPop(&out));
  CHECK_FALSE(r.TryPop(&out));
  // Wrap-around many times keeps FIFO order.
  for (int i = 0; i < 100; ++i) {
    (void)r.PushOverwrite(i);
    if (i % 2 == 0) REQUIRE(r.TryPop(&out));
  }
  CHECK(r.size() == 3);
  CHECK(r[0] + 2 == r[2]);
}

TEST_CASE("SpscRing: a producer thread and a consumer see every item in order or a refusal") {
  static SpscRing<std::uint64_t, 64> ring;
  constexpr std::uint64_t kItems = 20000;
  std::uint64_t refused = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems;) {
      if (ring.TryPush(i)) {
        ++i;
      } else {
        ++refused;
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0;
  bool in_order = true;
  while (expected < kItems) {
    std::uint64_t v;
    if (ring.TryPop(&v)) {
      in_order = in_order && v == expected;
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  CHECK(in_order);
  CHECK(expected == kItems);
  std::uint64_t v;
  CHECK_FALSE(ring.TryPop(&v));
  SpscRing<int, 4> small;
  for (int i = 0; i < 4; ++i) REQUIRE(small.TryPush(i));
  CHECK_FALSE(small.TryPush(4));
  CHECK(small.SizeApprox() == 4);
}

TEST_CASE("Pool: full pool refuses, stale handles are rejected, slots are reused") {
  Pool<Tracked, 3> pool;
  auto a = pool.Allocate(1);
  auto b = pool.Allocate(2);
  auto c = pool.Allocate(3);
  REQUIRE((a.valid() && b.valid() && c.valid()));
  CHECK(pool.full());
  CHECK_FALSE(pool.Allocate(4).valid());
  CHECK(pool.Get(b)->v == 2);
  REQUIRE(pool.Release(b));
  CHECK(pool.Get(b) == nullptr);        // stale
  CHECK_FALSE(pool.Release(b));         // double release refused
  auto d = pool.Allocate(5);            // reuses b's slot with a new generation
  REQUIRE(d.valid());
  CHECK(d.index == b.index);
  CHECK(d.generation != b.generation);
  CHECK(pool.Get(b) == nullptr);
  CHECK(pool.Get(d)->v == 5);
  CHECK(pool.Get(swba::PoolHandle<Tracked>{}) == nullptr);
  CHECK(pool.Get(swba::PoolHandle<Tracked>{99, 1}) == nullptr);
  int sum = 0;
  pool.ForEach([&](auto, Tracked& t) { sum += t.v; });
  CHECK(sum == 1 + 5 + 3);
  CHECK(Tracked::live == 3);
  pool.Clear();
  CHECK(Tracked::live == 0);
  CHECK(pool.Get(a) == nullptr);
}
