# The HAL contract suite (and the V4L2 device tests) as one binary for the kernel VM test (make test-kernel): the same
# tests/test_hal_contract.cpp, whose V4L2 and gpiod fixtures run when the VM's init exports
# the device paths. Off by default: only tests/kernel/run.sh turns it on.
option(SWBA_KERNEL_TEST "Build the contract-suite binary for the qemu kernel test" OFF)
if(SWBA_KERNEL_TEST AND SWBA_BUILD_TESTS)
  add_executable(swba_kernel_contract
    ${CMAKE_SOURCE_DIR}/tests/test_hal_contract.cpp
    ${CMAKE_SOURCE_DIR}/tests/test_v4l2.cpp
    ${CMAKE_SOURCE_DIR}/tests/support/catch_main.cpp)
  set_source_files_properties(${CMAKE_SOURCE_DIR}/tests/support/catch_main.cpp PROPERTIES COMPILE_OPTIONS "-O1;-g0")
  target_include_directories(swba_kernel_contract PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  target_compile_definitions(swba_kernel_contract PRIVATE SWBA_SHARED_DATA_DIR="/nonexistent")
  target_link_libraries(swba_kernel_contract PRIVATE swba_drivers Catch2::Catch2 swba_warnings)
  set_target_properties(swba_kernel_contract PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/kernel)
endif()
