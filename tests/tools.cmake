# Host tools run as tests.
# The short soak (docs/soak.md): 2400 frames over 6 legs (3 scenarios x realistic/brutal),
# 12 App runs, about a minute of CPU. Host only: under an emulator a
# rendered frame takes about a second.
if(TARGET swba_soak AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME soak_short
    COMMAND ${CMAKE_COMMAND} -DSOAK=$<TARGET_FILE:swba_soak> -DFRAMES=2400
            -DSCENARIOS=corridor_loop,aggressive_rotation,textureless -DSEGMENT=200
            -DOUT=${CMAKE_BINARY_DIR}/soak_short -P ${CMAKE_CURRENT_SOURCE_DIR}/check_soak.cmake)
  set_tests_properties(soak_short PROPERTIES TIMEOUT 900)
endif()
