#!/usr/bin/env bash
# The main job (`make run`): the most complete real thing that exists in this build.
#   1. swba_fw on the simulated rig (the application, issue 6), when built;
#   2. otherwise swba_sim_run: the full pipeline (rendered rig with trigger simulation and
#      light faults -> pair sync -> front-end -> sliding-window BA) against ground truth;
#   3. otherwise swba_solve on the real KITTI stereo BA problem in ../shared/data.
set -euo pipefail
build=${1:-build}
data=${SWBA_DATA_DIR:-$(cd "$(dirname "$0")/../.." && pwd)/shared/data}
if [ -x "$build/bin/swba_fw" ]; then
  exec "$build/bin/swba_fw" --config config/sim.yaml
fi
if [ -x "$build/bin/swba_sim_run" ]; then
  exec "$build/bin/swba_sim_run" --frames "${SWBA_RUN_FRAMES:-2000}"
fi
if [ -x "$build/bin/swba_solve" ] && [ -f "$data/gtsam_stereo_vo/VO_calibration.txt" ]; then
  exec "$build/bin/swba_solve" --calibration "$data/gtsam_stereo_vo/VO_calibration.txt" \
    --poses "$data/gtsam_stereo_vo/VO_camera_poses_large.txt" \
    --factors "$data/gtsam_stereo_vo/VO_stereo_factors_large.txt" --reps 5
fi
echo "swba: nothing to run in $build" >&2
exit 1
