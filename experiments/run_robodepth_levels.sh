#!/usr/bin/env bash
# RoboDepth on the 9-epoch recipe (docs/experiments.md, 2026-12-13 17:00): the 48-placement test
# and validation sets (test48, val48), the 192-placement run, level-balanced pair sampling, mirror +
# colour augmentation, a wider and a higher-resolution network. Epochs are chosen on val12; val48
# and test48 are scored afterwards. The reference model is p96_x1 (runs/depth4/p96_x1, from
# experiments/run_robodepth_placements.sh), the model shipped while these runs were made;
# MODEL=FILE.pt scores another. Needs runs/depth2 (experiments/run_robodepth_experiments.sh) and
# runs/depth4 (experiments/run_robodepth_placements.sh). Usage:
#   experiments/run_robodepth_levels.sh [BUILD_DIR=build] [DEPTH2=runs/depth2] [DEPTH4=runs/depth4] [RUN_DIR=runs/depth5]
set -euo pipefail
BUILD=${1:-build}
D2=${2:-runs/depth2}
D4=${3:-runs/depth4}
RUN=${4:-runs/depth5}
. "$(dirname "$0")/lib.sh"  # BIN, SEG, train
SHIPPED=${MODEL:-$D4/p96_x1/robodepth.pt}
CFG="configs/robodepth_cpu.yaml --epochs 9 --lr-step-epochs 3 --tool-weight 0"  # the 9-epoch recipe (the CPU profile before 8036241)
VAL="--val $D4/phantom_val12.h5 --val-max-frames 240"
mkdir -p "$RUN"

# 192 short placements (seed 7, seq300-491, 5 760 frames) and the 48-placement test set (seed 9,
# seq600-647, 120 frames each; sequence seeds disjoint from every other file).
[ -f "$D4/phantom_train192.h5" ] || $BIN/synth_phantom sequences --out "$D4/phantom_train192.h5" --num-sequences 192 --frames 30 --step-mm 2 --seed 7 --first-index 300
[ -f "$RUN/phantom_test48.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_test48.h5" --num-sequences 48 --seed 9 --first-index 600
# val48 (seed 10, seq700-747): the shipping decision (val12 ranked models in an order that did not
# carry over to test48; a model is shipped only if it beats the shipped one here).
[ -f "$RUN/phantom_val48.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_val48.h5" --num-sequences 48 --seed 10 --first-index 700

train "$D4/p192_x1" --data "$D4/phantom_train192.h5" &
train "$D4/p96_lvl" --data "$D4/phantom_train96.h5" --pair-sampling level &
wait
train "$D4/p96_aug" --data "$D4/phantom_train96.h5" --aug-hflip 0.5 --color-jitter 0.2 &
train "$RUN/p96_w05" --data "$D4/phantom_train96.h5" --width-mult 0.5 &  # the logged run was stopped after epoch 4, then resumed alone with --threads 2
wait
train "$RUN/p96_r224" --data "$D4/phantom_train96.h5" --input-width 224 --input-height 192  # resumed after epoch 1 with --threads 2

# p96_x1 on its own training placements (under- or over-fitting?).
$BIN/eval_depth --depth-model "$SHIPPED" --data "$D4/phantom_train96.h5" --every 3 --method net --out "$D4/train96_p96"
# test48: p96_x1 with both methods, GT and segmenter masks; every run with GT masks.
$BIN/eval_depth --depth-model "$SHIPPED" --data "$RUN/phantom_test48.h5" --every 4 --out "$RUN/test48_p96"
$BIN/eval_depth --depth-model "$SHIPPED" --data "$RUN/phantom_test48.h5" --every 4 $SEG --out "$RUN/test48_p96_segmasks"
$BIN/eval_depth --depth-model "$SHIPPED" --data "$RUN/phantom_val48.h5" --every 4 --method net --out "$RUN/val48_p96"
for m in "$D4/p192_x1" "$D4/p96_lvl" "$D4/p96_aug" "$RUN/p96_r224" "$RUN/p96_w05"; do
  $BIN/eval_depth --depth-model "$m/robodepth.pt" --data "$RUN/phantom_val48.h5" --every 4 --method net --out "$RUN/val48_$(basename "$m")"
  $BIN/eval_depth --depth-model "$m/robodepth.pt" --data "$RUN/phantom_test48.h5" --every 4 --method net --out "$RUN/test48_$(basename "$m")"
done
# All 66 held-out placements pooled (test file, test12, test48).
python3 experiments/depth_pool.py "$D4/eval_p96_x1/per_frame.csv" "$D4/test12_p96_x1/per_frame.csv" "$RUN/test48_p96/per_frame.csv"
