# Dependencies, found the way Debian 12's packages allow.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# libopencv-core-dev ships neither a CMake config nor a .pc file: find it by hand.
# cvconfig.h is multiarch (/usr/include/<triplet>/opencv4), the rest is in /usr/include/opencv4.
set(_swba_triplet "${CMAKE_LIBRARY_ARCHITECTURE}")
find_path(OPENCV_CORE_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_path(OPENCV_CVCONFIG_INCLUDE_DIR opencv2/cvconfig.h
  PATHS /usr/include/${_swba_triplet}/opencv4 PATH_SUFFIXES opencv4 NO_DEFAULT_PATH)
if(NOT OPENCV_CVCONFIG_INCLUDE_DIR)
  find_path(OPENCV_CVCONFIG_INCLUDE_DIR opencv2/cvconfig.h PATH_SUFFIXES ${_swba_triplet}/opencv4 opencv4 REQUIRED)
endif()
find_library(OPENCV_CORE_LIBRARY NAMES opencv_core
  HINTS /usr/lib/${_swba_triplet} REQUIRED)
add_library(swba_opencv_core INTERFACE)
target_include_directories(swba_opencv_core SYSTEM INTERFACE
  ${OPENCV_CORE_INCLUDE_DIR} ${OPENCV_CVCONFIG_INCLUDE_DIR})
target_link_libraries(swba_opencv_core INTERFACE ${OPENCV_CORE_LIBRARY})

find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)

find_path(SPNG_INCLUDE_DIR spng.h)
find_library(SPNG_LIBRARY NAMES spng HINTS /usr/lib/${_swba_triplet})

if(SWBA_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  include(Catch)
endif()

# Ceres: benchmarks only, host only, optional. Never linked by a product target.
if(SWBA_BUILD_TOOLS AND NOT CMAKE_CROSSCOMPILING)
  find_package(Ceres QUIET)
endif()
