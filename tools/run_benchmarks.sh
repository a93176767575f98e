#!/usr/bin/env bash
# `make bench`: every benchmark binary that exists in this build, one after another. A
# benchmark that fails (swba_bench: a converged comparison stopped at its cap; swba_timing:
# bad arguments, or a bound it cannot trust, exit 3) does not stop the others; the script
# then exits 1 and names it. swba_timing's verdict is a result, not a failure: a projected
# worst case that does not fit the target (its exit code 1) is reported as FAIL at the end
# and the script still exits 0.
set -uo pipefail
build=${1:-build}
ran=0
failed=()
verdict=""
for b in swba_bench swba_frontend_bench swba_timing; do
  if [ -x "$build/bin/$b" ]; then
    echo "=== $b"
    "$build/bin/$b"
    rc=$?
    ran=1
    if [ "$b" = swba_timing ]; then
      case $rc in
        0) verdict="PASS (the projected worst-case frame fits its budget)" ;;
        1) verdict="FAIL (the projected worst-case frame does not fit its budget; docs/timing_budget.md)" ;;
        *) failed+=("$b (exit $rc)") ;;
      esac
    elif [ $rc -ne 0 ]; then
      failed+=("$b (exit $rc)")
    fi
  fi
done
[ $ran -eq 1 ] || echo "swba: no benchmark is built yet in $build"
[ -n "$verdict" ] && echo "swba: timing verdict: $verdict"
if [ ${#failed[@]} -gt 0 ]; then
  echo "swba: benchmark(s) failed: ${failed[*]}"
  exit 1
fi
exit 0
