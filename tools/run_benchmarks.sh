#!/usr/bin/env bash
# `make bench`: every benchmark binary that exists in this build, one after another. A
# benchmark that exits non-zero (swba_bench: a converged comparison stopped at its cap) does
# not stop the others; the script then exits 1 and names it.
set -uo pipefail
build=${1:-build}
ran=0
failed=()
for b in swba_bench swba_frontend_bench swba_timing; do
  if [ -x "$build/bin/$b" ]; then
    echo "=== $b"
    "$build/bin/$b" || failed+=("$b")
    ran=1
  fi
done
[ $ran -eq 1 ] || echo "swba: no benchmark is built yet in $build"
if [ ${#failed[@]} -gt 0 ]; then
  echo "swba: benchmark(s) exited non-zero: ${failed[*]}"
  exit 1
fi
