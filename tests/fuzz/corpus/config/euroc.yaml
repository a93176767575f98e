%YAML:1.0
# Comments go on their own lines: cv::FileStorage does not end a value at " #".
# Replay of a EuRoC/ASL sequence (swba_replay --euroc DIR sets replay.root).
board: replay
camera:
  width: 752
  height: 480
  fps: 20
calibration:
  # mav0/cam0|cam1/sensor.yaml of the dataset
  source: board
window:
  mode: marginalize
loop:
  # the whole recording
  max_frames: 0
  health_period_s: 0
  progress_period_s: 1
output:
  directory: out/euroc
replay:
  dataset: euroc
  root: ../shared/data/euroc_v101_micro
  # ground_truth: defaults to <root>/groundtruth_openvins/V1_01_easy.txt when present
