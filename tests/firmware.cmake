# firmware_like: the application's config, and the loop against the simulated board.
if(TARGET swba_app)
  swba_add_test(test_config SOURCES test_config.cpp LIBS swba_app)
  target_compile_definitions(test_config PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  swba_add_test(test_app SOURCES test_app.cpp LIBS swba_app)
  target_compile_definitions(test_app PRIVATE SWBA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # swba_fw itself: a bad config exits 2 naming the key and range; a run exits 0; SIGINT exits 0.
  add_test(NAME swba_fw_cli
    COMMAND ${CMAKE_COMMAND} -DFW=$<TARGET_FILE:swba_fw> -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/fw_test
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_fw_cli.cmake)
endif()
add_test(NAME config_keys_documented COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_config_keys.sh ${CMAKE_SOURCE_DIR})
