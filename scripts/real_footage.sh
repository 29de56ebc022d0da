#!/usr/bin/env bash
# Real footage end to end: the Pose2Sim demo (4 real videos, a Qualisys calibration, no
# background plates) through mocap-import, then mocap-run with HS-APF on all 100 frames. Writes
# eval-out/pose2sim/ (the dataset, the run, section.md: the "real footage" part of
# docs/RESULTS.md, which scripts/table1.sh --publish puts in with the pictures).
#
#   bash scripts/real_footage.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${MOCAP_SHARED_DATA:-$root/../shared/data}"
p2s="$shared/mocap/pose2sim"
bin="$root/build/bin"
out="$root/eval-out/pose2sim"
[ -x "$bin/mocap-run" ] || cmake --workflow --preset release
[ -f "$p2s/Calib.qca.txt" ] || { echo "real_footage.sh: $p2s/Calib.qca.txt not found (the shared data folder)" >&2; exit 1; }
mkdir -p "$out"
"$bin/mocap-import" --calib "$p2s/Calib.qca.txt" --video "$p2s"/cam01.mp4 "$p2s"/cam02.mp4 "$p2s"/cam03.mp4 "$p2s"/cam04.mp4 \
  --out "$out/dataset" --force > "$out/import.txt" 2>&1
rm -rf "$out/run"
# The default likelihood (bidirectional), the subject calibration also fits the exponents (a real
# torso is box-like, not an ellipsoid), and each frame's estimate is fitted to the masks
# (docs/RESULTS.md "Real footage" has the variants).
"$bin/mocap-run" --dataset "$out/dataset" --filter hsapf --set carve.tolerance=1 --set body.calibrate_exponents=true \
  --set refine.pose=true \
  --set output.overlay_every=10 --set output.overlay_scale=0.25 --out "$out/run" > "$out/run.log" 2>&1
m="$out/run/metrics.json"
num() { grep -o "\"$1\": [-0-9.e]*" "$m" | head -1 | awk '{print $2}'; }
per_camera() {  # the per-camera values of a {"cam01": v, ...} block
  sed -n "/\"$1\": {/,/}/p" "$m" | grep -o '"cam0[1-4]": [0-9.]*' | awk '{print $2}' | paste -sd'|' | sed 's/|/ | /g'
}
frames=$(num frames)
decode=$(sed -n '/"seconds": {/,/}/p' "$m" | grep -o '"decode": [0-9.]*' | awk '{print $2}')
fps=$(num fps_whole_run)
# The subject calibration (the default) runs before the first frame; its seconds are apart.
calib=$(sed -n '/"calibration": {/,/}/p' "$m" | grep -o '"seconds": [0-9.]*' | awk '{print $2}')
# So does the refinement of the clip backgrounds ([segmentation] refine, the default).
refine=$(sed -n '/"clip_backgrounds": {/,/"filled"/p' "$m" | grep -o '"seconds": [0-9.]*' | awk '{print $2}')
# And the silhouette refinement of each frame's estimate ([refine] pose), part of the frame loop.
pose_refine=$(sed -n '/"pose_refine": {/,/}/p' "$m" | grep -o '"seconds": [0-9.]*' | awk '{print $2}')
iou_before=$(sed -n '/"pose_refine": {/,/}/p' "$m" | grep -o '"mean_iou_before": [0-9.]*' | awk '{print $2}')
iou_after=$(sed -n '/"pose_refine": {/,/}/p' "$m" | grep -o '"mean_iou_after": [0-9.]*' | awk '{print $2}')
filled=$(sed -n '/"clip_backgrounds": {/,/}/p' "$m" | sed -n '/"filled": {/,/}/p' | grep -o '"cam0[1-4]": [0-9.]*' |
  awk '{printf "%s%.1f%%", (NR > 1 ? ", " : ""), 100 * $2}')
{
  echo "## Real footage: the Pose2Sim demo"
  echo
  echo "Four real videos (1080x1920 and 1088x1920, 60 fps, H.264 and VP9) of a person balancing on one"
  echo "leg on a treadmill, with their Qualisys calibration and no background plates"
  echo "(\`../shared/data/mocap/pose2sim\`, its PROVENANCE.md). Nothing is written by hand:"
  echo
  echo '```sh'
  echo "P=../shared/data/mocap/pose2sim"
  echo "build/bin/mocap-import --calib \$P/Calib.qca.txt --video \$P/cam01.mp4 \$P/cam02.mp4 \$P/cam03.mp4 \$P/cam04.mp4 --out pose2sim"
  echo "build/bin/mocap-run --dataset pose2sim --filter hsapf --set carve.tolerance=1 --set body.calibrate_exponents=true --set refine.pose=true --set output.overlay_every=10 --set output.overlay_scale=0.25"
  echo '```'
  echo
  echo "What mocap-import found:"
  echo
  echo '```'
  sed "s|$root/||g; s|$shared|../shared/data|g" "$out/import.txt"
  echo '```'
  echo
  echo "Each camera is segmented against the per-channel median of 50 frames of its own clip, then"
  echo "against a background estimated again with the tracked person left out (\`[segmentation] refine\`,"
  echo "one pass, docs/carving.md): the median over the frames where the calibrated model's silhouette"
  echo "and the mask, widened by 38 pixels, leave the pixel free, of the largest group of them that"
  echo "agrees within 12 levels. A pixel with less than 30% of the frames there is taken from the frames"
  echo "the unwidened silhouette and mask leave free, if 70% agree; the rest ($filled of the cameras'"
  echo "images) is filled from the background around it. On every 10th frame, metrics.json compares"
  echo "each camera's mask with the tracked model's silhouette and with the carved hull's reprojection:"
  echo
  echo "| IoU with the masks | cam01 | cam02 | cam03 | cam04 | mean |"
  echo "|---|---|---|---|---|---|"
  echo "| tracked model | $(per_camera silhouette_iou) | $(num mean_silhouette_iou) |"
  echo "| carved hull | $(per_camera hull_iou) | $(num mean_hull_iou) |"
  echo
  awk -v n="$frames" -v d="$decode" -v f="$fps" -v c="${calib:-0}" -v r="${refine:-0}" -v p="${pose_refine:-0}" 'BEGIN {
    t = n / f;
    printf "Speed: %d frames in %.1f s, %.2f frames/s with decoding; decoding the 4 x %d frames took %.1f s, so %.2f frames/s without it.", n, t, f, n, d, n / (t - d)
    if (p > 0) printf " Fitting each frame'"'"'s estimate to the masks took %.1f s of the %.1f s (%.2f s a frame).", p, t, p / n
    if (c > 0) printf " Before them, the subject calibration (30 frames tracked three times, the shapes and their exponents fitted to their masks; run twice, before and after the refinement) took %.1f s", c
    if (r > 0) printf ", and refining the backgrounds (the clip tracked once, the model drawn into 50 frames of each camera) %.1f s", r
    if (c > 0 || r > 0) printf "."
    printf "\n" }'
  echo
  echo "With the plain median the model's IoU was 0.308 and the hull's 0.381 (session 11), with session"
  echo "12's refinement (20 pixels, 3 free frames of 25, the median of them all) 0.388 and 0.401. The"
  echo "clip's median holds whatever she keeps still for most of the 1.7 s: her standing leg was missing"
  echo "from the masks, and where she leans away from where she stands most of the time, the median's"
  echo "copy of her showed as a second, ghost figure. Session 12's refinement left her torso in the"
  echo "background wherever the model had missed her in a few of the frames it took the median of; the"
  echo "wider exclusion and the agreeing group take the room instead (docs/carving.md has the variants"
  echo "on this clip and on a rendered one). A second pass does not help (0.503 and 0.495 against one"
  echo "pass's 0.521 and 0.533, seeds 1 and 2, frames 0 and 50), so one pass stays the default."
  echo
  echo "Session 14 took the model's IoU from 0.525 to about 0.6 with three changes, each measured on"
  echo "every 10th frame as above, on five seeds:"
  echo
  echo "- Enclosed holes in a mask up to 50,000 pixels (\`fill_holes\`, 2.4% of a 1080x1920 image; 2,000"
  echo "  before) are her too: where she has the room's colour, her torso was a hole that the model could"
  echo "  only overlap."
  echo "- The default likelihood, no longer eq. 8 alone. With \`tolerance = 1\` the hull is about ten"
  echo "  times her volume (88,269 voxels of 2 cm at frame 50), so eq. 8 cannot tell where in it a limb"
  echo "  is; the bidirectional term asks the body to explain the foreground near it."
  echo "- \`[body] calibrate_exponents\`: the subject calibration also fits each part's exponents (her"
  echo "  torso is box-like). It makes the calibration slower (97 s here, against 26 s) and the body slower to"
  echo "  score, which is why it is not the default."
  echo
  echo "| settings | seed 1 | seed 2 | seed 3 | seed 4 | seed 5 | mean |"
  echo "|---|---|---|---|---|---|---|"
  echo "| session 13 (2,000-pixel holes, eq. 8) | 0.525 | 0.522 | 0.515 | | | |"
  echo "| 50,000-pixel holes, eq. 8 | 0.562 | 0.559 | 0.561 | 0.560 | 0.563 | 0.561 |"
  echo "| the same, bidirectional | 0.562 | 0.575 | 0.590 | 0.582 | 0.601 | 0.582 |"
  echo "| the same, and the exponents fitted (session 14's command) | 0.590 | 0.605 | 0.604 | 0.615 | 0.616 | 0.606 |"
  echo "| eq. 8 and the exponents fitted | 0.590 | 0.614 | | | | |"
  echo "| this command, \`[filter] budget = 2400\` | 0.610 | 0.603 | 0.592 | | | |"
  echo
  echo "Also tried, with the 50,000-pixel holes: \`tolerance = 0\` (0.572 and 0.562, seeds 1 and 2,"
  echo "eq. 8; 0.544 and 0.570 bidirectional: the strict hull loses a leg where one mask is thin), 20,000"
  echo "pixels (0.536, 0.546, 0.563), a larger volume than mocap-import's (0.55 to 0.56 with one side moved"
  echo "out; with all four it takes in the other person and the clutter, 0.03), 60 calibration frames"
  echo "(0.493, 0.536). Where the model and the masks still disagree: the tracker loses her raised leg"
  echo "and arm on some frames from about 40 to 70, her thin limbs (an arm a few pixels off costs much of"
  echo "its IoU), and the holes a mask keeps at its edge where she has the colour of the room behind her."
  echo
  echo "Session 15 added \`[refine] pose\` (docs/trackers.md, \"Silhouette refinement\"): after each frame's"
  echo "filter step, a pattern search over the DoFs moves the estimate to where the body's silhouettes match"
  echo "the four masks best, and the filter goes on from there (its particles moved with it). It runs in the"
  echo "calibration's and the background refinement's tracking too, so the shapes and the backgrounds are"
  echo "fitted to better poses. The hull at \`tolerance = 1\` cannot say where her limbs are; the masks can."
  echo "Model IoU, every 10th frame as above:"
  echo
  echo "| settings | seed 1 | seed 2 | seed 3 | seed 4 | seed 5 | mean |"
  echo "|---|---|---|---|---|---|---|"
  echo "| session 14's command | 0.590 | 0.605 | 0.604 | 0.615 | 0.616 | 0.606 |"
  echo "| refined, the refined pose only reported (\`feedback = false\`) | 0.687 | 0.676 | | | | |"
  echo "| refined, the filter restarted from it (\`reset()\`, tried) | 0.678 | | | | | |"
  echo "| **refined, the particles moved with it (this command)** | **0.694** | **0.684** | **0.667** | **0.701** | **0.654** | **0.680** |"
  echo
  echo "The refinement's own figures for this run (metrics.json's \`pose_refine\`): the IoU at its reduced size"
  echo "goes from $iou_before after the filter's step to $iou_after, a frame on average. What is left: the first"
  echo "frame (0.61, the initialisation), her thin forearms (a few reduced pixels across), and the holes a"
  echo "mask keeps at its edge where she has the room's colour."
  echo
  echo "The tracked skeleton (yellow) and the model's outline (green) at frames 0 and 50:"
  echo
  for f in 00000 00050; do
    echo "$(for c in 1 2 3 4; do printf '![cam0%s frame %s](results/pose2sim_%s_cam0%s.png) ' "$c" "$((10#$f))" "$f" "$c"; done)"
    echo
  done
  awk -F, 'NR > 1 {for (k = 2; k <= 4; ++k) {if (NR == 2 || $k < lo[k]) lo[k] = $k; if (NR == 2 || $k > hi[k]) hi[k] = $k}}
    END {printf "The root'"'"'s trajectory (`trajectory.png`). She balances in one place on the treadmill; the estimated\n"
         printf "pelvis spans %.2f m in x, %.2f m in y and %.2f m in z, inside the volume (orange); with session 12'"'"'s\n",
                (hi[2] - lo[2]) / 1000, (hi[3] - lo[3]) / 1000, (hi[4] - lo[4]) / 1000
         printf "backgrounds, where the ghost pulled the model, it spanned 0.69, 0.22 and 0.55 m.\n"}' "$out/run/joints.csv"
  echo
  echo "![root trajectory](results/pose2sim_trajectory.png)"
  echo
} > "$out/section.md.tmp"
mv "$out/section.md.tmp" "$out/section.md"
echo "real_footage.sh: wrote $out/section.md"
