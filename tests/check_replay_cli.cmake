# swba_replay's command line: a bad option value is exit code 2 naming the option and its
# accepted range; a palindrome run on KITTI (7 frames) is exit 0 with closure and step
# figures in the JSON line and the step columns in frames.csv.
# EMU: the cross-compiling emulator (a list), empty on the host. DATA: ../shared/data
# ($ENV{SWBA_DATA_DIR} wins, as for the unit tests).
set(run ${EMU} ${REPLAY})
if(DEFINED ENV{SWBA_DATA_DIR})
  set(DATA $ENV{SWBA_DATA_DIR})
endif()
set(kitti ${DATA}/kitti_seq1)
file(MAKE_DIRECTORY ${OUT})

function(expect_rejected pattern)
  execute_process(COMMAND ${run} --kitti ${kitti} --out ${OUT}/bad --quiet ${ARGN}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 2)
    message(FATAL_ERROR "${ARGN}: exit code ${rc}, expected 2\n${out}${err}")
  endif()
  if(NOT err MATCHES "${pattern}")
    message(FATAL_ERROR "${ARGN}: the message does not name the option and range: ${err}")
  endif()
endfunction()

# Rejected before the dataset is opened.
expect_rejected("--stride 0: out of range \\(accepted: an integer in \\[1, 1000\\]\\)" --stride 0)
expect_rejected("--gain 20: out of range \\(accepted: a number in \\[0.1, 10\\]\\)" --gain 20)
expect_rejected("--start x: not an integer" --start x)
expect_rejected("--reverse and --palindrome exclude each other" --reverse --palindrome)
message(STATUS "swba_replay: bad option values exit 2 with the range")

# --rosbag: a build without the library says so with exit code 2; a build with it asks for
# a calibration first (a bag has none), also exit code 2. ROSBAG: whether swba_rosbag is built.
function(expect_rosbag_rejected pattern)
  execute_process(COMMAND ${run} --rosbag ${OUT}/absent.bag --left /cam0/image_raw --right /cam1/image_raw --quiet ${ARGN}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 2 OR NOT err MATCHES "${pattern}")
    message(FATAL_ERROR "--rosbag ${ARGN}: exit code ${rc} (expected 2), stderr: ${err}")
  endif()
endfunction()
expect_rejected("exactly one of --euroc DIR, --kitti DIR and --rosbag FILE is needed" --rosbag x.bag)
expect_rejected("--left and --right name the topics of a --rosbag FILE" --left /cam0/image_raw)
if(ROSBAG)
  expect_rosbag_rejected("--rosbag needs --config F with calibration.source inline, kalibr, euroc or kitti")
  message(STATUS "swba_replay --rosbag: refused without a calibration")
else()
  expect_rosbag_rejected("--rosbag: this build has no ROS bag support: librosbag-storage-dev and libsensor-msgs-dev")
  message(STATUS "swba_replay --rosbag: this build has no ROS bag support, and says so")
endif()

if(NOT EXISTS ${kitti}/poses.txt)
  message(STATUS "SWBA-SKIP: real data not found at ${kitti} (clone ../shared beside the checkout or set SWBA_DATA_DIR)")
  return()
endif()
# The range of --start depends on the clip (51 pairs).
expect_rejected("--start 60: out of range for this clip with --stride 1 \\(accepted: an integer in \\[0, 49\\]" --start 60)

# 20, 30, 40, 50, 40, 30, 20: the turning pair once.
execute_process(COMMAND ${run} --kitti ${kitti} --palindrome --stride 10 --start 20 --deterministic --quiet
                        --out ${OUT}/palindrome
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "palindrome run: exit code ${rc}\n${out}${err}")
endif()
foreach(p "\"frames\": 7," "\"allocs_after_init\": 0," "\"closure_pct\": [0-9]" "\"step_ratio_mean\": [0-9]"
          "\"step_ratio_median\": [0-9]" "\"step_rot_err_mean_deg\": [0-9]"
          "\"playback\": {\"stride\": 10, \"start\": 20, \"order\": \"palindrome\", \"gain\": 1}")
  if(NOT out MATCHES "${p}")
    message(FATAL_ERROR "palindrome run: '${p}' not in the report\n${out}")
  endif()
endforeach()
file(STRINGS ${OUT}/palindrome/frames.csv rows)
list(LENGTH rows n)
list(GET rows 0 header)
if(NOT n EQUAL 8 OR NOT header MATCHES ",age_ms,step_ratio,step_rot_err_deg$")
  message(FATAL_ERROR "palindrome run: frames.csv has ${n} lines, header '${header}'")
endif()
set(previous -1)
foreach(i RANGE 1 7)
  list(GET rows ${i} row)
  string(REGEX MATCH "^[0-9.]+" t "${row}")
  if(NOT t GREATER previous)
    message(FATAL_ERROR "palindrome run: timestamps not increasing at row ${i}: ${t} after ${previous}")
  endif()
  set(previous ${t})
  if(i GREATER 1 AND NOT row MATCHES ",[0-9.]+,[0-9.]+$")
    message(FATAL_ERROR "palindrome run: row ${i} has no step figures: ${row}")
  endif()
endforeach()
message(STATUS "swba_replay palindrome: 7 frames, closure and steps reported")
