#!/usr/bin/env bash
# The shipped real-frame segmenter, weights/seg_real.pt: weights/seg_phantom.pt fine-tuned with
# configs/seg_real.yaml (phantom instruments pasted onto the real frames: the measure of
# docs/results/segmentation.md that carried over to another video) on CholecSeg8k video01 frames
# 0-11, frames 12-14 left out as a time gap and 15-19 held out, exactly as the measures were
# judged (seed 1 of that row); scored on the held-out block and on the other-video set (video3
# frames with hand-drawn instrument outlines), published with its card, then build_heatmap over
# video3 against the hand-marked tips. Neither set chooses the epoch: the last is exported.
# Outputs stay under WORK_DIR (inside the checkout: the card records repo-relative paths).
#
#   scripts/train_seg_real.sh [BUILD_DIR=build] [WORK_DIR=runs/seg_real]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
WORK="$(realpath -m "${2:-$ROOT/runs/seg_real}")"  # absolute: the links below point into it
REAL="$ROOT/../shared/data/real"
SETS="$WORK/eval_sets"
"$ROOT/scripts/real_eval_sets.sh" "$BIN/.." "$SETS"  # phantom_tools/, video3/
"$BIN/train_seg" --config "$ROOT/configs/seg_real.yaml" --data "$REAL/cholecseg8k_video01" \
  --holdout-last 5 --holdout-gap 3 --paste-sources "$SETS/phantom_tools" --out "$WORK/model"
"$BIN/eval_seg" --seg-model "$WORK/model/model.pt" --data "$REAL/cholecseg8k_video01" \
  --holdout-last 5 --name "video01 frames 15-19 (held out)" --out "$WORK/eval_video01" --threads 1
"$BIN/eval_seg" --seg-model "$WORK/model/model.pt" --data "$SETS/video3" \
  --name "video3 (other video, hand-drawn outlines)" --out "$WORK/eval_video3" --threads 1
"$ROOT/scripts/publish_model.py" "$WORK/model/model.pt" "$ROOT/weights/seg_real.pt" \
  --eval "$WORK/eval_video01/metrics.json" --eval "$WORK/eval_video3/metrics.json" \
  --data "cholecseg8k_video01 frames 0-11 (whole-instrument masks), 12-14 gap, 15-19 held out; phantom instruments pasted"
"$ROOT/scripts/build_heatmap_real.sh" "$BIN/.." "$ROOT/weights/seg_real.pt" "$WORK/heatmap"
