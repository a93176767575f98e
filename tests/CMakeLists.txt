# Unit tests (Catch2 v2), one executable per module, discovered by ctest.
add_library(swba_catch_main OBJECT support/catch_main.cpp)
# Catch2's runner, code that runs once per test: unoptimised and not instrumented. At -O3 it
# took 47 s per build tree; under ASan + UBSan at -O1 78 s; so 10 s.
target_compile_options(swba_catch_main PRIVATE -O0 -g0 -fno-sanitize=all)
target_link_libraries(swba_catch_main PUBLIC Catch2::Catch2)

# How long the long tests run (tests/support/test_length.hpp): 0 host, 1 sanitizer build,
# 2 under the cross-compiling emulator (qemu). -DSWBA_TEST_BUILD=1 or 2 runs the short
# versions on the host.
if(NOT DEFINED SWBA_TEST_BUILD)
  if(CMAKE_CROSSCOMPILING)
    set(SWBA_TEST_BUILD 2)
  elseif(SWBA_SANITIZE)
    set(SWBA_TEST_BUILD 1)
  else()
    set(SWBA_TEST_BUILD 0)
  endif()
endif()

set(SWBA_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real data for tests")

# COST: the test cases' relative run time; ctest -j starts the costly ones first, so a long
# test does not run alone at the end while the other core idles (a clean tree has no timings).
function(swba_add_test name)
  cmake_parse_arguments(T "" "COST" "SOURCES;LIBS" ${ARGN})
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(${name} PRIVATE SWBA_SHARED_DATA_DIR="${SWBA_SHARED_DATA_DIR}"
                             SWBA_TEST_BUILD=${SWBA_TEST_BUILD})
  target_link_libraries(${name} PRIVATE swba_catch_main swba_alloc_guard swba_warnings ${T_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # -w NoTests: a test whose name no longer matches (ctest splits discovered names at ';')
  # fails instead of passing with nothing run.
  catch_discover_tests(${name}
    TEST_PREFIX "${name}: "
    EXTRA_ARGS -w NoTests
    PROPERTIES SKIP_REGULAR_EXPRESSION "SWBA-SKIP" TIMEOUT 600 COST ${T_COST})
endfunction()

# Each area keeps its test list in its own file, so work on one area never touches another's.
foreach(area foundation estimator frontend loop drivers report firmware timing tools fuzz)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
