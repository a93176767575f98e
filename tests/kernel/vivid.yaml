%YAML:1.0
# swba_fw on the kernel's vivid cameras in the test VM (make test-kernel): board linux, the real
# V4L2 mmap path on /dev/video0 + /dev/video1, free-running (vivid has no trigger input).
# vivid shows a test pattern, so most frames come out degraded: this run checks the loop,
# not the estimate (exit 0, a pose per frame, zero allocations after Init).
board: linux
camera:
  width: 640
  height: 480
  fps: 20
calibration:
  source: inline
  left:
    intrinsics: [400, 400, 320, 240]
  right:
    intrinsics: [400, 400, 320, 240]
  T_right_left: [1, 0, 0, -0.1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
  rectified: true
loop:
  max_frames: 100
  health_period_s: 1
  progress_period_s: 0
  mlockall: true
output:
  directory: /tmp/fw
  record_capacity: 200
linux:
  left_device: /dev/video0
  right_device: /dev/video1
  v4l2_buffers: 4
  # vivid's default format: the YUYV luma path end to end (the contract suite streams GREY)
  pixel_format: YUYV
  external_trigger: false
