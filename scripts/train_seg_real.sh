#!/usr/bin/env bash
# The real-data path: fine-tune weights/seg_phantom.pt on the CholecSeg8k video01
# frames (the last 5 of 20 held out), train the same network on those frames from scratch for
# comparison, evaluate both on the held-out frames, publish weights/seg_real.pt + card.
#
#   scripts/train_seg_real.sh [BUILD_DIR=build] [WORK_DIR=runs/seg_tip] [REAL_DIR]
# WORK_DIR lies inside the checkout: the published card records repo-relative paths
# (scripts/publish_model.py refuses a path outside it).
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
WORK="${2:-$ROOT/runs/seg_tip}"
REAL="${3:-$ROOT/../shared/data/real/cholecseg8k_video01}"
HOLD=5
for prof in finetune scratch; do
  "$BIN/train_seg" --config "$ROOT/configs/seg_real_$prof.yaml" --data "$REAL" \
    --holdout-last $HOLD --out "$WORK/real_$prof"
  "$BIN/eval_seg" --seg-model "$WORK/real_$prof/model.pt" --data "$REAL" --name "video01 held-out" \
    --holdout-last $HOLD --out "$WORK/real_$prof/eval" --threads 1
done
# The phantom model as is (no real training), on the same frames.
"$BIN/eval_seg" --seg-model "$ROOT/weights/seg_phantom.pt" --data "$REAL" --name "video01 held-out" \
  --holdout-last $HOLD --out "$WORK/real_phantom_only/eval" --threads 1
"$ROOT/scripts/publish_model.py" "$WORK/real_finetune/model.pt" "$ROOT/weights/seg_real.pt" \
  --eval "$WORK/real_finetune/eval/metrics.json" \
  --data "cholecseg8k_video01 frames 0-14 (whole-instrument masks), frames 15-19 held out"
