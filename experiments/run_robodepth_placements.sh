#!/usr/bin/env bash
# RoboDepth (docs/experiments.md, 2026-12-13 14:07): a 12-sequence validation
# set, the diagnosis that the CPU model over-fits its 24 training placements, and the runs that
# test remedies: more placements (96 short sequences), larger-baseline pairs, an exposure gain in
# the loss, weight averaging, and the test-time motion scale. Reuses runs/depth2's train and test
# files (experiments/run_robodepth_experiments.sh build runs/depth2). Usage:
#   experiments/run_robodepth_placements.sh [BUILD_DIR=build] [DEPTH2=runs/depth2] [RUN_DIR=runs/depth4]
set -euo pipefail
BUILD=${1:-build}
D2=${2:-runs/depth2}
RUN=${3:-runs/depth4}
BIN=$BUILD/bin
MS_MODEL=${MS_MODEL:-$D2/cpu_x1/robodepth.pt}
mkdir -p "$RUN"
CFG="configs/robodepth_cpu.yaml --epochs 9 --lr-step-epochs 3 --tool-weight 0"  # the 9-epoch recipe (the CPU profile before 8036241)
VAL="--val $RUN/phantom_val12.h5 --val-max-frames 240"

# Model selection on 12 placements (seed 4, seq080-091); 96 short training placements (seed 6,
# seq100-195, 30 frames at 2 mm: the same 2 880 frames as the 24-sequence file).
[ -f "$RUN/phantom_val12.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_val12.h5" --num-sequences 12 --seed 4 --first-index 80
[ -f "$RUN/phantom_train96.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_train96.h5" --num-sequences 96 --frames 30 --step-mm 2 --seed 6 --first-index 100

train() {  # name, extra flags: two at a time, one torch thread each
  /usr/bin/time -v $BIN/train_robodepth --config $CFG $VAL --out "$RUN/$1" --resume "${@:2}" > "$RUN/$1.log" 2>&1
}
train minlvl2 --data "$D2/phantom_train.h5" --min-level 2 &
train minlvl2_gain --data "$D2/phantom_train.h5" --min-level 2 --brightness gain &
wait
train ema995 --data "$D2/phantom_train.h5" --ema-decay 0.995
train p96_x1 --data "$RUN/phantom_train96.h5" &
train p96_x2 --data "$RUN/phantom_train96.h5" --translation-scale 2 &
wait

# Over-fitting check: the same run's exported (best validated) and last epoch on its own training
# placements.
rm -rf "$RUN/ema995_last" && cp -r "$RUN/ema995" "$RUN/ema995_last"
$BIN/train_robodepth --config $CFG $VAL --data "$D2/phantom_train.h5" --ema-decay 0.995 \
  --out "$RUN/ema995_last" --resume --keep-last
for m in ema995 ema995_last; do
  $BIN/eval_depth --depth-model "$RUN/$m/robodepth.pt" --data "$D2/phantom_train.h5" --every 6 --method net --out "$RUN/train_$m"
done

# Held-out numbers: the 6-sequence test file and the 12 further placements.
for m in ema995 p96_x1; do
  $BIN/eval_depth --depth-model "$RUN/$m/robodepth.pt" --data "$D2/phantom_test.h5" --method net --out "$RUN/test_$m"
  $BIN/eval_depth --depth-model "$RUN/$m/robodepth.pt" --data "$D2/phantom_test12.h5" --every 3 --method net --out "$RUN/test12_$m"
done

# Table II of p96_x1 (the model this script's runs chose): both methods with GT masks, then with segmenter masks
# on both held-out sets; the x2 run for the scale experiment.
SEG="--tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt"
$BIN/eval_depth --depth-model "$RUN/p96_x1/robodepth.pt" --data "$D2/phantom_test.h5" --out "$RUN/eval_p96_x1"
$BIN/eval_depth --depth-model "$RUN/p96_x1/robodepth.pt" --data "$D2/phantom_test.h5" $SEG --out "$RUN/eval_p96_x1_segmasks"
$BIN/eval_depth --depth-model "$RUN/p96_x1/robodepth.pt" --data "$D2/phantom_test12.h5" --every 3 $SEG --out "$RUN/test12_p96_x1_segmasks"
$BIN/eval_depth --depth-model "$RUN/p96_x2/robodepth.pt" --data "$D2/phantom_test.h5" --method net --out "$RUN/eval_p96_x2"
python3 experiments/depth_scale_ratio.py "$RUN/eval_p96_x1/per_frame.csv" "$RUN/eval_p96_x2/per_frame.csv"
# Shipped with: scripts/publish_model.py "$RUN/p96_x1/robodepth.pt" weights/robodepth_phantom.pt \
#   --eval "$RUN/eval_p96_x1/depth_eval.json" --data "..."

# Test-time motion scale (beyond the paper) on the model of that time, cpu_x1 of
# experiments/run_robodepth_experiments.sh (MS_MODEL): tuned on val12, then reported.
MS="--method net --motion-scale-gap 16 --motion-scale-roi 40 --motion-scale-steps 21"
$BIN/eval_depth --depth-model "$MS_MODEL" --data "$RUN/phantom_val12.h5" --every 6 --method net --motion-scale-gap 16 --out "$RUN/val12_ms16"
$BIN/eval_depth --depth-model "$MS_MODEL" --data "$RUN/phantom_val12.h5" --every 6 $MS --out "$RUN/val12_ms16_roi40"
$BIN/eval_depth --depth-model "$MS_MODEL" --data "$D2/phantom_test12.h5" --every 3 $MS --out "$RUN/test12_shipped_ms"
$BIN/eval_depth --depth-model "$MS_MODEL" --data "$D2/phantom_test.h5" --every 2 $MS --out "$RUN/test_shipped_ms"
