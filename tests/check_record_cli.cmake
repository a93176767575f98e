# swba_record and swba_fw --record on the sim board, read back by swba_replay --euroc:
# a run of N pairs replays N frames; SIGINT exits 0 and the folder replays every pair the
# end line counts as written; a bad option exits 2.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
set(frames 30)

execute_process(COMMAND ${RECORD} --config ${SRC}/config/sim.yaml --out ${OUT}/a --queue-slots 1
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2)
  message(FATAL_ERROR "--queue-slots 1: exit code ${rc}, expected 2\n${out}${err}")
endif()

execute_process(COMMAND ${RECORD} --config ${SRC}/config/sim.yaml --out ${OUT}/a --frames ${frames} --quiet
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\"pairs\": ${frames}, \"written\": ${frames}, \"dropped_oldest\": 0,.*\"allocs_after_start\": 0}")
  message(FATAL_ERROR "swba_record --frames ${frames}: exit code ${rc}\n${out}${err}")
endif()
execute_process(COMMAND ${REPLAY} --euroc ${OUT}/a --out ${OUT}/a_replay --quiet --deterministic
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\"frames\": ${frames},")
  message(FATAL_ERROR "swba_replay of the recording: exit code ${rc}\n${out}${err}")
endif()
if(NOT out MATCHES "\"ate_rmse_m\": [0-9]")
  message(FATAL_ERROR "swba_replay of the recording: no ground-truth evaluation\n${out}")
endif()

# SIGINT: the recording ends cleanly; what it wrote replays.
execute_process(COMMAND timeout --preserve-status -s INT 3 ${RECORD} --config ${SRC}/config/sim.yaml --out ${OUT}/b --quiet
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\"written\": ([0-9]+),.*\"ended\": \"stop_requested\", \"recording\": \"stopped\"")
  message(FATAL_ERROR "swba_record SIGINT: exit code ${rc}\n${out}${err}")
endif()
string(REGEX MATCH "\"written\": ([0-9]+)" m "${out}")
set(written ${CMAKE_MATCH_1})
if(written LESS 5)
  message(FATAL_ERROR "swba_record SIGINT: only ${written} pairs in 3 s\n${out}")
endif()
execute_process(COMMAND ${REPLAY} --euroc ${OUT}/b --out ${OUT}/b_replay --quiet --deterministic
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\"frames\": ${written},")
  message(FATAL_ERROR "swba_replay of the interrupted recording (${written} pairs written): exit code ${rc}\n${out}${err}")
endif()

# swba_fw --record: recording while estimating, the recorder's line in the report.
execute_process(COMMAND ${FW} --config ${SRC}/config/sim.yaml --frames 20 --out ${OUT}/c_out --record ${OUT}/c --quiet
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "recorder: [^\n]*: stopped; ([0-9]+) pairs written")
  message(FATAL_ERROR "swba_fw --record: exit code ${rc}\n${out}${err}")
endif()
set(written ${CMAKE_MATCH_1})
if(NOT out MATCHES "\"recording\": {\"ended\": \"stopped\", \"written\": ${written},")
  message(FATAL_ERROR "swba_fw --record: no recording object in the report\n${out}")
endif()
execute_process(COMMAND ${REPLAY} --euroc ${OUT}/c --out ${OUT}/c_replay --quiet --deterministic
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\"frames\": ${written},")
  message(FATAL_ERROR "swba_replay of swba_fw's recording (${written} written): exit code ${rc}\n${out}${err}")
endif()
message(STATUS "swba_record command line: ok")
