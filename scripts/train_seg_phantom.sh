#!/usr/bin/env bash
# Table I on the phantom, CPU profile (issue 3): render the segmentation sets, train UNet11 with
# configs/seg_cpu.yaml, evaluate on Set 1 / Set 2 and publish weights/seg_phantom.pt + card.
# Killing this script and rerunning it resumes training from the last checkpoint.
#
#   scripts/train_seg_phantom.sh [BUILD_DIR=build] [WORK_DIR=/tmp/lapfov_seg]
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${1:-$ROOT/build}"
WORK="${2:-/tmp/lapfov_seg}"
BIN="$BUILD/bin"
DATA="$WORK/phantom"
RUN="$WORK/phantom_cpu"
mkdir -p "$WORK"
if [ ! -f "$DATA/summary.json" ]; then
  "$BIN/synth_phantom" segmentation --out "$DATA" --seed 1
fi
# Stage 1: 160x128 crops, lr 1e-3, 15 epochs. Stage 2: crops, lr 3e-4, 5 epochs. Stage 3: whole
# frames, lr 1e-4, 2 epochs. Each stage starts from the previous stage's best-validation model.
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu.yaml" --data "$DATA" --out "$RUN"
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu_stage2.yaml" --init-model "$RUN/model.pt" \
  --data "$DATA" --out "${RUN}_stage2"
"$BIN/train_seg" --config "$ROOT/configs/seg_cpu_stage3.yaml" --init-model "${RUN}_stage2/model.pt" \
  --data "$DATA" --out "${RUN}_stage3"
FINAL="${FINAL:-${RUN}_stage3}"
"$BIN/eval_seg" --model "$FINAL/model.pt" --data "$DATA/set1" "$DATA/set2" --name "Set 1" "Set 2" \
  --out "$FINAL/eval" --threads 1
"$ROOT/scripts/publish_model.py" "$FINAL/model.pt" "$ROOT/weights/seg_phantom.pt" \
  --eval "$FINAL/eval/metrics.json" --data "synth_phantom segmentation --seed 1 (train 800, val 100)"
