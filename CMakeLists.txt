# swba: embedded sliding-window stereo bundle adjustment.
# One library per layer; the link graph is the include rule (see cmake/swba_layers.cmake):
#   common      <- everyone (vocabulary: Status, fixed containers, assert)
#   estimator   -> common, Eigen, OpenCV core            (never hal, never drivers)
#   hal         -> common                                (interfaces only)
#   drivers     -> hal, common, libgpiod, V4L2 headers
#   firmware_like -> all of the above
cmake_minimum_required(VERSION 3.18)
project(swba VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Eigen's fixed-size kernels need -O3 to inline (measured: the BA solver is 1.6x slower at
# -O2). NDEBUG only silences Eigen's internal asserts; SWBA_ASSERT stays on in every build.
# Debug info: line tables (-g1) by default, enough for backtraces, sanitizer reports, perf and
# callgrind. Full -g (variables for gdb) nearly doubles the compile time of the Eigen-heavy
# files (sliding_window.cpp: 54 s against 30 s at -O3; 304 s against 152 s under ASan+UBSan),
# so it is asked for: -DSWBA_DEBUG_INFO=-g.
set(SWBA_DEBUG_INFO "-g1" CACHE STRING "Debug info flag of the RelWithDebInfo build (-g1 or -g)")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 ${SWBA_DEBUG_INFO} -DNDEBUG")
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O3 ${SWBA_DEBUG_INFO} -DNDEBUG")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SWBA_BUILD_TESTS "Build the Catch2 unit tests" ON)
option(SWBA_BUILD_TOOLS "Build host tools and benchmarks" ON)
set(SWBA_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined")
option(SWBA_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; see docs/fuzzing.md)" OFF)

include(cmake/swba_deps.cmake)
include(cmake/swba_flags.cmake)
include(cmake/swba_layers.cmake)

add_subdirectory(common)
add_subdirectory(estimator)
add_subdirectory(hal)
add_subdirectory(drivers)
add_subdirectory(firmware_like)
# Synthetic problems are shared by tests and benchmarks, so they build either way.
add_subdirectory(tools/synth)
if(SWBA_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(SWBA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SWBA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
