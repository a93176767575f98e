#include <cstring>

#include "common/status.hpp"
#include "test_support.hpp"

using swba::Result;
using swba::Status;
using swba::StatusCode;

TEST_CASE("Status carries code, key, index and line, and formats them") {
  const Status ok = Status::Ok();
  CHECK(ok.ok());
  const Status st = Status(StatusCode::kInvalidArgument, "must be finite", "intrinsics", 2).WithLine(7);
  CHECK_FALSE(st.ok());
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(std::strcmp(st.key(), "intrinsics") == 0);
  CHECK(st.index() == 2);
  CHECK(st.line() == 7);
  CHECK(std::string(st.ToText().c_str) == "invalid argument: intrinsics[2]: must be finite (line 7)");
  char tiny[8];
  const int n = st.Format(tiny, sizeof(tiny));
  CHECK(n == 7);
  CHECK(std::strlen(tiny) == 7);
}

namespace {
Status Inner(bool fail) {
  return fail ? Status(StatusCode::kTimeout, "nothing arrived") : Status::Ok();
}
Status Outer(bool fail, int* reached) {
  SWBA_RETURN_IF_ERROR(Inner(fail));
  *reached = 1;
  return Status::Ok();
}
int g_asserts = 0;
void CountingHandler(const char*, const char*, int, const char*) { ++g_asserts; }
}  // namespace

TEST_CASE("SWBA_RETURN_IF_ERROR propagates the first failure") {
  int reached = 0;
  CHECK(Outer(true, &reached).code() == StatusCode::kTimeout);
  CHECK(reached == 0);
  CHECK(Outer(false, &reached).ok());
  CHECK(reached == 1);
}

TEST_CASE("Result holds a value or an error") {
  Result<int> good(42);
  REQUIRE(good.ok());
  CHECK(*good == 42);
  Result<int> bad(Status(StatusCode::kNotFound, "no such landmark"));
  CHECK_FALSE(bad.ok());
  CHECK(bad.status().code() == StatusCode::kNotFound);
}

TEST_CASE("The assert handler is replaceable and restorable") {
  g_asserts = 0;
  auto previous = swba::SetAssertHandler(&CountingHandler);
  SWBA_ASSERT(1 + 1 == 3);
  SWBA_ASSERT_MSG(false, "with a message");
  SWBA_ASSERT(true);
  swba::SetAssertHandler(previous);
  CHECK(g_asserts == 2);
  // An ok Status cannot build a Result: that is a programmer error.
  g_asserts = 0;
  previous = swba::SetAssertHandler(&CountingHandler);
  { Result<int> r{Status::Ok()}; (void)r; }
  swba::SetAssertHandler(previous);
  CHECK(g_asserts == 1);
}
