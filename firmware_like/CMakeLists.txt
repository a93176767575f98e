# firmware_like: the on-board application. It wires every layer together:
#   report/  trajectory evaluation, run report (JSON) and SVG plots (library swba_report)
#   app/     config, boards and the real-time loop (library swba_app)
#   main.cpp swba_fw
foreach(sub report app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
add_library(swba_firmware INTERFACE)
target_link_libraries(swba_firmware INTERFACE swba_estimator swba_drivers swba_hal swba_common)
