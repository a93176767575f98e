# Tests of hal/ and drivers/: pair sync, simulated rig, replay, V4L2/gpiod helpers, contract suite.
swba_add_test(test_sync SOURCES test_sync.cpp LIBS swba_drivers)
swba_add_test(test_sim SOURCES test_sim.cpp LIBS swba_drivers)
if(CMAKE_CROSSCOMPILING)
  # Under qemu-user the same tests run with smaller workloads (see kScale in the tests).
  target_compile_definitions(test_sim PRIVATE SWBA_TEST_EMULATED=1)
endif()
