// The two channels between the real-time loop and the correction thread
// (firmware_like/app/correction_queue.hpp), each from two threads: the SPSC queue hands over
// every item in order and refuses the newest when full; the single-slot mailbox hands over
// every correction whole (never torn) and refuses a post into a full box. The TSan build
// runs this file: it needs no library of ours, so that tree stays small.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <thread>

#include "firmware_like/app/correction_queue.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

TEST_CASE("SpscSlots: first in, first out, full refuses the newest, two threads hand over every item in order") {
  SpscSlots<std::uint64_t> q;
  REQUIRE_OK(q.Init(4));
  for (std::uint64_t i = 0; i < 4; ++i) {
    std::uint64_t* s = q.Claim();
    REQUIRE(s != nullptr);
    *s = i;
    q.Commit();
  }
  CHECK(q.Claim() == nullptr);  // full: the producer's policy decides (the App drops and counts)
  CHECK(q.size() == 4);
  for (std::uint64_t i = 0; i < 4; ++i) {
    REQUIRE(q.Front() != nullptr);
    CHECK(*q.Front() == i);
    q.Pop();
  }
  CHECK(q.Front() == nullptr);

  // A producer and a consumer thread (the TSan build checks the hand-over).
  const std::uint64_t n = swba::test::Frames(200000, 20000, 2000);
  std::atomic<bool> in_order{true};
  std::thread consumer([&] {
    std::uint64_t next = 0;
    while (next < n) {
      const std::uint64_t* v = q.Front();
      if (v == nullptr) continue;
      if (*v != next) in_order = false;
      ++next;
      q.Pop();
    }
  });
  std::uint64_t refused = 0;
  for (std::uint64_t i = 0; i < n;) {
    std::uint64_t* s = q.Claim();
    if (s == nullptr) {
      ++refused;
      continue;
    }
    *s = i++;
    q.Commit();
  }
  consumer.join();
  CHECK(in_order);
  CHECK(q.size() == 0);
}

TEST_CASE("CorrectionMailbox: a full box refuses the post, two threads hand over every correction whole") {
  CorrectionMailbox box;
  Correction c;
  c.number = 1;
  CHECK(box.Peek() == nullptr);
  CHECK(box.Post(c));
  c.number = 2;
  CHECK_FALSE(box.Post(c));  // one correction in flight at a time
  REQUIRE(box.Peek() != nullptr);
  CHECK(box.Peek()->number == 1);
  box.Clear();
  CHECK(box.Peek() == nullptr);

  // The thread posts 1..n, each retried until the loop has taken the previous one; every
  // field is derived from the number, so a torn read shows as a mismatch.
  const std::uint64_t n = swba::test::Frames(20000, 5000, 1000);
  std::atomic<bool> whole{true};
  std::thread poster([&] {
    for (std::uint64_t k = 1; k <= n;) {
      Correction p;
      p.number = k;
      p.epoch = k - 1;
      p.due_frame = 3 * k;
      p.keyframe = static_cast<std::uint32_t>(k % 1000u);
      p.G_new_old = SE3(SO3(), Vec3(static_cast<double>(k), -static_cast<double>(k), 0.5));
      if (box.Post(p)) ++k;
    }
  });
  std::uint64_t expected = 1;
  while (expected <= n) {
    const Correction* got = box.Peek();
    if (got == nullptr) continue;
    const bool ok = got->number == expected && got->epoch == expected - 1 && got->due_frame == 3 * expected &&
                    got->keyframe == static_cast<std::uint32_t>(expected % 1000u) &&
                    got->G_new_old.translation().x() == static_cast<double>(expected) &&
                    got->G_new_old.translation().y() == -static_cast<double>(expected);
    if (!ok) whole = false;
    ++expected;
    box.Clear();
  }
  poster.join();
  CHECK(whole);
  CHECK(box.Peek() == nullptr);
}
