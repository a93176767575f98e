#!/usr/bin/env bash
# Runs the libFuzzer targets of a SWBA_FUZZ build (see docs/fuzzing.md).
# Usage: tools/run_fuzz.sh BUILD_DIR SECONDS_PER_TARGET [TARGET]...   (default: every target)
# Per target: starts from the committed corpus tests/fuzz/corpus/<t>/ and regressions/<t>/,
# writes new corpus entries to BUILD_DIR/fuzz-corpus/<t>/ (never into the committed corpus),
# crash/timeout/leak inputs to BUILD_DIR/fuzz-artifacts/<t>/, the log to BUILD_DIR/fuzz-logs/.
# Prints one line per target (executions, exec/s, seconds, crashes) and exits 1 when any
# target found a crash. FUZZ_JOBS=N runs N targets at a time (default 1); FUZZ_NICE=N
# runs them under nice -n N (default 10); FUZZ_FRESH=1 starts from an empty build corpus
# (BUILD_DIR/fuzz-corpus-fresh/, emptied first: only the committed inputs seed the run, as in CI).
set -uo pipefail
build=${1:?usage: tools/run_fuzz.sh BUILD_DIR SECONDS [TARGET]...}
seconds=${2:?seconds per target}
shift 2
src=$(cd "$(dirname "$0")/.." && pwd)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=($(sed -n 's/^set(SWBA_FUZZ_TARGETS \(.*\))$/\1/p' "$src/tests/fuzz/targets.cmake"))
fi
jobs=${FUZZ_JOBS:-1}
nice_level=${FUZZ_NICE:-10}
mkdir -p "$build/fuzz-logs"

run_one() {
  local t=$1
  local exe="$build/fuzz/fuzz_$t"
  local corpus="$build/fuzz-corpus/$t" artifacts="$build/fuzz-artifacts/$t"
  if [ "${FUZZ_FRESH:-0}" = 1 ]; then
    corpus="$build/fuzz-corpus-fresh/$t"
    rm -rf "$corpus"
  fi
  local log="$build/fuzz-logs/$t.log"
  rm -rf "$artifacts"
  mkdir -p "$corpus" "$artifacts"
  if [ ! -x "$exe" ]; then
    echo "run_fuzz: $exe missing (cmake --build $build)" > "$log"
    return
  fi
  local start end
  start=$(date +%s)
  # -timeout: one input taking longer is a hang (reported as a crash);
  # -rss_limit_mb: a memory blow-up is one too. New inputs go to $corpus (first folder).
  nice -n "$nice_level" "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "$corpus" "$src/tests/fuzz/corpus/$t" "$src/tests/fuzz/regressions/$t" > "$log" 2>&1
  echo "exit=$?" >> "$log"
  end=$(date +%s)
  echo "elapsed=$((end - start))" >> "$log"
}

running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

status=0
printf '%-14s %12s %9s %8s %8s\n' target executions exec/s seconds crashes
for t in "${targets[@]}"; do
  log="$build/fuzz-logs/$t.log"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  secs=$(sed -n 's/^elapsed=//p' "$log" | tail -1)
  code=$(sed -n 's/^exit=//p' "$log" | tail -1)
  crashes=$(find "$build/fuzz-artifacts/$t" -type f 2>/dev/null | wc -l)
  if [ "${code:-1}" != "0" ] && [ "$crashes" -eq 0 ]; then crashes=1; fi
  [ "$crashes" -gt 0 ] && status=1
  printf '%-14s %12s %9s %8s %8s\n' "$t" "${execs:-?}" "${rate:-?}" "${secs:-?}" "$crashes"
done
if [ "$status" -ne 0 ]; then
  echo "run_fuzz: crashes found: see $build/fuzz-logs/ and $build/fuzz-artifacts/ (add the input to" \
       "tests/fuzz/regressions/<target>/ once fixed)" >&2
fi
exit "$status"
