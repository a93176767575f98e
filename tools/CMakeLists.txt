# Host tools and benchmarks: one sub-folder per tool, each with its own CMakeLists.txt.
file(GLOB _swba_tool_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _swba_tool_dirs)
foreach(d ${_swba_tool_dirs})
  if(NOT d STREQUAL "synth" AND IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${d} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
