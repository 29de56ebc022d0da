#!/usr/bin/env bash
# Reproduces docs/RESULTS.md: renders the evaluation datasets from the CMU motion capture in
# ../shared/data (mocap-synth: default rig and noise, 60 fps like HumanEva-I), runs
# configs/eval/table1.toml (the paper's protocol) and configs/eval/velocity.toml (a variant)
# with mocap-eval, fits the real bodytrack frame with each tracker, tracks the real Pose2Sim
# videos (scripts/real_footage.sh), and writes the reports into eval-out/. With --publish it also writes docs/RESULTS.md and its pictures in docs/results/.
#
#   bash scripts/table1.sh [--publish | --publish-only]   (--publish-only: the report from eval-out/ as it is)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${MOCAP_SHARED_DATA:-$root/../shared/data}"
cmu="$shared/mocap/cmu"
bodytrack="$shared/bodytrack-sequenceB/sequenceB_1"
bin="$root/build/bin"
out="$root/eval-out"
[ -x "$bin/mocap-eval" ] || cmake --workflow --preset release
[ -f "$cmu/02_01.bvh" ] || { echo "table1.sh: $cmu/02_01.bvh not found (the shared data folder)" >&2; exit 1; }
mkdir -p "$root/eval-data" "$out"
if [ "${1:-}" = "--publish-only" ]; then
  # docs/RESULTS.md again from what eval-out/ holds (after a change to this script's report).
  [ -f "$out/seconds.txt" ] || { echo "table1.sh: no earlier run in $out (run it with --publish)" >&2; exit 1; }
  seconds=$(cat "$out/seconds.txt")
else
start=$(date +%s)

# CMU's headers say 30 fps; both clips were captured at 120 Hz (their PROVENANCE.md).
"$bin/mocap-synth" --bvh "$cmu/02_01.bvh" --bvh-fps 120 --fps 60 --seed 1 --out "$root/eval-data/walk-02_01" --force --quiet \
  | tee "$out/synth-02_01.txt"
"$bin/mocap-synth" --bvh "$cmu/49_04.bvh" --bvh-fps 120 --fps 60 --seed 2 --out "$root/eval-data/run-49_04" --force --quiet \
  | tee "$out/synth-49_04.txt"
# The other CMU motions (walks of two more people, a run), for the suites of every motion.
"$bin/mocap-synth" --bvh "$cmu/07_01.bvh" --bvh-fps 120 --fps 60 --seed 3 --out "$root/eval-data/walk-07_01" --force --quiet \
  | tee "$out/synth-07_01.txt"
"$bin/mocap-synth" --bvh "$cmu/35_01.bvh" --bvh-fps 120 --fps 60 --seed 4 --out "$root/eval-data/walk-35_01" --force --quiet \
  | tee "$out/synth-35_01.txt"
"$bin/mocap-synth" --bvh "$cmu/09_01.bvh" --bvh-fps 120 --fps 60 --seed 5 --out "$root/eval-data/run-09_01" --force --quiet \
  | tee "$out/synth-09_01.txt"
"$bin/mocap-eval" "$root/configs/eval/table1.toml" --out "$out/table1"
"$bin/mocap-eval" "$root/configs/eval/velocity.toml" --out "$out/velocity"
"$bin/mocap-eval" "$root/configs/eval/alpha-sweep.toml" --out "$out/alpha-sweep"
"$bin/mocap-eval" "$root/configs/eval/motions.toml" --out "$out/motions"
"$bin/mocap-eval" "$root/configs/eval/limb-search.toml" --out "$out/limb-search"
"$bin/mocap-eval" "$root/configs/eval/limb-search-distal.toml" --out "$out/limb-search-distal"
"$bin/mocap-eval" "$root/configs/eval/motion-models.toml" --out "$out/motion-models"
"$bin/mocap-eval" "$root/configs/eval/calibration.toml" --out "$out/calibration"
"$bin/mocap-eval" "$root/configs/eval/subject.toml" --out "$out/subject"
"$bin/mocap-eval" "$root/configs/eval/budget.toml" --out "$out/budget"
"$bin/mocap-eval" "$root/configs/eval/coarse-to-fine.toml" --out "$out/coarse-to-fine"
"$bin/mocap-eval" "$root/configs/eval/likelihood.toml" --out "$out/likelihood"
"$bin/mocap-eval" "$root/configs/eval/refine.toml" --out "$out/refine"

# The real frame: automatic initialisation and a 40-step fit with each tracker.
for f in spf apf hsapf; do
  sed "s/^type = .*/type = \"$f\"/" "$root/configs/bodytrack/fit.toml" > "$out/bodytrack-$f.toml"
  "$bin/mocap-run" --config "$out/bodytrack-$f.toml" --dataset "$bodytrack" --out "$out/bodytrack/$f" > "$out/bodytrack-$f.log" 2>&1
done
# Real footage: the Pose2Sim videos, imported and tracked (its pictures are copied on --publish).
bash "$root/scripts/real_footage.sh"
seconds=$(( $(date +%s) - start ))
echo "$seconds" > "$out/seconds.txt"
echo "table1.sh: $seconds s in all"
[ "${1:-}" = "--publish" ] || exit 0

# The same suite over MPI with 1 and 2 ranks: the wall times, and the results equal the local run's.
mpi=()
if command -v mpirun > /dev/null; then
  mpi=(mpirun --oversubscribe)
  [ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
  for np in 1 2; do
    t0=$(date +%s.%N)
    "${mpi[@]}" -np $np "$bin/mocap-eval" "$root/configs/eval/table1.toml" --out "$out/table1-np$np" --quiet > /dev/null
    echo "$np $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN {print b - a}')" >> "$out/mpi-times.txt.tmp"
  done
  mv "$out/mpi-times.txt.tmp" "$out/mpi-times.txt"
fi
fi

# docs/RESULTS.md: written from the outputs above, never by hand (the discussion excepted,
# which is docs/results-discussion.md).
docs="$root/docs"
pics="$docs/results"
rm -rf "$pics" && mkdir -p "$pics"
for suite in table1 velocity motions; do
  for p in "$out/$suite"/*.png; do cp "$p" "$pics/${suite}_$(basename "$p")"; done
done
for p in "$out/alpha-sweep"/sweep_*.png; do cp "$p" "$pics/$(basename "$p")"; done
for p in "$out/budget"/sweep_*.png; do cp "$p" "$pics/budget_$(basename "$p")"; done
for m in walk-02-01 run-and-leap-49-04; do cp "$out/refine/error_$m.png" "$pics/refine_error_$m.png"; done
for c in 1 2 3 4; do cp "$out/bodytrack/hsapf/overlays/00000_CAM$c.png" "$pics/bodytrack_hsapf_CAM$c.png"; done
for f in 00000 00050; do
  for c in 1 2 3 4; do cp "$out/pose2sim/run/overlays/${f}_cam0$c.png" "$pics/pose2sim_${f}_cam0$c.png"; done
done
cp "$out/pose2sim/run/trajectory.png" "$pics/pose2sim_trajectory.png"
iou() { grep -o "\"$2\": [0-9.]*" "$out/bodytrack/$1/metrics.json" | head -1 | awk '{print $2}'; }
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
mem=$(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo)
{
  echo "# Results"
  echo
  echo "Written by \`bash scripts/table1.sh --publish\` on $(date -u +%Y-%m-%d) from commit \`$(git -C "$root" rev-parse --short HEAD)\`:"
  echo "$(nproc) cores ($cpu), $mem, Debian $(cat /etc/debian_version 2>/dev/null || echo '?'). The whole script took $seconds s."
  echo "Every table and picture below comes from that run; the discussion at the end is ours."
  echo
  echo "Commands (all in \`scripts/table1.sh\`):"
  echo
  echo '```sh'
  echo "build/bin/mocap-synth --bvh ../shared/data/mocap/cmu/02_01.bvh --bvh-fps 120 --fps 60 --seed 1 --out eval-data/walk-02_01"
  echo "build/bin/mocap-synth --bvh ../shared/data/mocap/cmu/49_04.bvh --bvh-fps 120 --fps 60 --seed 2 --out eval-data/run-49_04"
  echo "build/bin/mocap-eval configs/eval/table1.toml --out eval-out/table1"
  echo "build/bin/mocap-eval configs/eval/velocity.toml --out eval-out/velocity"
  echo "build/bin/mocap-eval configs/eval/alpha-sweep.toml --out eval-out/alpha-sweep"
  echo "build/bin/mocap-eval configs/eval/motions.toml --out eval-out/motions            # every motion, the defaults"
  echo "build/bin/mocap-eval configs/eval/limb-search.toml --out eval-out/limb-search    # the same without the limb search"
  echo "build/bin/mocap-eval configs/eval/limb-search-distal.toml --out eval-out/limb-search-distal  # with its distal pairs"
  echo "build/bin/mocap-eval configs/eval/motion-models.toml --out eval-out/motion-models   # the motion models side by side"
  echo "build/bin/mocap-eval configs/eval/calibration.toml --out eval-out/calibration        # every motion, without subject calibration"
  echo "build/bin/mocap-eval configs/eval/subject.toml --out eval-out/subject                # calibration against the true body"
  echo "build/bin/mocap-eval configs/eval/budget.toml --out eval-out/budget                  # accuracy against budget"
  echo "build/bin/mocap-eval configs/eval/coarse-to-fine.toml --out eval-out/coarse-to-fine  # coarse-to-fine scoring"
  echo "build/bin/mocap-eval configs/eval/likelihood.toml --out eval-out/likelihood          # eq. 8 against bidirectional"
  echo "build/bin/mocap-eval configs/eval/refine.toml --out eval-out/refine                  # silhouette refinement"
  echo "mpirun -np 2 build/bin/mocap-eval configs/eval/table1.toml --out eval-out/table1-np2"
  echo "build/bin/mocap-run --config configs/bodytrack/fit.toml --dataset ../shared/data/bodytrack-sequenceB/sequenceB_1   # type = spf | apf | hsapf"
  echo '```'
  echo
  echo "The datasets (mocap-synth's summaries):"
  echo
  echo '```'
  cat "$out/synth-02_01.txt" "$out/synth-49_04.txt" "$out/synth-07_01.txt" "$out/synth-35_01.txt" "$out/synth-09_01.txt" \
    | sed "s|$root/||g"  # no machine paths in the docs
  echo '```'
  echo
  echo "## Table 1: the paper's protocol"
  echo
  sed -e '1d' -e 's/^## /### /' -e 's/](\([^)]*\.png\))/](results\/table1_\1)/' "$out/table1/results.md"
  echo
  echo "## A variant: the root's position predicted from its last displacement"
  echo
  sed -e '1d' -e 's/^## /### /' -e 's/](\([^)]*\.png\))/](results\/velocity_\1)/' "$out/velocity/results.md"
  echo
  echo "## Every motion with the default settings"
  echo
  echo "The shipped defaults (\`configs/eval/motions.toml\`, the paper's budgets, HS-APF's split as {200, 400, 400}): the damped constant-velocity"
  echo "motion model, the twist prior and the limb search (docs/trackers.md), the bidirectional likelihood (docs/likelihood.md)"
  echo "and subject calibration (docs/calibration.md), on every CMU motion in \`../shared/data\`. Each dataset's body is its"
  echo "subject's, fitted to the BVH by mocap-synth; calibration fits its shapes to the first 30 frames' masks before tracking."
  echo
  sed -e '1,/^## /{/^## /!d}' -e 's/^## /### /' -e 's/](\([^)]*\.png\))/](results\/motions_\1)/' "$out/motions/results.md"
  echo
  echo "Summary, HS-APF:"
  echo
  echo "| motion | μ (mm) | μθ (deg) | worst frame (mm) | frames over 200 mm |"
  echo "|---|---|---|---|---|"
  awk '/^## /{ds=substr($0,4)} /^\| HS-APF \|/{split($0,a,"|"); mu[ds]=a[3]; mt[ds]=a[5]} /^\| worst frame \(mm\)/{split($0,a,"|"); w[ds]=a[5]} /^\| frames over 200 mm/{split($0,a,"|"); print "| " ds " |" mu[ds] "|" mt[ds] "|" w[ds] "|" a[5] "|"}' "$out/motions/results.md"
  echo
  echo "## The limb search"
  echo
  echo "\`[filter] limb_search = 1\` (the default since session 10, docs/trackers.md): after each frame, every"
  echo "shoulder and hip tries its flexion and abduction on a 7 x 7 grid over half their range around the"
  echo "estimate (197 evaluations a frame on top of the paper's 1000), and the best limb that scores better"
  echo "by 0.01 moves there. The defaults (the suite above) against the same without it"
  echo "(\`configs/eval/limb-search.toml\`), 5 seeds, μ in mm / μθ in degrees:"
  echo
  awk -F'|' 'FNR==1{file++} /^## /{ds=substr($0,4); next} /^\| (SPF|APF|HS-APF) \|/{gsub(/ /,"",$2); v[file "|" ds "|" $2]=$3 "/" $5; if (!(ds in seen)) {seen[ds]=1; order[++n]=ds}}
    /^\| worst frame \(mm\)/{w[file "|" ds]=$3 "/" $4 "/" $5} /^\| frames over 200 mm/{o[file "|" ds]=$3 "/" $4 "/" $5}
    END {print "| motion | SPF without | SPF | APF without | APF | HS-APF without | HS-APF | frames over 200 mm (SPF/APF/HS-APF) without, with |"; print "|---|---|---|---|---|---|---|---|";
         for (i=1;i<=n;i++) {d=order[i]; printf "| %s |", d; split("SPF APF HS-APF", t, " "); for (j=1;j<=3;j++) printf " %s | %s |", v["1|" d "|" t[j]], v["2|" d "|" t[j]]; printf " %s; %s |\n", o["1|" d], o["2|" d]}}' \
    "$out/limb-search/results.md" "$out/motions/results.md" | sed 's/ ± [0-9.]*//g; s/  */ /g'
  echo
  echo "### The distal pairs (\`limb_search_distal\`, off by default)"
  echo
  echo "With \`limb_search_distal = true\` the search also tries each shoulder's and hip's flexion with its"
  echo "elbow or knee, on a 7 x 7 grid over 0.3 of their ranges (393 evaluations a frame instead of 197)."
  echo "The defaults against the same with the distal pairs (\`configs/eval/limb-search-distal.toml\`),"
  echo "5 seeds, μ in mm / μθ in degrees:"
  echo
  awk -F'|' 'FNR==1{file++} /^## /{ds=substr($0,4); next} /^\| (SPF|APF|HS-APF) \|/{gsub(/ /,"",$2); v[file "|" ds "|" $2]=$3 "/" $5; if (!(ds in seen)) {seen[ds]=1; order[++n]=ds}}
    /^\| frames over 200 mm/{o[file "|" ds]=$3 "/" $4 "/" $5}
    END {print "| motion | SPF | SPF distal | APF | APF distal | HS-APF | HS-APF distal | frames over 200 mm (SPF/APF/HS-APF), distal |"; print "|---|---|---|---|---|---|---|---|";
         for (i=1;i<=n;i++) {d=order[i]; printf "| %s |", d; split("SPF APF HS-APF", t, " "); for (j=1;j<=3;j++) printf " %s | %s |", v["1|" d "|" t[j]], v["2|" d "|" t[j]]; printf " %s; %s |\n", o["1|" d], o["2|" d]}}' \
    "$out/motions/results.md" "$out/limb-search-distal/results.md" | sed 's/ ± [0-9.]*//g; s/  */ /g'
  echo
  echo "## Eq. 8 against the bidirectional likelihood"
  echo
  echo "\`configs/eval/likelihood.toml\`: each tracker with the shipped defaults and the paper's eq. 8 alone"
  echo "(\`[likelihood] mode = \"eq8\"\`) or with the bidirectional term (\`\"bidirectional\"\`, the default since"
  echo "session 9; docs/likelihood.md), 5 seeds. μ in mm, μθ in degrees, frames per second of tracking alone:"
  echo
  awk -F'|' '/^## /{ds=substr($0,4); next} /^\| [A-Z]/ && !/→/ && $3 ~ /±/ {
      t=$2; gsub(/^ +| +$/, "", t); c=-1; if (t ~ /, bidirectional$/) {c=1; sub(/, bidirectional$/, "", t)} else if (t ~ /, eq\. 8$/) {c=0; sub(/, eq\. 8$/, "", t)}
      if (c < 0) next
      mu[ds "|" t "|" c]=$3; th[ds "|" t "|" c]=$5; fps[ds "|" t "|" c]=$7
      if (!((ds "|" t) in seen)) {seen[ds "|" t]=1; order[++n]=ds "|" t} }
    END {print "| motion | tracker | μ eq. 8 | μ bidirectional | μθ eq. 8 | μθ bidirectional | frames/s eq. 8 | frames/s bidirectional |"
         print "|---|---|---|---|---|---|---|---|"
         for (i=1;i<=n;i++) {k=order[i]; split(k, p, "|"); if (!((k "|1") in mu) || !((k "|0") in mu)) continue
           printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", p[1], p[2], mu[k "|0"], mu[k "|1"], th[k "|0"], th[k "|1"], fps[k "|0"], fps[k "|1"]}}' \
    "$out/likelihood/results.md" | sed 's/  */ /g'
  echo
  echo "## The motion models side by side"
  echo
  echo "\`configs/eval/motion-models.toml\`, 3 seeds: each tracker with eq. 3's random walk (the paper's), the"
  echo "root's velocity alone and the default (\`velocity\`), each with the twist prior (\`twist_reversion = 0.2\`),"
  echo "and the default without it. The paper's own protocol (neither) is Table 1 above. μ in mm / μθ in degrees:"
  echo
  awk -F'|' '/^## /{ds=substr($0,4); next} /^\| (SPF|APF|HS-APF) [a-z]/ && !/→/{v[$2 "|" ds]=$3 "/" $5; if (!(($2) in seen)) {seen[$2]=1; order[++n]=$2}; if (!(ds in dseen)) {dseen[ds]=1; dorder[++m]=ds}}
    END {printf "| tracker |"; for (j=1;j<=m;j++) printf " %s |", dorder[j]; printf "\n|---|"; for (j=1;j<=m;j++) printf "---|"; printf "\n";
         for (i=1;i<=n;i++) {printf "|%s|", order[i]; for (j=1;j<=m;j++) printf " %s |", v[order[i] "|" dorder[j]]; printf "\n"}}' "$out/motion-models/results.md" | sed 's/ ± [0-9.]*//g'
  echo
  echo "## Subject calibration"
  echo
  echo "\`[body] calibrate = true\` (the default since session 11, docs/calibration.md): each run first tracks 30 frames, fits the shapes"
  echo "to their masks, three rounds, then tracks the sequence with the fitted body. On walk 02_01"
  echo "(\`configs/eval/subject.toml\`, 5 seeds), against the dataset's retargeted body as it is and the"
  echo "subject's true body (\`subject.toml\`, which rendered the data):"
  echo
  sed -n '/^| tracker |/,/^$/p' "$out/subject/results.md" | cut -d'|' -f1-6 | sed '/^$/!s/ *$/ |/'
  echo
  echo "Every motion, 5 seeds, μ in mm / μθ in degrees: the defaults without calibration"
  echo "(\`configs/eval/calibration.toml\`) against the defaults (the suite above, calibrated):"
  echo
  awk -F'|' 'FNR==1{file++} /^## /{ds=substr($0,4); next} /^\| (SPF|APF|HS-APF) \|/{gsub(/ /,"",$2); v[file "|" ds "|" $2]=$3 "/" $5; if (!(ds in seen)) {seen[ds]=1; order[++n]=ds}}
    END {print "| motion | SPF | SPF calibrated | APF | APF calibrated | HS-APF | HS-APF calibrated |"; print "|---|---|---|---|---|---|---|";
         for (i=1;i<=n;i++) {d=order[i]; printf "| %s |", d; split("SPF APF HS-APF", t, " "); for (j=1;j<=3;j++) printf " %s | %s |", v["1|" d "|" t[j]], v["2|" d "|" t[j]]; printf "\n"}}' \
    "$out/calibration/results.md" "$out/motions/results.md" | sed 's/ ± [0-9.]*//g'
  echo
  echo "## Accuracy against budget"
  echo
  echo "\`configs/eval/budget.toml\`: each tracker with its defaults at 1000 to 20,000 likelihood evaluations a"
  echo "frame (\`[filter] budget\`), 3 seeds, one thread per run. Frames per second are the tracking alone and"
  echo "the whole run (carving and outputs included) on one thread."
  echo
  sed -e '1,/^## /{/^## /!d}' "$out/budget/results.md" | sed -n '/^## /p; /with `filter.budget` swept/,/^$/p; /^| filter.budget/,/^$/p; /!\[sweep\]/p' \
    | sed -e 's/^## \(.*\)/### \1\n/' -e 's/](\(sweep_[^)]*\.png\))/](results\/budget_\1)\n/' | uniq
  echo
  echo "## Silhouette refinement"
  echo
  bash "$root/scripts/refine_section.sh" "$out/refine/results.md"
  echo
  echo "## Coarse-to-fine scoring"
  echo
  echo "\`[likelihood] coarse_to_fine = true\` (docs/likelihood.md): APF and HS-APF score every layer but a"
  echo "frame's last on the frame's grid coarsened to 4 cm. \`configs/eval/coarse-to-fine.toml\`, 5 seeds, one"
  echo "thread per run, each tracker with and without, with the shipped defaults and with Table 1's settings"
  echo "(the eq. 3 random walk). μ in mm, μθ in degrees, frames per second of tracking alone:"
  echo
  awk -F'|' '/^## /{ds=substr($0,4); next} /^\| [A-Z]/ && !/→/ && $3 ~ /±/ {
      t=$2; gsub(/^ +| +$/, "", t); c=0; if (t ~ /, coarse-to-fine$/) {c=1; sub(/, coarse-to-fine$/, "", t)}
      mu[ds "|" t "|" c]=$3; th[ds "|" t "|" c]=$5; fps[ds "|" t "|" c]=$7
      if (!((ds "|" t) in seen)) {seen[ds "|" t]=1; order[++n]=ds "|" t} }
    END {print "| motion | tracker | μ | μ coarse-to-fine | μθ | μθ coarse-to-fine | frames/s | frames/s coarse-to-fine |"
         print "|---|---|---|---|---|---|---|---|"
         for (i=1;i<=n;i++) {k=order[i]; split(k, p, "|"); if (!((k "|1") in mu)) continue
           printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", p[1], p[2], mu[k "|0"], mu[k "|1"], th[k "|0"], th[k "|1"], fps[k "|0"], fps[k "|1"]}}' \
    "$out/coarse-to-fine/results.md" | sed 's/  */ /g'
  echo
  echo "## HS-APF's alpha swept (eq. 6)"
  echo
  sed -n '/with `filter.alpha` swept/,$p' "$out/alpha-sweep/results.md" | sed 's/](\(sweep_[^)]*\.png\))/](results\/\1)/'
  echo
  if [ -f "$out/mpi-times.txt" ]; then
    echo "## The suite over MPI"
    echo
    t1=$(awk '$1 == 1 {print $2}' "$out/mpi-times.txt"); t2=$(awk '$1 == 2 {print $2}' "$out/mpi-times.txt")
    echo "\`mpirun -np N build/bin/mocap-eval configs/eval/table1.toml\` on this machine: $(printf '%.0f' "$t1") s with 1 rank,"
    echo "$(printf '%.0f' "$t2") s with 2 ranks ($(awk -v a="$t1" -v b="$t2" 'BEGIN {printf "%.2f", a / b}') times faster). Both wrote a \`results.json\`"
    if cmp -s "$out/table1-np1/results.json" "$out/table1/results.json" && cmp -s "$out/table1-np2/results.json" "$out/table1/results.json"; then
      echo "identical, byte for byte, to the local run's."
    else
      echo "that DIFFERS from the local run's (a bug: see eval-out/)."
    fi
    echo
  fi
  echo "## The real frame: PARSEC bodytrack sequenceB_1"
  echo
  echo "Automatic initialisation, subject calibration (the default: its rounds of 40 steps on the one frame), then 40 filter steps on the one frame (bidirectional likelihood),"
  echo "with the default body given the sequence's proportions (docs/dataset-format.md). IoU between"
  echo "the fitted model's silhouette and the real mask of each camera:"
  echo
  echo "| tracker | CAM1 | CAM2 | CAM3 | CAM4 | mean |"
  echo "|---|---|---|---|---|---|"
  for f in spf apf hsapf; do
    echo "| $f | $(iou $f CAM1) | $(iou $f CAM2) | $(iou $f CAM3) | $(iou $f CAM4) | $(iou $f mean_silhouette_iou) |"
  done
  echo
  echo "HS-APF's fit (the model's outline in green, its skeleton in yellow):"
  echo
  for c in 1 2 3 4; do echo "![CAM$c](results/bodytrack_hsapf_CAM$c.png)"; done
  echo
  cat "$out/pose2sim/section.md"
  cat "$docs/results-discussion.md"
} > "$docs/RESULTS.md.tmp"
mv "$docs/RESULTS.md.tmp" "$docs/RESULTS.md"
echo "table1.sh: wrote $docs/RESULTS.md"
