# swba_stress: the real-data stress suite behind `make stress` (docs/evaluation.md): swba_replay
# over every clip x playback variant x window mode; a table, stress.json and a drift chart.
add_executable(swba_stress swba_stress.cpp stress_matrix.cpp stress_chart.cpp)
target_link_libraries(swba_stress PRIVATE swba_report swba_warnings)
