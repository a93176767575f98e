#!/usr/bin/env bash
# `make bench`: every benchmark binary that exists in this build, one after another.
set -euo pipefail
build=${1:-build}
ran=0
for b in swba_bench swba_frontend_bench swba_timing; do
  if [ -x "$build/bin/$b" ]; then
    echo "=== $b"
    "$build/bin/$b"
    ran=1
  fi
done
[ $ran -eq 1 ] || echo "swba: no benchmark is built yet (swba_bench lands with the estimator issue)"
