# Unit tests (Catch2 v2), one executable per module, discovered by ctest.
add_library(swba_catch_main OBJECT support/catch_main.cpp)
target_link_libraries(swba_catch_main PUBLIC Catch2::Catch2)

set(SWBA_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real data for tests")

function(swba_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(${name} PRIVATE SWBA_SHARED_DATA_DIR="${SWBA_SHARED_DATA_DIR}")
  target_link_libraries(${name} PRIVATE swba_catch_main swba_alloc_guard swba_warnings ${T_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  catch_discover_tests(${name}
    TEST_PREFIX "${name}: "
    PROPERTIES SKIP_REGULAR_EXPRESSION "SWBA-SKIP" TIMEOUT 600)
endfunction()

swba_add_test(test_common SOURCES test_status.cpp test_containers.cpp LIBS swba_common)
swba_add_test(test_alloc_guard SOURCES test_alloc_guard.cpp LIBS swba_common Eigen3::Eigen)
swba_add_test(test_geometry SOURCES test_geometry.cpp LIBS swba_estimator)
swba_add_test(test_camera SOURCES test_camera.cpp LIBS swba_estimator)
swba_add_test(test_calibration SOURCES test_calibration.cpp LIBS swba_estimator)

# The layer rule, checked on the sources (the link graph enforces the rest).
add_test(NAME layer_rules COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.sh ${CMAKE_SOURCE_DIR})
add_test(NAME product_flags COMMAND ${CMAKE_COMMAND}
  -DCOMPILE_COMMANDS=${CMAKE_BINARY_DIR}/compile_commands.json -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/check_product_flags.cmake)
