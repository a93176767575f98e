# Tests of the bundle adjustment, marginalization and the sliding window.
swba_add_test(test_solver SOURCES test_solver.cpp LIBS swba_estimator swba_synth)
swba_add_test(test_window SOURCES test_window.cpp LIBS swba_estimator swba_synth COST 50)
swba_add_test(test_marginalization SOURCES test_marginalization.cpp LIBS swba_estimator)
# The newest pose's marginal covariance against the inverse of the dense Hessian.
swba_add_test(test_pose_covariance SOURCES test_pose_covariance.cpp LIBS swba_estimator swba_synth)
# The keyframe pose graph (estimator/global): Jacobians, convergence, the loop correction.
swba_add_test(test_pose_graph SOURCES test_pose_graph.cpp LIBS swba_estimator swba_synth)
