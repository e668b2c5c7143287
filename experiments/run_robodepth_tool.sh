#!/usr/bin/env bash
# RoboDepth (docs/experiments.md, 2026-12-14 00:24): the 21-epoch recipe on 96 placements with
# the instrument up-weighted in Eq. (4) (--tool-weight W: pixels within 2 px of the tool mask count
# 1 + W times), W = 4 (p96_tool4) and W = 12 (p96_tool12). Epochs are chosen on 240 frames of val48;
# the shipping rule (runs/depth8/RULE.txt) is quoted in docs/experiments.md.
# Needs runs/depth4 (experiments/run_robodepth_placements.sh) and runs/depth5
# (experiments/run_robodepth_levels.sh). Usage:
#   experiments/run_robodepth_tool.sh [BUILD_DIR=build] [DEPTH4=runs/depth4] [DEPTH5=runs/depth5] [RUN_DIR=runs/depth8]
set -euo pipefail
BUILD=${1:-build}
D4=${2:-runs/depth4}
D5=${3:-runs/depth5}
RUN=${4:-runs/depth8}
. "$(dirname "$0")/lib.sh"  # BIN, VAL48, SEG, train, table2_and_pools
CFG=configs/robodepth_cpu.yaml
VAL=$VAL48
mkdir -p "$RUN"
train "$RUN/p96_tool4" --data "$D4/phantom_train96.h5" --tool-weight 4 &
train "$RUN/p96_tool12" --data "$D4/phantom_train96.h5" --tool-weight 12 &
wait

# The decision on all of val48 (every 4th frame, GT masks), then test48 (GT masks; Table II in full
# with both methods and segmenter masks only for a model that ships).
for m in p96_tool4 p96_tool12; do
  $BIN/eval_depth --depth-model "$RUN/$m/robodepth.pt" --data "$D5/phantom_val48.h5" --every 4 \
    --method net --out "$RUN/val48_$m"
done
for m in p96_tool4 p96_tool12; do
  $BIN/eval_depth --depth-model "$RUN/$m/robodepth.pt" --data "$D5/phantom_test48.h5" --every 4 \
    --method net --out "$RUN/test48_$m"
done

# The model the rule chose (p96_tool4, by runs/depth8/RULE.txt): Table II on test48 with both methods, GT
# and segmenter masks, alone on the machine (time per frame); the two older test sets for the
# 66-placement pool; the shipped model's error decomposition on test48.
M="$RUN/p96_tool4/robodepth.pt"
table2_and_pools p96_tool4 "$M" "$RUN"
python3 experiments/depth_tip_decomposition.py "$D5/phantom_test48.h5" 4 "$M"
# Shipped with: scripts/publish_model.py "$M" weights/robodepth_phantom.pt \
#   --eval "$RUN/test48_p96_tool4_both/depth_eval.json" --data "..."
