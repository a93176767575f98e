# Tests of hal/ and drivers/: pair sync, simulated rig, replay, V4L2/gpiod helpers, contract suite.
swba_add_test(test_sync SOURCES test_sync.cpp LIBS swba_drivers)
swba_add_test(test_sim SOURCES test_sim.cpp LIBS swba_drivers)
if(CMAKE_CROSSCOMPILING)
  # Under qemu-user the same tests run with smaller workloads (see kScale in the tests).
  target_compile_definitions(test_sim PRIVATE SWBA_TEST_EMULATED=1)
endif()
# The hallway figure-eight: path, revisits, texture, front-end tracking (about 2 s).
swba_add_test(test_sim_hallway SOURCES test_sim_hallway.cpp LIBS swba_app COST 5)
swba_add_test(test_replay SOURCES test_replay.cpp test_replay_playback.cpp test_replay_spool.cpp LIBS swba_drivers Eigen3::Eigen)
if(CMAKE_CROSSCOMPILING)
  target_compile_definitions(test_replay PRIVATE SWBA_TEST_EMULATED=1)
endif()
swba_add_test(test_hal_contract SOURCES test_hal_contract.cpp test_hal_contract_rig.cpp LIBS swba_drivers)
swba_add_test(test_v4l2 SOURCES test_v4l2.cpp LIBS swba_drivers)
swba_add_test(test_gpio SOURCES test_gpio.cpp LIBS swba_drivers)
if(SWBA_SANITIZE)
  # UBSan's vptr check needs the typeinfo of the driver classes, which product code (built
  # with -fno-rtti) does not emit: the check cannot apply across that boundary.
  foreach(t test_sync test_sim test_sim_hallway test_replay test_hal_contract test_v4l2 test_gpio)
    target_compile_options(${t} PRIVATE -fno-sanitize=vptr)
  endforeach()
endif()
# The recorder's parts: PNG encoder, drop-oldest queue (two threads), EuRoC writer under faults.
swba_add_test(test_recorder SOURCES test_recorder.cpp LIBS swba_drivers)
if(SWBA_SANITIZE)
  target_compile_options(test_recorder PRIVATE -fno-sanitize=vptr)
endif()
