# hal: interfaces only. Includes nothing of ours but common.
swba_layer_root(hal SWBA_HAL_ROOT)
add_library(swba_hal INTERFACE)
target_include_directories(swba_hal INTERFACE ${SWBA_HAL_ROOT})
target_link_libraries(swba_hal INTERFACE swba_common)
