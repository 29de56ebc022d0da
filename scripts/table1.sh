#!/usr/bin/env bash
# Reproduces docs/RESULTS.md's Table 1: renders the evaluation datasets from the CMU motion
# capture in ../shared/data (mocap-synth: default rig and noise, 60 fps like HumanEva-I), runs
# configs/eval/table1.toml with mocap-eval, and writes the report into eval-out/ (and, with
# --publish, docs/RESULTS.md with its pictures in docs/results/).
#
#   bash scripts/table1.sh [--publish]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${MOCAP_SHARED_DATA:-$root/../shared/data}/mocap/cmu"
bin="$root/build/bin"
[ -x "$bin/mocap-eval" ] || cmake --workflow --preset release
[ -f "$data/02_01.bvh" ] || { echo "table1.sh: $data/02_01.bvh not found (the shared data folder)" >&2; exit 1; }
mkdir -p "$root/eval-data"
start=$(date +%s)
# CMU's headers say 30 fps; both clips were captured at 120 Hz (their PROVENANCE.md).
"$bin/mocap-synth" --bvh "$data/02_01.bvh" --bvh-fps 120 --fps 60 --seed 1 --out "$root/eval-data/walk-02_01" --force --quiet
"$bin/mocap-synth" --bvh "$data/49_04.bvh" --bvh-fps 120 --fps 60 --seed 2 --out "$root/eval-data/run-49_04" --force --quiet
"$bin/mocap-eval" "$root/configs/eval/table1.toml" --out "$root/eval-out/table1"
echo "table1.sh: $(( $(date +%s) - start )) s in all"
if [ "${1:-}" = "--publish" ]; then
  python3 "$root/scripts/results_md.py" "$root/eval-out/table1" "$root/docs" "$(( $(date +%s) - start ))"
fi
