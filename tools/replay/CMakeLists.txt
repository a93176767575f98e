# The command line (host code: std::string allowed), apart from main() for the tests.
add_library(swba_replay_options STATIC replay_options.cpp)
target_include_directories(swba_replay_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swba_replay_options PUBLIC swba_drivers PRIVATE swba_warnings)
add_executable(swba_replay swba_replay.cpp)
target_link_libraries(swba_replay PRIVATE swba_replay_options swba_app swba_alloc_guard swba_warnings)
