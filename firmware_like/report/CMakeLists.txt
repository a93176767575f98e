# swba_report: trajectory evaluation (ATE/RPE/KITTI drift), the run report (one JSON line,
# TUM trajectory lines, latency percentiles) and SVG plots. Called by swba_fw and the tools
# after the real-time loop; the metric computations themselves never allocate.
swba_layer_root(firmware_like SWBA_FIRMWARE_LIKE_ROOT)
add_library(swba_report STATIC
  svg_writer.cpp
  trajectory_metrics.cpp
  step_metrics.cpp
  run_report.cpp
  report_plots.cpp
)
target_include_directories(swba_report PUBLIC ${SWBA_FIRMWARE_LIKE_ROOT})
target_link_libraries(swba_report PUBLIC swba_estimator swba_common PRIVATE swba_product)
