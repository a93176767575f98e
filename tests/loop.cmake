# Tests of the loop detector (estimator/loop): the simulated corridor (drivers/sim renders
# the pairs), eviction, the allocation guard, bad input.
swba_add_test(test_loop SOURCES test_loop.cpp LIBS swba_loop swba_drivers COST 10)
