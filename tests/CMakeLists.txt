# Unit tests (Catch2 v2), one executable per module, discovered by ctest.
add_library(swba_catch_main OBJECT support/catch_main.cpp)
# Catch2's runner: -O3 would spend ~45 s per build tree on code that runs once per test.
target_compile_options(swba_catch_main PRIVATE -O1 -g0)
target_link_libraries(swba_catch_main PUBLIC Catch2::Catch2)

# How long the long tests run (tests/support/test_length.hpp): 0 host, 1 sanitizer build,
# 2 under the cross-compiling emulator (qemu). -DSWBA_TEST_BUILD=1 or 2 runs the short
# versions on the host.
if(DEFINED SWBA_TEST_BUILD)
elseif(CMAKE_CROSSCOMPILING)
  set(SWBA_TEST_BUILD 2)
elseif(SWBA_SANITIZE)
  set(SWBA_TEST_BUILD 1)
else()
  set(SWBA_TEST_BUILD 0)
endif()

set(SWBA_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real data for tests")

function(swba_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(${name} PRIVATE SWBA_SHARED_DATA_DIR="${SWBA_SHARED_DATA_DIR}"
                             SWBA_TEST_BUILD=${SWBA_TEST_BUILD})
  target_link_libraries(${name} PRIVATE swba_catch_main swba_alloc_guard swba_warnings ${T_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  catch_discover_tests(${name}
    TEST_PREFIX "${name}: "
    PROPERTIES SKIP_REGULAR_EXPRESSION "SWBA-SKIP" TIMEOUT 600)
endfunction()

# Each area keeps its test list in its own file, so work on one area never touches another's.
foreach(area foundation estimator frontend drivers report firmware timing tools fuzz)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake OPTIONAL)
endforeach()
