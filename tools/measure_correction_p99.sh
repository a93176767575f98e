#!/usr/bin/env bash
# The real-time loop's per-frame latency with the global correction off and on: swba_fw on
# config/sim.yaml (corridor loop), the same binary, the runs alternated (off, on, off, on,
# ...) so that the load of a shared machine falls on both alike. Prints each run's frame
# p50/p99/max and deadline misses from its report.json, then the medians of p99 per setting
# and their ratio; also the p99 over the frames from `from` on (default 1100: the corridor's
# first revisit is at ~1050, so the thread solves from there on) from frames.csv. The "on"
# runs' loop-closure summary lines are printed too.
#   tools/measure_correction_p99.sh [build] [frames (default 3000)] [pairs (default 2)] [from (default 1100)]
set -euo pipefail
build=${1:-build}
frames=${2:-3000}
pairs=${3:-2}
from=${4:-1100}
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^  enabled: true/  enabled: false/' config/sim.yaml > "$work/off.yaml"
cp config/sim.yaml "$work/on.yaml"
grep -q 'enabled: false' "$work/off.yaml" || { echo "config/sim.yaml has no loop_closure.enabled: true"; exit 2; }
field() { sed -n "s/.*\"$2\": \([0-9.eE+-]*\).*/\1/p" "$1" | head -1; }
frame_p99() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["stages_ms"]["frame"]["p99"])' "$1"; }
# p99 of total_ms (column 8 of frames.csv) over the rows from data row $from on.
late_p99() { python3 -c '
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))[1 + int(sys.argv[2]):]
v = sorted(float(r[7]) for r in rows)
print("%.2f" % v[max(0, -(-99 * len(v) // 100) - 1)] if v else "nan")' "$1" "$2"; }
declare -a p99_off p99_on late_off late_on
for ((i = 0; i < pairs; ++i)); do
  for mode in off on; do
    "$build/bin/swba_fw" --config "$work/$mode.yaml" --out "$work/out_$mode" --frames "$frames" > "$work/$mode.log" 2>&1
    r="$work/out_$mode/report.json"
    p=$(frame_p99 "$r")
    l=$(late_p99 "$work/out_$mode/frames.csv" "$from")
    printf '%-3s run %d: frame p50 %s p99 %s max %s ms, deadline misses %s; p99 from frame %s: %s ms\n' "$mode" "$i" \
      "$(field "$r" frame_ms_p50)" "$p" "$(field "$r" frame_ms_max)" "$(field "$r" deadline_misses)" "$from" "$l"
    if [ "$mode" = off ]; then p99_off+=("$p"); late_off+=("$l"); else p99_on+=("$p"); late_on+=("$l"); fi
    if [ "$mode" = on ]; then grep '^loop closure: [0-9]* keyframes\|keyframe ATE\|posted solves still' "$work/on.log" || true; fi
  done
done
python3 - "${p99_off[*]}" "${p99_on[*]}" "${late_off[*]}" "${late_on[*]}" "$from" <<'PY'
import statistics, sys
for name, i in (("whole run", 1), ("from frame " + sys.argv[5], 3)):
    off = [float(x) for x in sys.argv[i].split()]
    on = [float(x) for x in sys.argv[i + 1].split()]
    a, b = statistics.median(off), statistics.median(on)
    print(f"frame p99 median, {name}: off {a:.2f} ms, on {b:.2f} ms, on/off {b / a:.3f}")
PY
