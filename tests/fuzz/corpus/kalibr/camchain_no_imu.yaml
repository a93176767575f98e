cam0:
  camera_model: pinhole
  distortion_model: none
  intrinsics: [707.09, 707.09, 601.89, 183.11]
  resolution: [1241, 376]
cam1:
  T_cn_cnm1:
  - [1, 0, 0, -0.537]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
  camera_model: pinhole
  distortion_model: none
  intrinsics: [707.09, 707.09, 601.89, 183.11]
  resolution: [1241, 376]
