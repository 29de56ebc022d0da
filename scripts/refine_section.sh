#!/usr/bin/env bash
# The "Silhouette refinement" part of docs/RESULTS.md from mocap-eval's report of
# configs/eval/refine.toml (scripts/table1.sh calls it):
#
#   bash scripts/refine_section.sh eval-out/refine/results.md
set -euo pipefail
md="${1:?usage: refine_section.sh eval-out/refine/results.md}"
[ -f "$md" ] || { echo "refine_section.sh: $md not found (run configs/eval/refine.toml with mocap-eval)" >&2; exit 1; }
echo "\`[refine] pose = true\` (docs/trackers.md, \"Silhouette refinement\"): after each frame's filter step the"
echo "estimate is fitted to that frame's masks by a pattern search over the DoFs, and the filter goes on from"
echo "there (\`feedback\`, the default; \"no feedback\" only reports the refined pose). HS-APF at the paper's"
echo "budget with its defaults, every CMU motion, \`configs/eval/refine.toml\`, 3 seeds, one thread per run."
echo "μ and σ in mm, μθ in degrees (mean ± standard deviation over the seeds), frames per second of"
echo "tracking (the refinement included) and of the whole run:"
echo
awk -F'|' '/^## /{ds=substr($0,4); next}
  /^\| [A-Z]/ && !/→/ && $3 ~ /±/ {
    if (!header) {print "| motion | tracker | μ | σ | μθ | frames/s tracking | frames/s whole run |"; print "|---|---|---|---|---|---|---|"; header=1}
    t=$2; gsub(/^ +| +$/, "", t)
    printf "| %s | %s | %s | %s | %s | %s | %s |\n", ds, t, $3, $4, $5, $7, $8 }' "$md" | sed 's/  */ /g'
echo
echo "Each tracker's mean joint error per frame (mean over the seeds), on the walk 02_01 and the run and leap 49_04:"
echo
echo "![walk 02_01](results/refine_error_walk-02-01.png)"
echo "![run and leap 49_04](results/refine_error_run-and-leap-49-04.png)"
