# The command line (host code: std::string allowed), apart from main() for the tests.
add_library(swba_replay_options STATIC replay_options.cpp)
target_include_directories(swba_replay_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swba_replay_options PUBLIC swba_drivers PRIVATE swba_warnings)
add_executable(swba_replay swba_replay.cpp)
target_link_libraries(swba_replay PRIVATE swba_replay_options swba_app swba_alloc_guard swba_warnings)

# --rosbag: ROS1 bags through Debian's librosbag-storage-dev (1.15) with the message type of
# libsensor-msgs-dev. Optional and host only: the board builds never need it, and the
# sanitizer and fuzz trees leave the third-party library out. Found by hand: Debian 12's
# rosbag_storage.pc requires a pluginlib.pc that its (ROS 2) pluginlib does not ship, and its
# CMake config pulls in ament_cmake's Python; the libraries it needs have working .pc files.
# Without it swba_replay --rosbag exits 2 saying what to install.
if(NOT CMAKE_CROSSCOMPILING AND NOT SWBA_SANITIZE AND NOT SWBA_FUZZ)
  find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h)
  find_library(ROSBAG_LIBRARY rosbag_storage)
  find_path(SENSOR_MSGS_INCLUDE_DIR sensor_msgs/Image.h)
  pkg_check_modules(ROSBAG_DEPS QUIET IMPORTED_TARGET roscpp_serialization rostime cpp_common console_bridge)
  # rosbag/bag.h includes pluginlib, whose ROS 2 headers sit one folder deeper each.
  set(_swba_rosbag_dirs ROSBAG_INCLUDE_DIR SENSOR_MSGS_INCLUDE_DIR)
  foreach(h pluginlib/class_loader.hpp class_loader/class_loader.hpp rcpputils/shared_library.hpp
            rcutils/shared_library.h ament_index_cpp/get_package_prefix.hpp)
    string(REGEX REPLACE "/.*" "" _dir "${h}")
    string(TOUPPER "SWBA_ROS_${_dir}_INCLUDE_DIR" _var)
    find_path(${_var} ${h} PATH_SUFFIXES ${_dir})
    list(APPEND _swba_rosbag_dirs ${_var})
  endforeach()
  set(_swba_rosbag_found ${ROSBAG_DEPS_FOUND})
  set(_swba_rosbag_includes "")
  foreach(v ${_swba_rosbag_dirs})
    if(NOT ${v})
      set(_swba_rosbag_found OFF)
    endif()
    list(APPEND _swba_rosbag_includes ${${v}})
  endforeach()
  if(_swba_rosbag_found AND ROSBAG_LIBRARY)
    add_library(swba_rosbag STATIC rosbag_spool.cpp)
    target_include_directories(swba_rosbag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_include_directories(swba_rosbag SYSTEM PUBLIC ${_swba_rosbag_includes})
    target_link_libraries(swba_rosbag PUBLIC swba_replay_options swba_drivers ${ROSBAG_LIBRARY} PkgConfig::ROSBAG_DEPS
      PRIVATE swba_warnings)
    target_compile_definitions(swba_replay PRIVATE SWBA_HAVE_ROSBAG=1)
    target_link_libraries(swba_replay PRIVATE swba_rosbag)
    message(STATUS "swba: swba_replay --rosbag enabled (${ROSBAG_LIBRARY})")
  else()
    message(STATUS "swba: swba_replay --rosbag skipped: librosbag-storage-dev or libsensor-msgs-dev not found "
                   "(tools/install_deps.sh host installs them)")
  endif()
else()
  message(STATUS "swba: swba_replay --rosbag skipped in this tree (cross, sanitizer or fuzz build)")
endif()
