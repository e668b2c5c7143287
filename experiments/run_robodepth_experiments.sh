#!/usr/bin/env bash
# The first RoboDepth data and runs (docs/experiments.md, 2026-12-13 12:04): phantom files (train /
# val / the 6-placement test file / test12), cpu_x1 on the 9-epoch recipe, Table II against the
# cylinder baseline with GT and segmenter masks, the scale experiment (same data with every
# translation doubled) and the warp_check rows of docs/results/depth.md. The later experiments read
# the files it writes to runs/depth2. Usage:
#   experiments/run_robodepth_experiments.sh [BUILD_DIR=build] [RUN_DIR=runs/depth2]
set -euo pipefail
BUILD=${1:-build}
RUN=${2:-runs/depth2}
BIN=$BUILD/bin
mkdir -p "$RUN"

# Held-out placements: different seeds and sequence indices from the training file. The renderer's
# default sensor noise, as deploy's simulator renders it; NOISE="--noise-scale 0.5" gives the
# real reference frames' noise level instead (docs/experiments.md, 2026-12-13 12:04, "Sensor noise"; written to runs/depth3).
NOISE=${NOISE:-}
[ -f "$RUN/phantom_train.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_train.h5" --num-sequences 24 --seed 1 $NOISE
[ -f "$RUN/phantom_val.h5" ]   || $BIN/synth_phantom sequences --out "$RUN/phantom_val.h5" --num-sequences 4 --seed 3 --first-index 40 $NOISE
[ -f "$RUN/phantom_test.h5" ]  || $BIN/synth_phantom sequences --out "$RUN/phantom_test.h5" --num-sequences 6 --seed 2 --first-index 24 $NOISE

# CPU profile (1 torch thread each), as logged poses and with translations doubled, side by side
# on the two cores. Rerunning the script resumes both from their last checkpoints.
/usr/bin/time -v $BIN/train_robodepth --config configs/robodepth_cpu.yaml --epochs 9 --lr-step-epochs 3 --tool-weight 0 --data "$RUN/phantom_train.h5" \
  --val "$RUN/phantom_val.h5" --out "$RUN/cpu_x1" --resume > "$RUN/cpu_x1.log" 2> "$RUN/cpu_x1.time" &
$BIN/train_robodepth --config configs/robodepth_cpu.yaml --epochs 9 --lr-step-epochs 3 --tool-weight 0 --data "$RUN/phantom_train.h5" \
  --val "$RUN/phantom_val.h5" --out "$RUN/cpu_x2" --translation-scale 2 --resume > "$RUN/cpu_x2.log" 2>&1 &
wait

# Table II on the held-out file, network and cylinder baseline on the same frames.
$BIN/eval_depth --depth-model "$RUN/cpu_x1/robodepth.pt" --data "$RUN/phantom_test.h5" --out "$RUN/eval_x1" --threads 1
$BIN/eval_depth --depth-model "$RUN/cpu_x2/robodepth.pt" --data "$RUN/phantom_test.h5" --out "$RUN/eval_x2" --threads 1 --method net

# Table II with segmenter masks (the deployment condition): the tip segmenter's mask for both
# methods, a whole-instrument segmenter's for the cylinder. weights/seg_tool_phantom.pt came from
#   synth_phantom segmentation --out runs/seg_tool/data --seed 1 --mask tool
#   train_seg --config configs/seg_tool_cpu.yaml --data runs/seg_tool/data --out runs/seg_tool/cpu
$BIN/eval_depth --depth-model "$RUN/cpu_x1/robodepth.pt" --data "$RUN/phantom_test.h5" --threads 1 \
  --tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt \
  --out "$RUN/eval_x1_segmasks"
$BIN/eval_depth --method cylinder --baseline-scale 0.5 --data "$RUN/phantom_test.h5" --out "$RUN/eval_cyl_half"

# A second, larger held-out set (12 placements, another seed): Table II's sampling error.
[ -f "$RUN/phantom_test12.h5" ] || $BIN/synth_phantom sequences --out "$RUN/phantom_test12.h5" --num-sequences 12 --seed 5 --first-index 60 $NOISE
$BIN/eval_depth --depth-model "$RUN/cpu_x1/robodepth.pt" --data "$RUN/phantom_test12.h5" --every 3 --threads 1 \
  --tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt \
  --out "$RUN/test12_segmasks"

# Scale experiment: per-frame ratio of the two models' tip depths on the same frames.
python3 experiments/depth_scale_ratio.py "$RUN/eval_x1/per_frame.csv" "$RUN/eval_x2/per_frame.csv"

# Calibration check with GT depth: logged T_ee_cam vs a 3 mm hand-eye error.
$BIN/warp_check --data "$RUN/phantom_test.h5" -m 0 -n 8 --out "$RUN/warp_gt"
$BIN/warp_check --data "$RUN/phantom_test.h5" -m 0 -n 8 --out "$RUN/warp_gt_ee3mm" --ee-cam-offset 0.003 0 0
