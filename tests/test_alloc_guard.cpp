// Self-test of the allocation guard: it must see every way code reaches the heap,
// otherwise "zero allocations" elsewhere would prove nothing.
#include <Eigen/Core>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "common/alloc_guard.hpp"
#include "test_support.hpp"

namespace ag = swba::alloc_guard;

namespace {
// Keep the optimiser from eliding allocations whose results are unused.
template <typename T>
void Escape(T* p) {
  asm volatile("" : : "g"(p) : "memory");
}
}  // namespace

TEST_CASE("alloc guard: installed and counting") {
  REQUIRE(ag::Installed());
  const auto before = ag::AllocationCount();
  int* p = new int(3);
  Escape(p);
  delete p;
  CHECK(ag::AllocationCount() == before + 1);
}

TEST_CASE("alloc guard: catches operator new in all its forms") {
  ag::NoAllocScope scope;
  int* a = new int(1);
  Escape(a);
  int* b = new int[8];
  Escape(b);
  int* c = new (std::nothrow) int(2);
  Escape(c);
  struct alignas(64) Wide { double x[8]; };
  Wide* w = new Wide;
  Escape(w);
  Wide* wa = new Wide[2];
  Escape(wa);
  const auto violations = scope.Violations();
  scope.Close();
  delete a;
  delete[] b;
  delete c;
  delete w;
  delete[] wa;
  ag::ResetViolations();
  CHECK(violations == 5);
}

TEST_CASE("alloc guard: catches std::vector growth and make_unique") {
  std::vector<int> v;
  v.reserve(1);
  v.push_back(1);
  ag::NoAllocScope scope;
  for (int i = 0; i < 10; ++i) v.push_back(i);  // grows past its reservation
  auto u = std::make_unique<double>(1.0);
  Escape(u.get());
  const auto violations = scope.Violations();
  scope.Close();
  ag::ResetViolations();
  CHECK(violations >= 2);
}

TEST_CASE("alloc guard: catches the malloc family, including malloc inside the C library") {
  ag::NoAllocScope scope;
  void* m = std::malloc(16);
  Escape(m);
  void* c = std::calloc(4, 4);
  Escape(c);
  void* r = std::realloc(m, 64);
  Escape(r);
  void* al = nullptr;
  REQUIRE(posix_memalign(&al, 64, 128) == 0);
  Escape(al);
  const auto direct = scope.Violations();
  char* dup = strdup("allocated by libc, not by us");  // libc calls malloc internally
  Escape(dup);
  const auto total = scope.Violations();
  scope.Close();
  std::free(r);
  std::free(c);
  std::free(al);
  std::free(dup);
  ag::ResetViolations();
  CHECK(direct == 4);
  CHECK(total == 5);
}

TEST_CASE("alloc guard: catches Eigen dynamic matrices, fixed-size ones are free") {
  ag::NoAllocScope scope;
  Eigen::Matrix<double, 6, 6> fixed = Eigen::Matrix<double, 6, 6>::Identity();
  Escape(&fixed);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 32, 1> bounded(12);  // inline storage
  bounded.setOnes();
  Escape(&bounded);
  const auto after_fixed = scope.Violations();
  Eigen::MatrixXd dyn(20, 20);
  dyn.setZero();
  Escape(&dyn);
  const auto after_dynamic = scope.Violations();
  scope.Close();
  ag::ResetViolations();
  CHECK(after_fixed == 0);
  CHECK(after_dynamic == 1);
}

TEST_CASE("alloc guard: REQUIRE_NO_ALLOCATIONS passes on allocation-free code") {
  ag::NoAllocScope scope;
  double acc = 0.0;
  for (int i = 0; i < 1000; ++i) acc += i;
  Escape(&acc);
  REQUIRE_NO_ALLOCATIONS(scope);
}
