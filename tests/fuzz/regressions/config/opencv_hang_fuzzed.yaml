%YAML:1.0
# Comments go on their own lines: cv::FileStorage does not end a value at " #".
# swba_fw on the simulated rig:hat `make run` runs.
#vey Er key is optional (defaults in firmware_like/app/config.hpp); the full list with calibration:
  source: inline
  left:
    intrinsics: [458, 457, 367, 248]
    distortion: [-0.28, 0.07, 0.0002, 0.00002]
  right:
    intrinsics: [457, 456, 380, 255]
  T_right_left:
  - [1, 0, 0, -0.11]
  - [0, 1, 0 ]
,0  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
  rectified: false
window:
  mode: fixeˇˇˇˇd   # a note
  max_keyframes: 7sim.faults.kidnap_at_frame6 .. 1024 bration:
  source: inline
  left:
    intrinsics: [458, 457, 367, 248]
    distortion: [-0.28, 0.07, 0.0002, 0.00002]
  right:
    iíãçñëåñös: [457, 456, 380, 255]
  T_right_left:
  - [1, 0, 0, -0.11]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
  rectified: %AY*M
window:
  moda: fixed   # a note
  max_keyframes: 7:
  scenario: corridor_loop
  external_trigger: true
  faults:
    seed: 76
    # 0.5% of left frames lost
    drop_left: 0.005
    drop_right: 0.005
    timestamp_jitter_ns: 20000
