#!/usr/bin/env bash
# RoboDepth: the x2-translation scale experiment on the 21-epoch recipe without the tool weight
# (p96_long's), and one candidate with more steps and weight averaging (p96_ema28: 28 epochs,
# lr / 3 every 9, EMA 0.998). Epochs are chosen on 240 frames of val48; the shipping rule
# (runs/depth7/RULE.txt) is quoted in docs/experiments.md (2026-12-13 23:01), where the results are.
# Needs runs/depth4 (experiments/run_robodepth_placements.sh), runs/depth5
# (experiments/run_robodepth_levels.sh) and runs/depth6 (experiments/run_robodepth_long.sh). Usage:
#   experiments/run_robodepth_ema.sh [BUILD_DIR=build] [DEPTH4=runs/depth4] [DEPTH5=runs/depth5] [DEPTH6=runs/depth6] [RUN_DIR=runs/depth7]
set -euo pipefail
BUILD=${1:-build}
D4=${2:-runs/depth4}
D5=${3:-runs/depth5}
D6=${4:-runs/depth6}
RUN=${5:-runs/depth7}
. "$(dirname "$0")/lib.sh"  # BIN, VAL48, CFG_NO_TOOL, train
CFG=$CFG_NO_TOOL  # p96_long's recipe (no tool weight)
VAL=$VAL48
mkdir -p "$RUN"
TRAIN96="$D4/phantom_train96.h5"
train "$RUN/p96_long_x2" --data "$TRAIN96" --epochs 21 --lr-step-epochs 7 --translation-scale 2 &
train "$RUN/p96_ema28" --data "$TRAIN96" --epochs 28 --lr-step-epochs 9 --ema-decay 0.998 &
wait

# Scale experiment: the x2 model against the x1 model p96_long (runs/depth6/p96_long) on the same
# test48 frames.
$BIN/eval_depth --depth-model "$RUN/p96_long_x2/robodepth.pt" --data "$D5/phantom_test48.h5" --every 4 \
  --method net --out "$RUN/test48_p96_long_x2"
python3 experiments/depth_scale_ratio.py "$D6/test48_p96_long/per_frame.csv" "$RUN/test48_p96_long_x2/per_frame.csv"

# The candidate and its flip on all of val48 (the decision), then test48.
$BIN/robodepth_ensemble --model "$RUN/p96_ema28/robodepth.pt" --flip --out "$RUN/p96_ema28_flip.pt"
for m in p96_ema28/robodepth p96_ema28_flip; do
  $BIN/eval_depth --depth-model "$RUN/$m.pt" --data "$D5/phantom_val48.h5" --every 4 --method net \
    --out "$RUN/val48_${m%/robodepth}"
done
for m in p96_ema28/robodepth p96_ema28_flip; do
  $BIN/eval_depth --depth-model "$RUN/$m.pt" --data "$D5/phantom_test48.h5" --every 4 --method net \
    --out "$RUN/test48_${m%/robodepth}"
done
