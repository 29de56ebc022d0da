#!/usr/bin/env bash
# Builds the libFuzzer harnesses (the fuzz preset: clang, ASan + UBSan) and runs each for a
# bounded time, from seed corpora made of the real files in ../shared/data, the project's own
# configs and tests/fuzz/regressions/. A crash, hang or sanitizer report leaves its input in
# build-fuzz/fuzzing/artifacts/<target>/ and fails the script; save it in tests/fuzz/regressions/<target>/
# once fixed, so the test suite replays it.
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET (60)] [TARGETS AT ONCE (the cores)]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${MOCAP_SHARED_DATA:-$root/../shared/data}"
secs="${1:-60}"
jobs="${2:-$(nproc)}"
targets="bvh cal opencv_yml opencv_json dataset run_config body joints_csv poses_csv rig trc metrics_json qca calib_toml"
cmake --preset fuzz > /dev/null
cmake --build --preset fuzz
bin="$root/build-fuzz/bin"
work="$root/build-fuzz/fuzzing"
mkdir -p "$work"

seed() {  # seed TARGET FILES...
  local t="$1"; shift
  mkdir -p "$work/corpus/$t"
  for f in "$@"; do [ -f "$f" ] && cp -f "$f" "$work/corpus/$t/seed-$(basename "$f")"; done
  return 0
}
for t in $targets; do seed "$t" "$root"/tests/fuzz/regressions/"$t"/*; done
seed bvh "$shared"/mocap/cmu/*.bvh
seed trc "$shared"/mocap/opensim/*.trc
seed qca "$shared"/mocap/pose2sim/*.qca.txt
seed cal "$shared"/bodytrack-sequenceB/sequenceB_1/CALIB/*.cal
seed run_config "$root"/configs/demo.toml "$root"/configs/eval/*.toml "$root"/configs/bodytrack/fit.toml
seed body "$root"/configs/body/default.toml "$root"/configs/shbm/*.toml
[ -d "$root/eval-data/walk-02_01" ] && seed opencv_yml "$root"/eval-data/walk-02_01/calib/*.yml
[ -d "$root/eval-data/walk-02_01" ] && seed dataset "$root"/eval-data/walk-02_01/dataset.toml
[ -d "$root/eval-data/walk-02_01" ] && seed poses_csv "$root"/eval-data/walk-02_01/initial_pose.csv

run_one() {
  local t="$1"
  rm -rf "$work/artifacts/$t" && mkdir -p "$work/artifacts/$t"   # a fresh start: only this run's findings count
  "$bin/fuzz_$t" -max_total_time="$secs" -timeout=20 -rss_limit_mb=4096 -max_len=131072 -print_final_stats=1 \
    -artifact_prefix="$work/artifacts/$t/" "$work/corpus/$t" > "$work/$t.log" 2>&1 || true
  local runs
  runs=$(grep -o "stat::number_of_executed_units: *[0-9]*" "$work/$t.log" | grep -o "[0-9]*$" || echo 0)
  local found
  found=$(find "$work/artifacts/$t" -type f | wc -l)
  printf '%-12s %10s runs in %s s (%s/s)  %s\n' "$t" "$runs" "$secs" "$(( runs / (secs > 0 ? secs : 1) ))" \
    "$([ "$found" -eq 0 ] && echo ok || echo "FOUND $found: $work/artifacts/$t")"
}
export -f run_one
export bin work secs
printf '%s\n' $targets | xargs -P "$jobs" -I{} bash -c 'run_one {}' | tee "$work/report.txt"
! grep -q FOUND "$work/report.txt"
