calibration:
  source: inline
  left:
    intrinsics: [458, 457, 367, 248]
    distortion: [-0.28, 0.07, 0.0002, 0.00002]
  right:
    intrinsics: [457, 456, 380, 255]
  T_right_left:
  - [1, 0, 0, -0.11]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
  rectified: false
window:
  mode: fixed   # a note
  max_keyframes: 7
