# firmware_like: the application's config, and the loop against the simulated board.
if(TARGET swba_app)
  swba_add_test(test_config SOURCES test_config.cpp LIBS swba_app)
  # Kalibr pinhole-equi, EuRoC equidistant and OpenCV stereo files, written by the test,
  # rectified and checked on a synthetic checkerboard (< 0.1 px); their error paths.
  swba_add_test(test_calibration_import SOURCES test_calibration_import.cpp LIBS swba_app)
  target_compile_definitions(test_config PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # The config tree's include: key (files written by the test into the build tree).
  swba_add_test(test_config_include SOURCES test_config_include.cpp LIBS swba_app)
  # timing.target: the shipped target overlays pass their own check, a config over its
  # target's budget is refused naming the key.
  swba_add_test(test_config_timing SOURCES test_config_timing.cpp LIBS swba_app)
  target_compile_definitions(test_config_timing PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # The Linux board's keys, their way to the rig, and what its Init refuses (no devices).
  swba_add_test(test_linux_board SOURCES test_linux_board.cpp LIBS swba_app)
  swba_add_test(test_sd_notify SOURCES test_sd_notify.cpp LIBS swba_app)
  target_compile_definitions(test_linux_board PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  swba_add_test(test_app SOURCES test_app.cpp LIBS swba_app COST 40)
  # Under an emulator or a sanitizer the loop tests run shorter sequences
  # (tests/support/test_length.hpp): correctness there, the thousands of frames on the host.
  target_compile_definitions(test_app PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # Degenerate motion and scenes (standing still, pure rotation, a 180-degree spin, the view
  # leaving the scene, textureless, black/saturated frames, pool exhaustion), same loop.
  swba_add_test(test_degenerate SOURCES test_degenerate.cpp LIBS swba_app COST 30)
  # Recording on sim: round trip through the replay, no heap, SIGINT, a full disk.
  swba_add_test(test_record_app SOURCES test_record_app.cpp LIBS swba_app COST 20)
  # The global correction thread on synthetic keyframes, the App on the corridor past a lap
  # (host only: 640 frames at 10 Hz, twice).
  swba_add_test(test_correction SOURCES test_correction.cpp LIBS swba_app COST 60)
  # The queue and the mailbox between the loop and that thread, each from two threads
  # (header-only: the TSan tree builds it without compiling the estimator).
  swba_add_test(test_correction_queue SOURCES test_correction_queue.cpp LIBS swba_common Eigen3::Eigen)
  target_include_directories(test_correction_queue PRIVATE ${CMAKE_BINARY_DIR}/include_roots/estimator
                             ${CMAKE_BINARY_DIR}/include_roots/firmware_like)
  # The observation hook the soak injects NaN/inf through (docs/soak.md).
  swba_add_test(test_app_faults SOURCES test_app_faults.cpp LIBS swba_app)
  # swba_fw itself: a bad config exits 2 naming the key and range; a run exits 0; SIGINT exits 0.
  add_test(NAME swba_fw_cli
    COMMAND ${CMAKE_COMMAND} -DFW=$<TARGET_FILE:swba_fw> -DPROBE=$<TARGET_FILE:swba_probe> -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/fw_test
            "-DEMU=${CMAKE_CROSSCOMPILING_EMULATOR}" -P ${CMAKE_CURRENT_SOURCE_DIR}/check_fw_cli.cmake)
  set_tests_properties(swba_fw_cli PROPERTIES COST 60)
endif()
add_test(NAME config_keys_documented COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_config_keys.sh ${CMAKE_SOURCE_DIR})
if(TARGET swba_app)
  # Same input, same config -> byte-identical trajectory (sim with faults, EuRoC, KITTI replay).
  swba_add_test(test_determinism SOURCES test_determinism.cpp LIBS swba_app COST 40)
endif()
if(TARGET swba_app)
  # The flight-controller output: framing, CRC, frames, keys, the loop over UDP; the
  # trajectory file flushed at keyframes.
  swba_add_test(test_mavlink SOURCES test_mavlink.cpp LIBS swba_app COST 20)
endif()
if(TARGET swba_app AND NOT CMAKE_CROSSCOMPILING)
  # node-mavlink decodes the loop's ODOMETRY packets (host only: node runs on the host).
  add_executable(swba_mavlink_capture mavlink_capture.cpp)
  target_link_libraries(swba_mavlink_capture PRIVATE swba_app swba_alloc_guard swba_warnings)
  set_target_properties(swba_mavlink_capture PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME mavlink_node_decode
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_mavlink_node.sh $<TARGET_FILE:swba_mavlink_capture>
            ${CMAKE_BINARY_DIR}/node ${CMAKE_BINARY_DIR}/mavlink_node_test)
  set_tests_properties(mavlink_node_decode PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 COST 10)
endif()
