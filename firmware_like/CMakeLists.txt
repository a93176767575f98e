# firmware_like: the on-board application wires every layer together (issue 6 brings
# the real-time loop; until then this target only fixes the link graph).
add_library(swba_firmware INTERFACE)
target_link_libraries(swba_firmware INTERFACE swba_estimator swba_drivers swba_hal swba_common)
