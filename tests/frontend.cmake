# Tests of the visual front-end (estimator/frontend). PNG decoding is test-side (libspng).
if(SPNG_INCLUDE_DIR AND SPNG_LIBRARY)
  add_library(swba_png_reader STATIC support/png_reader.cpp)
  target_include_directories(swba_png_reader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support ${SPNG_INCLUDE_DIR})
  target_link_libraries(swba_png_reader PUBLIC swba_common ${SPNG_LIBRARY} PRIVATE swba_warnings)
endif()
swba_add_test(test_frontend_stages SOURCES test_frontend_stages.cpp LIBS swba_frontend COST 20)
# The remap: the two-pass fixed-point path against the formula, a float reference, borders.
swba_add_test(test_remap SOURCES test_remap.cpp LIBS swba_frontend)
# Large motion on a synthetic wall: predicted scale and disparity, re-prediction, mono depth.
swba_add_test(test_brief SOURCES test_brief.cpp LIBS swba_frontend)
swba_add_test(test_frontend_motion SOURCES test_frontend_motion.cpp LIBS swba_frontend COST 10)
if(TARGET swba_png_reader)
  swba_add_test(test_frontend_real SOURCES test_frontend_real.cpp LIBS swba_frontend swba_png_reader)
endif()
# The loop on KITTI seq 1 at speed (stride 2 and 3, the palindrome), both window modes: the
# short form of the targets make stress measures (skipped without ../shared/data).
if(TARGET swba_app)
  swba_add_test(test_kitti_speed SOURCES test_kitti_speed.cpp LIBS swba_app COST 30)
endif()
# The per-frame work caps: each one reached, its degradation and counters.
swba_add_test(test_frontend_caps SOURCES test_frontend_caps.cpp LIBS swba_frontend COST 5)
# The vectorised kernels (FAST pre-test, ZNCC window runs, LK lane sums) against
# per-pixel references.
swba_add_test(test_frontend_kernels SOURCES test_frontend_kernels.cpp LIBS swba_frontend)
# Map tracking: lost landmarks observed again under their old ids, wrong ones refused.
swba_add_test(test_frontend_map SOURCES test_frontend_map.cpp LIBS swba_frontend COST 3)
# Anchored refinement: tracks played out and back over the same images end where they started.
swba_add_test(test_frontend_anchor SOURCES test_frontend_anchor.cpp LIBS swba_frontend)
