#!/usr/bin/env bash
# Builds the libFuzzer harnesses (the sanitize preset: clang, ASan + UBSan, in build-sanitize/)
# and runs each for a bounded time with scripts/fuzz_target.sh, several at once. The test suite
# of the sanitize preset already runs each for 10 s; this is for longer runs.
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET (60)] [TARGETS AT ONCE (the cores)]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
secs="${1:-60}"
jobs="${2:-$(nproc)}"
cmake --preset sanitize > /dev/null
cmake --build --preset sanitize --target fuzz_all
work="$root/build-sanitize/fuzzing"
mkdir -p "$work"
targets=$(sed -n 's/^set(MOCAP_FUZZ_TARGETS \(.*\))$/\1/p' "$root/tests/fuzz/CMakeLists.txt")
printf '%s\n' $targets | xargs -P "$jobs" -I{} bash "$root/scripts/fuzz_target.sh" "$root/build-sanitize/bin" "$work" {} "$secs" \
  | tee "$work/report.txt"
! grep -q FAILED "$work/report.txt"
