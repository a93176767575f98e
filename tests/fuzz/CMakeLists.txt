# libFuzzer executables (SWBA_FUZZ=ON, clang): build-fuzz/fuzz/fuzz_<target>. Run them with
# `make fuzz` / `make fuzz-smoke` (tools/run_fuzz.sh); docs/fuzzing.md explains each target.
include(${CMAKE_CURRENT_SOURCE_DIR}/targets.cmake)
foreach(t ${SWBA_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE ${SWBA_FUZZ_LIBS_${t}} swba_warnings)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
add_custom_target(fuzz_all DEPENDS)
foreach(t ${SWBA_FUZZ_TARGETS})
  add_dependencies(fuzz_all fuzz_${t})
endforeach()
