# swba_report: trajectory evaluation (alignment, ATE/RPE, KITTI sub-sequence errors, the
# kitti-odom-eval pipeline), trajectory files (KITTI/TUM/EuRoC) and their association, the
# run report (one JSON line, TUM trajectory lines, latency percentiles) and SVG plots.
# Called by swba_fw and the tools after the real-time loop; nothing here allocates (stdio's
# file buffers aside).
swba_layer_root(firmware_like SWBA_FIRMWARE_LIKE_ROOT)
add_library(swba_report STATIC
  svg_writer.cpp
  svg_axes.cpp
  pose_matrix.cpp
  trajectory_metrics.cpp
  odometry_eval.cpp
  trajectory_file.cpp
  step_metrics.cpp
  run_report.cpp
  report_plots.cpp
)
target_include_directories(swba_report PUBLIC ${SWBA_FIRMWARE_LIKE_ROOT})
target_link_libraries(swba_report PUBLIC swba_estimator swba_common PRIVATE swba_product)
