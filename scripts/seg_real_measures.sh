#!/usr/bin/env bash
# The real-frame generalisation measures of docs/results/segmentation.md: each row is a training
# from weights/seg_phantom.pt with configs/seg_real_finetune.yaml (30 epochs) plus the row's flags,
# on CholecSeg8k video01 frames 0-11 (frames 12-14 left out as a time gap, 15-19 held out), run
# with three seeds; each model is scored on the held-out block and on the other-video set (video3
# frames with hand-drawn instrument outlines, scripts/real_eval_sets.sh), and its heatmap over
# video3 against the hand-marked tips (as scripts/build_heatmap_real.sh). Writes WORK/table.md.
#
#   scripts/seg_real_measures.sh [BUILD_DIR=build] [WORK_DIR=runs/seg_measures] [ROW...]
# With ROW names only those rows run; a finished training is not repeated. SEEDS="1 2 3" by default.
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
WORK="${2:-$ROOT/runs/seg_measures}"
shift $(($# > 2 ? 2 : $#))
SEEDS="${SEEDS:-1 2 3}"
REAL="$ROOT/../shared/data/real/cholecseg8k_video01"
EVAL="$WORK/eval_sets"
"$ROOT/scripts/real_eval_sets.sh" "$BIN/.." "$EVAL"  # phantom_tools/, video3/
VIDEO="--aug-channel-gain 0.15 --aug-blood-p 0.2 --aug-haze-p 0.2 --aug-specular-p 0.5 \
 --aug-motion-blur-p 0.2 --aug-field-stop-p 0.3 --aug-jpeg-p 0.5"
PHANTOM="--aug-paste-p 0.5 --paste-sources $EVAL/phantom_tools"
declare -A ROWS=(
  [baseline]=""
  [video_aug]="$VIDEO"
  [recolour]="--aug-recolour-p 0.5"
  [zoom]="--aug-scale-max 2.0"
  [paste_real]="--aug-paste-p 0.5"
  [paste_phantom]="$PHANTOM"
  [paste_phantom+recolour]="$PHANTOM --aug-recolour-p 0.5"
  [all]="$PHANTOM --aug-recolour-p 0.5 --aug-scale-max 2.0 $VIDEO"
  [paste_phantom_p0.8]="--aug-paste-p 0.8 --paste-sources $EVAL/phantom_tools"
  [paste_phantom_60_epochs]="$PHANTOM --epochs 60"
  [60_epochs+p0.8]="--aug-paste-p 0.8 --paste-sources $EVAL/phantom_tools --epochs 60"
  [60_epochs+video_aug]="$PHANTOM --epochs 60 $VIDEO"
  [60_epochs+tool_init]="$PHANTOM --epochs 60 --init-model $ROOT/weights/seg_tool_phantom.pt"
  [60_epochs+256x448]="$PHANTOM --epochs 60 --input-height 256 --input-width 448"
)
ORDER=(baseline video_aug recolour zoom paste_real paste_phantom paste_phantom+recolour all
  paste_phantom_p0.8 paste_phantom_60_epochs 60_epochs+p0.8 60_epochs+video_aug 60_epochs+tool_init
  60_epochs+256x448)
[ $# -gt 0 ] && ORDER=("$@")
for row in "${ORDER[@]}"; do
  [ -n "${ROWS[$row]+x}" ] || { echo "unknown row '$row' (rows: ${!ROWS[*]})" >&2; exit 2; }
  for seed in $SEEDS; do
    out="$WORK/$row/seed$seed"
    if ! grep -qs '"complete": true' "$out/train_summary.json"; then
      # shellcheck disable=SC2086  # the row's flags are words
      "$BIN/train_seg" --config "$ROOT/configs/seg_real_finetune.yaml" --data "$REAL" \
        --holdout-last 5 --holdout-gap 3 --seed "$seed" --out "$out" ${ROWS[$row]}
    fi
    "$BIN/eval_seg" --seg-model "$out/model.pt" --data "$REAL" --name "video01 held-out" \
      --holdout-last 5 --out "$out/eval_video01" --threads 1 >/dev/null
    "$BIN/eval_seg" --seg-model "$out/model.pt" --data "$EVAL/video3" --name "video3" \
      --out "$out/eval_video3" --threads 1 >/dev/null
    # The real-video heatmap of scripts/build_heatmap_real.sh against the hand-marked tips.
    "$BIN/build_heatmap" --config "$ROOT/configs/heatmap_real.yaml" --seg-model "$out/model.pt" \
      --inputs "$ROOT/../shared/data/real/video3.mp4" \
      --truth-points "$ROOT/data/annotations/video3_tips.csv" --out "$out/heatmap_video3.h5" \
      >/dev/null 2>&1
  done
done
python3 - "$WORK" "${ORDER[@]}" <<'PY'
import json, statistics, sys, os
work, rows = sys.argv[1], sys.argv[2:]
lines = ["| measure | video01 held-out IoU | video01 ITPA | video3 IoU (other video) | video3 ITPA "
         "| video3 heatmap: peak error [% diag] | correlation (as built) | seeds |",
         "|---|---|---|---|---|---|---|---|"]
for row in rows:
    seeds = sorted(d for d in os.listdir(os.path.join(work, row)) if d.startswith("seed"))
    cell = {}
    for s in ("video01", "video3"):
        m = [json.load(open(os.path.join(work, row, d, "eval_" + s, "metrics.json")))["sets"][0]
             for d in seeds]
        iou = [100 * x["iou"]["mean"] for x in m]
        itpa = [100 * x["itpa"] for x in m]
        sd = statistics.stdev(iou) if len(iou) > 1 else 0.0
        cell[s] = (f"{statistics.mean(iou):.1f} ± {sd:.1f}", f"{statistics.mean(itpa):.0f}")
    hm = [json.load(open(os.path.join(work, row, d, "heatmap_video3.json")))["truth"] for d in seeds]
    peak = " / ".join(f"{100 * t['peak_error_diag']:.1f}" for t in hm)
    corr = " / ".join(f"{t['correlation']:.2f} ({t['correlation_as_built']:.2f})" for t in hm)
    lines.append(f"| {row} | {cell['video01'][0]} | {cell['video01'][1]} | {cell['video3'][0]} "
                 f"| {cell['video3'][1]} | {peak} | {corr} | {len(seeds)} |")
open(os.path.join(work, "table.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
