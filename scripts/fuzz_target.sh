#!/usr/bin/env bash
# Runs one libFuzzer harness for a bounded time from a seed corpus made of the real files in
# ../shared/data, the project's own configs and tests/fuzz/regressions/<target>/. A crash, hang
# or sanitizer report leaves its input in WORK/artifacts/<target>/ and fails the script; save it
# in tests/fuzz/regressions/<target>/ once fixed, so the test suite replays it. CTest runs this
# for every target in the sanitize build (fuzz_<target>); scripts/fuzz.sh runs them all longer.
#
#   bash scripts/fuzz_target.sh BIN_DIR WORK_DIR TARGET SECONDS
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${MOCAP_SHARED_DATA:-$root/../shared/data}"
bin="$1" work="$2" t="$3" secs="$4"
[ -x "$bin/fuzz_$t" ] || { echo "fuzz_target.sh: $bin/fuzz_$t: no such harness (build the sanitize preset)" >&2; exit 2; }
corpus="$work/corpus/$t"
mkdir -p "$corpus"
seed() {
  for f in "$@"; do [ -f "$f" ] && cp -f "$f" "$corpus/seed-$(basename "$f")"; done
  return 0
}
seed "$root"/tests/fuzz/regressions/"$t"/*
case "$t" in
  bvh) seed "$shared"/mocap/cmu/*.bvh ;;
  trc) seed "$shared"/mocap/opensim/*.trc ;;
  qca) seed "$shared"/mocap/pose2sim/*.qca.txt ;;
  cal) seed "$shared"/bodytrack-sequenceB/sequenceB_1/CALIB/*.cal ;;
  run_config) seed "$root"/configs/demo.toml "$root"/configs/eval/*.toml "$root"/configs/bodytrack/fit.toml ;;
  body) seed "$root"/configs/body/default.toml "$root"/configs/shbm/*.toml ;;
esac
artifacts="$work/artifacts/$t"
rm -rf "$artifacts" && mkdir -p "$artifacts"  # a fresh start: only this run's findings count
log="$work/$t.log"
"$bin/fuzz_$t" -max_total_time="$secs" -timeout=20 -rss_limit_mb=4096 -max_len=131072 -print_final_stats=1 \
  -artifact_prefix="$artifacts/" "$corpus" > "$log" 2>&1 || true
runs=$(grep -o "stat::number_of_executed_units: *[0-9]*" "$log" | grep -o "[0-9]*$" || echo 0)
found=$(find "$artifacts" -type f | wc -l)
if [ "$found" -eq 0 ] && [ "$runs" -gt 0 ]; then
  printf '%-12s %10s runs in %s s (%s/s)  ok\n' "$t" "$runs" "$secs" "$((runs / (secs > 0 ? secs : 1)))"
  exit 0
fi
printf '%-12s %10s runs in %s s  FAILED: %s finding(s) in %s (log %s)\n' "$t" "$runs" "$secs" "$found" "$artifacts" "$log"
tail -40 "$log"
exit 1
