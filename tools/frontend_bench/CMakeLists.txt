# swba_frontend_bench: per-stage front-end timing on the EuRoC pairs (make bench).
# PNG decoding through the test-side libspng reader, compiled in here.
if(SPNG_INCLUDE_DIR AND SPNG_LIBRARY)
  add_executable(swba_frontend_bench main.cpp remap_compare.cpp ${CMAKE_SOURCE_DIR}/tests/support/png_reader.cpp)
  target_include_directories(swba_frontend_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/support ${SPNG_INCLUDE_DIR})
  target_compile_definitions(swba_frontend_bench PRIVATE SWBA_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
  target_link_libraries(swba_frontend_bench PRIVATE swba_frontend swba_alloc_guard swba_warnings ${SPNG_LIBRARY})
else()
  message(STATUS "swba_frontend_bench: libspng not found, benchmark not built")
endif()
