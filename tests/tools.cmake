# Host tools run as tests.
# The short soak (docs/soak.md): 2400 frames over 6 legs (3 scenarios x realistic/brutal),
# 12 App runs, about a minute of CPU. Host only: under an emulator a
# rendered frame takes about a second.
if(TARGET swba_soak AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME soak_short
    COMMAND ${CMAKE_COMMAND} -DSOAK=$<TARGET_FILE:swba_soak> -DFRAMES=2400
            -DSCENARIOS=corridor_loop,aggressive_rotation,textureless -DSEGMENT=200
            -DOUT=${CMAKE_BINARY_DIR}/soak_short -P ${CMAKE_CURRENT_SOURCE_DIR}/check_soak.cmake)
  set_tests_properties(soak_short PROPERTIES TIMEOUT 900 COST 100)
endif()
# swba_replay's command line: parsing and ranges of the options (no data), then the program
# itself: bad values exit 2 with the option and range, a short palindrome run on KITTI
# reports closure and steps (skipped without ../shared/data).
if(TARGET swba_replay_options)
  swba_add_test(test_replay_options SOURCES test_replay_options.cpp LIBS swba_replay_options)
endif()
# swba_replay --rosbag's reader on bags the test writes with the same library, and real
# EuRoC frames through a bag against the folder (built where librosbag-storage-dev is).
if(TARGET swba_rosbag)
  swba_add_test(test_rosbag SOURCES test_rosbag.cpp LIBS swba_rosbag swba_app)
  target_compile_definitions(test_rosbag PRIVATE SWBA_REPLAY_EXE="$<TARGET_FILE:swba_replay>")
  add_dependencies(test_rosbag swba_replay)
endif()
if(TARGET swba_replay)
  add_test(NAME swba_replay_cli
    COMMAND ${CMAKE_COMMAND} -DREPLAY=$<TARGET_FILE:swba_replay> -DDATA=${SWBA_SHARED_DATA_DIR}
            -DOUT=${CMAKE_BINARY_DIR}/replay_cli_test "-DEMU=${CMAKE_CROSSCOMPILING_EMULATOR}"
            -DROSBAG=$<TARGET_EXISTS:swba_rosbag>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_replay_cli.cmake)
  set_tests_properties(swba_replay_cli PROPERTIES SKIP_REGULAR_EXPRESSION "SWBA-SKIP" TIMEOUT 300)
endif()
# swba_eval: the command line and its options (no data), then the program on
# ../shared/data/kitti_odom_eval and the EuRoC ground truth (skipped without the data).
if(TARGET swba_eval_options)
  swba_add_test(test_eval_options SOURCES test_eval_options.cpp LIBS swba_eval_options)
endif()
if(TARGET swba_eval)
  add_test(NAME swba_eval_cli
    COMMAND ${CMAKE_COMMAND} -DEVAL=$<TARGET_FILE:swba_eval> -DDATA=${SWBA_SHARED_DATA_DIR}
            -DOUT=${CMAKE_BINARY_DIR}/eval_cli_test "-DEMU=${CMAKE_CROSSCOMPILING_EMULATOR}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_eval_cli.cmake)
  set_tests_properties(swba_eval_cli PROPERTIES SKIP_REGULAR_EXPRESSION "SWBA-SKIP" TIMEOUT 300)
endif()
# swba_record and swba_fw --record on sim, read back by swba_replay --euroc; SIGINT (host only).
if(TARGET swba_record AND TARGET swba_replay AND TARGET swba_fw AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME swba_record_cli
    COMMAND ${CMAKE_COMMAND} -DRECORD=$<TARGET_FILE:swba_record> -DREPLAY=$<TARGET_FILE:swba_replay>
            -DFW=$<TARGET_FILE:swba_fw> -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/record_cli_test
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_record_cli.cmake)
  set_tests_properties(swba_record_cli PROPERTIES TIMEOUT 300 COST 20)
endif()
# The multigrid error-state bundle adjustment study (host only): interpolation Jacobians,
# the coarse summary, and the optimum against BaSolver's.
if(TARGET swba_mg)
  swba_add_test(test_multigrid SOURCES test_multigrid.cpp LIBS swba_mg)
endif()
