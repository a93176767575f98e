# Tests of firmware_like/report: trajectory metrics, the run report and the SVG writer.
swba_add_test(test_report SOURCES test_report_svg.cpp test_report_metrics.cpp test_report_run.cpp test_report_real.cpp
  test_report_steps.cpp test_report_odometry.cpp test_report_files.cpp LIBS swba_report)
# The odometry evaluation against kitti-odom-eval's own figures (../shared/data/kitti_odom_eval).
swba_add_test(test_odometry_reference SOURCES test_odometry_reference.cpp LIBS swba_report)
