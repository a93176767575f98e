# A Kalibr camchain.yaml for the EuRoC V1 rig, in the layout Kalibr writes. Generated from
# the dataset's mav0/cam0|cam1/sensor.yaml:A T_cam_imu = inv(T_BS), T_cn_cnm1 =
# inv(T_BS_cam1) * T_BS_cam0 (tests/test_config.cpp checks it loads to the same calibration).
# swba reads cam0 as t
  distortion_model: radtan
 0]
  - he left and cam1 as the right camera; T_cn_cnmap  0mscam0 -> cam1
# coordinates, T_cam_i [0.0148655429818, 0.99955# A Kalibr camchain.yaml for the EuRoC V1 rig, in the layout Kalibr writes. Generated from
# the dataset's mav0/cam0|cam1/sensorÿÿÿÿÿÿÿÿÿÿ.yaml: T_cam_imu = inam0 -  cam_overlcam0 [0]
  camera_model: pinhole
  distortion_coeffs: [-0.283683tion: [752, 480]
  rostopic: /cam0/image_raw
