# The fuzz targets of tests/fuzz/ and the library each links (read by tests/fuzz.cmake for
# the regression replay in the test suite, and by tests/fuzz/CMakeLists.txt for libFuzzer).
set(SWBA_FUZZ_TARGETS config kalibr euroc_yaml kitti_calib opencv_calib euroc_replay kitti_replay png pixel_convert pair_sync gtsam)
set(SWBA_FUZZ_LIBS_config swba_app)
set(SWBA_FUZZ_LIBS_kalibr swba_app)
set(SWBA_FUZZ_LIBS_euroc_yaml swba_estimator)
set(SWBA_FUZZ_LIBS_kitti_calib swba_estimator)
set(SWBA_FUZZ_LIBS_opencv_calib swba_estimator)
set(SWBA_FUZZ_LIBS_euroc_replay swba_drivers)
set(SWBA_FUZZ_LIBS_kitti_replay swba_drivers)
set(SWBA_FUZZ_LIBS_png swba_drivers)
set(SWBA_FUZZ_LIBS_pixel_convert swba_drivers)
set(SWBA_FUZZ_LIBS_pair_sync swba_drivers)
set(SWBA_FUZZ_LIBS_gtsam swba_synth)
