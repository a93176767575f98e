# Synthetic BA problems with ground truth, for tests and benchmarks (host code: std::vector
# and exceptions allowed; never linked by the product).
add_library(swba_synth STATIC synthetic_ba.cpp gtsam_io.cpp sequence.cpp pose_graph_synth.cpp)
target_include_directories(swba_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swba_synth PUBLIC swba_estimator PRIVATE swba_warnings)
