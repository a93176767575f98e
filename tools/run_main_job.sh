#!/usr/bin/env bash
# The main job (`make run`): swba_fw, the on-board program, on the simulated rig
# (config/sim.yaml: corridor loop, 752x480 at 20 Hz, hardware-trigger simulation, light
# faults), writing out/trajectory.tum, out/frames.csv, out/report.json, out/report.svg.
#   SWBA_RUN_FRAMES=N overrides the number of frames (config: 3000).
set -euo pipefail
build=${1:-build}
cd "$(dirname "$0")/.."
args=(--config config/sim.yaml --out out)
if [ -n "${SWBA_RUN_FRAMES:-}" ]; then args+=(--frames "$SWBA_RUN_FRAMES"); fi
exec "$build/bin/swba_fw" "${args[@]}"
