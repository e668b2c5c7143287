#!/usr/bin/env bash
# RoboDepth model selection for the shipped weights/robodepth_phantom.pt (docs/results/depth.md;
# the rule and its timeline: docs/experiments.md, 2026-12-14 02:54): a selection set of 144
# placements (val48 + val96b) and a 144-placement test set (test144), so that a choice between
# candidates is not decided by one set's sampling error (~0.9 points on 48 placements). Candidates:
# p96_tool4, p96_tool12, p96_long, p96_ema28, p192_cont and p192_tool12 (192 placements,
# --tool-weight 12, trained here). Needs the runs of experiments/run_robodepth_long.sh,
# run_robodepth_ema.sh and run_robodepth_tool.sh (and the files they need). Usage:
#   experiments/run_robodepth_selection.sh [BUILD_DIR=build] [RUN_DIR=runs/depth9]
set -euo pipefail
BUILD=${1:-build}
RUN=${2:-runs/depth9}
BIN=$BUILD/bin
mkdir -p "$RUN"
VAL96=$RUN/phantom_val96b.h5
TEST144=$RUN/phantom_test144.h5
[ -f "$VAL96" ] || $BIN/synth_phantom sequences --out "$VAL96" --num-sequences 96 --seed 11 --first-index 800
[ -f "$TEST144" ] || $BIN/synth_phantom sequences --out "$TEST144" --num-sequences 144 --seed 12 --first-index 1000

# p192_tool12: W = 12 on the 192 placements of runs/depth4 (one torch thread).
$BIN/train_robodepth --config configs/robodepth_cpu.yaml --val runs/depth5/phantom_val48.h5 \
  --val-max-frames 240 --data runs/depth4/phantom_train192.h5 --out "$RUN/p192_tool12" --resume \
  --tool-weight 12 >> "$RUN/p192_tool12.log" 2>&1

declare -A MODEL=(
  [p96_tool4]=runs/depth8/p96_tool4/robodepth.pt [p96_tool12]=runs/depth8/p96_tool12/robodepth.pt
  [p96_long]=runs/depth6/p96_long/robodepth.pt [p96_ema28]=runs/depth7/p96_ema28/robodepth.pt
  [p192_cont]=runs/depth6/p192_cont/robodepth.pt [p192_tool12]=$RUN/p192_tool12/robodepth.pt)
score() {  # name, model, data, out
  [ -f "$4/per_frame.csv" ] ||
    $BIN/eval_depth --depth-model "$2" --data "$3" --every 4 --method net --out "$4" > "$4.log" 2>&1
}
# Selection set: val48 + val96b, every 4th frame, GT masks, frame-pooled.
for m in "${!MODEL[@]}"; do
  score "$m" "${MODEL[$m]}" runs/depth5/phantom_val48.h5 "$RUN/val48_$m"
  score "$m" "${MODEL[$m]}" "$VAL96" "$RUN/val96b_$m"
  echo "== $m" && python3 experiments/depth_pool.py "$RUN/val48_$m/per_frame.csv" "$RUN/val96b_$m/per_frame.csv"
done | tee "$RUN/selection.txt"
# The rule's cost bar: the winner's test-time flip, and the ensemble of the two best, must gain
# >= 0.5 points over the winner on the same set.
BEST=${BEST:?set BEST to the selection-set winner (runs/depth9/RULE.txt)}
SECOND=${SECOND:?set SECOND to the runner-up}
FLIP=${BEST}_flip ENS=ens_${BEST}_${SECOND}
$BIN/robodepth_ensemble --model "${MODEL[$BEST]}" --flip --out "$RUN/$FLIP.pt"
$BIN/robodepth_ensemble --model "${MODEL[$BEST]}" "${MODEL[$SECOND]}" --out "$RUN/$ENS.pt"
MODEL[$FLIP]=$RUN/$FLIP.pt
MODEL[$ENS]=$RUN/$ENS.pt
for m in "$FLIP" "$ENS"; do
  score "$m" "${MODEL[$m]}" runs/depth5/phantom_val48.h5 "$RUN/val48_$m"
  score "$m" "${MODEL[$m]}" "$VAL96" "$RUN/val96b_$m"
  echo "== $m" && python3 experiments/depth_pool.py "$RUN/val48_$m/per_frame.csv" "$RUN/val96b_$m/per_frame.csv"
done | tee "$RUN/selection_costlier.txt"

# Test144, after the decision is written into RULE.txt: the choice (CHOICE, default BEST), then the
# others as information.
for m in "${CHOICE:-$BEST}" "${!MODEL[@]}"; do
  score "$m" "${MODEL[$m]}" "$TEST144" "$RUN/test144_$m"
done
for m in "${!MODEL[@]}"; do
  echo "== $m" && python3 experiments/depth_pool.py "$RUN/test144_$m/per_frame.csv"
done | tee "$RUN/test144.txt"

# The shipped model (p192_tool12, by the rule): Table II on test144 with both methods, GT and
# segmenter masks, alone on the machine (time per frame); test48 and the two older sets for the
# 192- and 66-placement pools; paired differences against the runners-up.
SEG="--tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt"
M=$RUN/p192_tool12/robodepth.pt
$BIN/eval_depth --depth-model "$M" --data "$TEST144" --every 4 --out "$RUN/test144_p192_tool12_both"
$BIN/eval_depth --depth-model "$M" --data "$TEST144" --every 4 $SEG --out "$RUN/test144_p192_tool12_segmasks"
$BIN/eval_depth --depth-model "$M" --data "$TEST144" --every 4 --method cylinder \
  --tool-seg-model weights/seg_tool_phantom.pt --out "$RUN/test144_cyl_segtool_gttip"
$BIN/eval_depth --depth-model "$M" --data runs/depth5/phantom_test48.h5 --every 4 --method net --out "$RUN/test48_p192_tool12"
$BIN/eval_depth --depth-model "$M" --data runs/depth2/phantom_test.h5 --method net --out "$RUN/testfile_p192_tool12"
$BIN/eval_depth --depth-model "$M" --data runs/depth2/phantom_test12.h5 --every 3 --method net --out "$RUN/test12_p192_tool12"
python3 experiments/depth_pool.py "$RUN/test48_p192_tool12/per_frame.csv" "$RUN/test144_p192_tool12_both/per_frame.csv"
python3 experiments/depth_pool.py "$RUN/testfile_p192_tool12/per_frame.csv" "$RUN/test12_p192_tool12/per_frame.csv" "$RUN/test48_p192_tool12/per_frame.csv"
for m in p96_tool12 p96_tool4 p96_long; do
  python3 experiments/depth_paired.py "$RUN/test144_p192_tool12_both/per_frame.csv" "$RUN/test144_$m/per_frame.csv"
done
# Shipped with: scripts/publish_model.py "$M" weights/robodepth_phantom.pt \
#   --eval "$RUN/test144_p192_tool12_both/depth_eval.json" --data "..."
