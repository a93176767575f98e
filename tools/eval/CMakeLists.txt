# swba_eval: the real-data stress suite behind `make eval` (docs/evaluation.md): swba_replay
# over every clip x playback variant x window mode; a table, eval.json and a drift chart.
add_executable(swba_eval swba_eval.cpp eval_matrix.cpp eval_chart.cpp)
target_link_libraries(swba_eval PRIVATE swba_report swba_warnings)
