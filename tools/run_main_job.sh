#!/usr/bin/env bash
# The main job (`make run`): the most complete real thing that exists in this build.
#   1. swba_fw on the simulated rig (the application, issue 6), when built;
#   2. otherwise swba_solve on the real KITTI stereo BA problem in ../shared/data;
#   3. otherwise the unit test suite, saying so.
set -euo pipefail
build=${1:-build}
data=${SWBA_DATA_DIR:-$(cd "$(dirname "$0")/../.." && pwd)/shared/data}
if [ -x "$build/bin/swba_fw" ]; then
  exec "$build/bin/swba_fw" --config config/sim.yaml
fi
if [ -x "$build/bin/swba_solve" ] && [ -f "$data/gtsam_stereo_vo/VO_calibration.txt" ]; then
  echo "swba: the application (swba_fw) is not built yet; solving the real KITTI stereo BA problem"
  exec "$build/bin/swba_solve" --calibration "$data/gtsam_stereo_vo/VO_calibration.txt" \
    --poses "$data/gtsam_stereo_vo/VO_camera_poses_large.txt" \
    --factors "$data/gtsam_stereo_vo/VO_stereo_factors_large.txt" --reps 5
fi
echo "swba: neither the application nor the solver tool is built yet; running the unit tests"
cd "$build" && exec ctest --output-on-failure
