// How long the long-running tests run on this build. tests/CMakeLists.txt sets SWBA_TEST_BUILD:
//   0  the host's optimised build: the full sequences (thousands of frames, 30 seeds);
//   1  a sanitizer build (ASan + UBSan, TSan; 5-10x slower): the same scenarios, shortened;
//   2  under an emulator (make test-arm: qemu, ~100x slower on floating point): short, and the
//      scenarios that need a long stretch are skipped with a message.
// The accuracy bounds that need long runs are asserted on the host build; the slower builds
// run the same code paths to find memory, UB and ABI faults.
#pragma once

#include <cstdint>

#ifndef SWBA_TEST_BUILD
#error "SWBA_TEST_BUILD is set by tests/CMakeLists.txt"
#endif

namespace swba::test {

constexpr bool kSanitizedBuild = SWBA_TEST_BUILD == 1;
constexpr bool kEmulated = SWBA_TEST_BUILD == 2;
// Either slow build. A scenario whose event comes hundreds of frames in (a textureless
// stretch, the view leaving the scene, a jump on the road) runs on the host only; under the
// sanitizers the reinitialisation it leads to is exercised by the kidnapping test.
constexpr bool kSlowBuild = kEmulated || kSanitizedBuild;

// Frames (or seeds, iterations) for a long test on this build.
constexpr std::uint64_t Frames(std::uint64_t host, std::uint64_t sanitized, std::uint64_t emulated) {
  return kEmulated ? emulated : kSanitizedBuild ? sanitized : host;
}
// The same, for a test as long on the sanitizer builds as on the host.
constexpr std::uint64_t Frames(std::uint64_t host, std::uint64_t emulated) { return Frames(host, host, emulated); }

}  // namespace swba::test
