# Fuzz regression replay (tests/fuzz/, docs/fuzzing.md): each fuzz target's
# LLVMFuzzerTestOneInput, built with the normal compiler into an ordinary executable that
# runs it over every committed corpus input and every crash input of regressions/<target>/.
# So `make test` (and `make test-arm`) replay each crash ever found. A sanitizer tree does not
# build them: `make fuzz-smoke` starts each target, built with clang's ASan + UBSan, from the
# same corpus and regressions folders, so there they would only repeat its first seconds.
if(SWBA_SANITIZE)
  return()
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/targets.cmake)
foreach(t ${SWBA_FUZZ_TARGETS})
  add_executable(fuzz_replay_${t} fuzz/fuzz_${t}.cpp fuzz/replay_main.cpp)
  target_link_libraries(fuzz_replay_${t} PRIVATE ${SWBA_FUZZ_LIBS_${t}} swba_warnings)
  set_target_properties(fuzz_replay_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME fuzz_replay_${t}
           COMMAND fuzz_replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${t}
                   ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${t})
  set_tests_properties(fuzz_replay_${t} PROPERTIES TIMEOUT 300 ENVIRONMENT SWBA_FUZZ_VERBOSE=1)
endforeach()
