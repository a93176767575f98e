add_executable(swba_loop_eval swba_loop_eval.cpp)
target_link_libraries(swba_loop_eval PRIVATE swba_loop swba_app swba_frontend swba_estimator swba_drivers
                      swba_alloc_guard swba_warnings)
