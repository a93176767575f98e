# Tests of common/, geometry, camera models and calibration, and the layer rules.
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
