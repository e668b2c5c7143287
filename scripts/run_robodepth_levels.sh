#!/usr/bin/env bash
# Session-4 RoboDepth experiments (docs/results/depth.md, "Session 4"): the 192-placement run,
# and level-balanced pair sampling (--pair-sampling level) on the 96- and 192-placement files.
# Model selection on val12 only; the two held-out test files are scored afterwards. Needs the
# files of scripts/run_robodepth_placements.sh (runs/depth4) and runs/depth2's test files. Usage:
#   scripts/run_robodepth_levels.sh [BUILD_DIR=build] [DEPTH2=runs/depth2] [RUN_DIR=runs/depth4]
set -euo pipefail
BUILD=${1:-build}
D2=${2:-runs/depth2}
RUN=${3:-runs/depth4}
BIN=$BUILD/bin
CFG=configs/robodepth_cpu.yaml
VAL="--val $RUN/phantom_val12.h5 --val-max-frames 240"

# 192 short placements (seed 7, seq300-491), 5 760 frames.
[ -f "$RUN/phantom_train192.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_train192.h5" --num-sequences 192 --frames 30 --step-mm 2 --seed 7 --first-index 300

train() {  # name, extra flags: two at a time, one torch thread each
  /usr/bin/time -v $BIN/train_robodepth --config $CFG $VAL --out "$RUN/$1" --resume "${@:2}" >> "$RUN/$1.log" 2>&1
}
train p192_x1 --data "$RUN/phantom_train192.h5"
train p96_lvl --data "$RUN/phantom_train96.h5" --pair-sampling level &
train p192_lvl --data "$RUN/phantom_train192.h5" --pair-sampling level &
wait

# Fit on the training placements (under- or over-fitting?) and the held-out sets, GT masks.
$BIN/eval_depth --model weights/robodepth_phantom.pt --data "$RUN/phantom_train96.h5" --every 3 --method net --out "$RUN/train96_p96"
for m in p192_x1 p96_lvl p192_lvl; do
  $BIN/eval_depth --model "$RUN/$m/robodepth.pt" --data "$D2/phantom_test.h5" --method net --out "$RUN/test_$m"
  $BIN/eval_depth --model "$RUN/$m/robodepth.pt" --data "$D2/phantom_test12.h5" --every 3 --method net --out "$RUN/test12_$m"
done
