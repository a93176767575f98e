# Tests of the bundle adjustment, marginalization and the sliding window.
swba_add_test(test_solver SOURCES test_solver.cpp LIBS swba_estimator swba_synth)
