# A Kalibr camchain.yaml for the EuRoC V1 rig, in the layout Kalibr writes. Generated from
# the dataset's mav0/cam0|cam1/sensor.yaml: T_cam_imu = inv(T_BS), T_cn_cnm1 =
# inv(T_BS_cam1) * T_BS_cam0 (tests/test_config.cpp checks it loads to the same calibration).
# swba reads cam0 as the left and cam1 as the right camera; T_cn_cnm1 maps cam0 -> cam1
# coordinates, T_cam_imu maps IMU -> camera coordinates.
cam0:
  T_cam_imu:
  - [0.0148655429818, 0.999557249008, -0.0257744366974, 0.0652229095355085]
  - [-0.999880929698, 0.0149672133247, 0.00375618835797, -0.0207063854927083]
  - [0.00414029679422, 0.025715529948, 0.999660727178, -0.00805460246002837]
  - [0, 0, 0, 1]
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cam_imu:
  - [0.0125552670891, 0.999598781151, -0.0253898008918, -0.0449019806824887]
  - [-0.999755099723, 0.0130119051815, 0.0179005838253, -0.0205697712589131]
  - [0.0182237714554, 0.0251588363115, 0.999517347078, -0.00863813512603014]
  - [0, 0, 0, 1]
  T_cn_cnm1:
  - [0.99999725647745, 0.00231206719242016, 0.000376008102350993, -0.110073808127139]
  - [-0.00231713572328462, 0.999898048506528, 0.0140898358466973, 0.000399121547014457]
  - [-0.000343393120588828, -0.0140906684526704, 0.999900662638179, -0.000853702503351319]
  - [0, 0, 0, 1]
  cam_overlaps: [0]
  camera_model: pinhole
  distortion_coeffs: [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05]
  distortion_model: radtan
  intrinsics: [457.587, 456.134, 379.999, 255.238]
  resolution: [752, 480]
  rostopic: /cam1/image_raw
