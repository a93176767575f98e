# Tests of the bundle adjustment, marginalization and the sliding window.
swba_add_test(test_solver SOURCES test_solver.cpp LIBS swba_estimator swba_synth)
swba_add_test(test_window SOURCES test_window.cpp LIBS swba_estimator swba_synth)
if(CMAKE_CROSSCOMPILING)
  target_compile_definitions(test_window PRIVATE SWBA_EMULATED_TESTS=1)
else()
  target_compile_definitions(test_window PRIVATE SWBA_EMULATED_TESTS=0)
endif()
swba_add_test(test_marginalization SOURCES test_marginalization.cpp LIBS swba_estimator)
