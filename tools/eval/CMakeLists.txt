# swba_eval: an estimated trajectory against its ground truth, with the figures of the public
# KITTI evaluation tool (docs/evaluation.md, "swba_eval"); the metrics are swba_report's.
# The command line (host code: std::string allowed), apart from main() for the tests.
add_library(swba_eval_options STATIC eval_options.cpp)
target_include_directories(swba_eval_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swba_eval_options PUBLIC swba_report PRIVATE swba_warnings)
add_executable(swba_eval swba_eval.cpp eval_plot.cpp)
target_link_libraries(swba_eval PRIVATE swba_eval_options swba_report swba_warnings)
