# Tests of hal/ and drivers/: pair sync, simulated rig, replay, V4L2/gpiod helpers, contract suite.
swba_add_test(test_sync SOURCES test_sync.cpp LIBS swba_drivers)
