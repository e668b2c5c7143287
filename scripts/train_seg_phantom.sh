#!/usr/bin/env bash
# Table I on the phantom, CPU profile: render the segmentation sets, train UNet11 with
# configs/seg_cpu.yaml, evaluate on Set 1 / Set 2 and publish weights/seg_phantom.pt + card.
# Killing this script and rerunning it resumes training from the last checkpoint.
#
#   scripts/train_seg_phantom.sh [BUILD_DIR=build] [WORK_DIR=runs/seg_tip]
# WORK_DIR lies inside the checkout: the published card records repo-relative paths
# (scripts/publish_model.py refuses a path outside it).
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
WORK="${2:-$ROOT/runs/seg_tip}"
DATA="$WORK/phantom"
RUN="$WORK/phantom_cpu"
mkdir -p "$WORK"
if [ ! -f "$DATA/summary.json" ]; then
  "$BIN/synth_phantom" segmentation --out "$DATA" --seed 1
fi
# Three phases, each from the previous phase's best-validation model: 160x128 crops at lr 1e-3 for
# 15 epochs (seg_cpu.yaml), crops at lr 3e-4 for 5 (seg_cpu_lowlr.yaml), whole frames at lr 1e-4
# for 2 (seg_cpu_fullframe.yaml).
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu.yaml" --data "$DATA" --out "$RUN"
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu_lowlr.yaml" --init-model "$RUN/model.pt" \
  --data "$DATA" --out "${RUN}_lowlr"
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu_fullframe.yaml" --init-model "${RUN}_lowlr/model.pt" \
  --data "$DATA" --out "${RUN}_fullframe"
FINAL="${FINAL:-${RUN}_fullframe}"
"$BIN/eval_seg" --seg-model "$FINAL/model.pt" --data "$DATA/set1" "$DATA/set2" --name "Set 1" "Set 2" \
  --out "$FINAL/eval" --threads 1
"$ROOT/scripts/publish_model.py" "$FINAL/model.pt" "$ROOT/weights/seg_phantom.pt" \
  --eval "$FINAL/eval/metrics.json" --data "synth_phantom segmentation --seed 1 (train 800, val 100)"
