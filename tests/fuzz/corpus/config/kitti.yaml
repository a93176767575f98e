%YAML:1.0
# Comments go on their own lines: cv::FileStorage does not end a value at " #".
# Replay of a KITTI odometry sequence (swba_replay --kitti DIR sets replay.root).
board: replay
camera:
  width: 1226
  height: 370
  fps: 10
calibration:
  # <root>/calib.txt (rectified; baseline = -P1[3] / P1[0])
  source: board
window:
  mode: marginalize
  max_depth_m: 120
loop:
  max_frames: 0
  health_period_s: 0
  progress_period_s: 1
output:
  directory: out/kitti
replay:
  dataset: kitti
  root: ../shared/data/kitti_seq1
  kitti_rate_hz: 10
