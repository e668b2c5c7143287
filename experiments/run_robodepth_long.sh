#!/usr/bin/env bash
# RoboDepth (docs/experiments.md, 2026-12-13 19:19): longer training (21 epochs, p96_long),
# chosen on val48, and ensembles with test-time flip. Epochs are chosen on a 240-frame subset of val48
# (5 frames from each of its 48 placements) instead of val12; the shipping decision is made on
# all of val48 (every 4th frame) and test48 is scored afterwards. Needs runs/depth4
# (experiments/run_robodepth_placements.sh) and runs/depth5 (experiments/run_robodepth_levels.sh). Usage:
#   experiments/run_robodepth_long.sh [BUILD_DIR=build] [DEPTH4=runs/depth4] [DEPTH5=runs/depth5] [RUN_DIR=runs/depth6]
set -euo pipefail
BUILD=${1:-build}
D4=${2:-runs/depth4}
D5=${3:-runs/depth5}
RUN=${4:-runs/depth6}
BIN=$BUILD/bin
CFG="configs/robodepth_cpu.yaml --tool-weight 0"  # p96_long's recipe (no tool weight)
VAL="--val $D5/phantom_val48.h5 --val-max-frames 240"
LONG="--epochs 21 --lr-step-epochs 7"  # the CPU profile's schedule: 4 200 steps; lr 3e-4, 1e-4, 3.3e-5 for 7 epochs each
mkdir -p "$RUN"

# Continue a finished 9-epoch run to 21 epochs with the stretched schedule (epochs 10-14 at
# 1e-4, 15-21 at 3.3e-5). Its best-epoch record is reset, since the validation set changed.
continue_run() {  # source run dir, new run dir
  [ -d "$2" ] || {
    cp -r "$1" "$2"
    rm -f "$2/best.pt"
    python3 -c "import json,sys; p=sys.argv[1]; s=json.load(open(p)); s['best_val_epoch']=0; s['best_val_tip_abs_rel']=-1.0; json.dump(s, open(p, 'w'), indent=2)" "$2/train_state.json"
  }
}
train() {  # out dir, extra flags: two at a time, one torch thread each
  /usr/bin/time -v $BIN/train_robodepth --config $CFG $VAL $LONG --out "$1" --resume "${@:2}" >> "$1.log" 2>&1
}
continue_run "$D4/p96_x1" "$RUN/p96_cont"
continue_run "$D4/p192_x1" "$RUN/p192_cont"
train "$RUN/p96_long" --data "$D4/phantom_train96.h5" &   # from scratch, 21 epochs
train "$RUN/p96_cont" --data "$D4/phantom_train96.h5" &   # the shipped run, continued
wait
train "$RUN/p192_cont" --data "$D4/phantom_train192.h5"   # the 192-placement run, continued

# Single models on val48 (the decision) and test48; test-time flip of each, and the flip ensemble
# of the two 96-placement runs (p192_cont left the candidate set: it finished after the decision).
for m in p96_cont p96_long p192_cont; do
  $BIN/robodepth_ensemble --model "$RUN/$m/robodepth.pt" --flip --out "$RUN/${m}_flip.pt"
done
$BIN/robodepth_ensemble --model "$RUN/p96_long/robodepth.pt" "$RUN/p96_cont/robodepth.pt" --flip --out "$RUN/ens2_flip.pt"
for m in p96_cont/robodepth p96_long/robodepth p192_cont/robodepth p96_cont_flip p96_long_flip p192_cont_flip ens2_flip; do
  for s in val48 test48; do
    $BIN/eval_depth --model "$RUN/$m.pt" --data "$D5/phantom_$s.h5" --every 4 --method net --out "$RUN/${s}_${m%/robodepth}"
  done
done

# The model the rule chose (p96_long, by runs/depth6/RULE.txt): Table II on test48 with both methods,
# GT and segmenter masks, and on the two older test sets for the 66-placement pool.
SEG="--tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt"
M="$RUN/p96_long/robodepth.pt"
$BIN/eval_depth --model "$M" --data "$D5/phantom_test48.h5" --every 4 --out "$RUN/test48_p96_long_both"
$BIN/eval_depth --model "$M" --data "$D5/phantom_test48.h5" --every 4 $SEG --out "$RUN/test48_p96_long_segmasks"
$BIN/eval_depth --model "$M" --data runs/depth2/phantom_test.h5 --method net --out "$RUN/testfile_p96_long"
$BIN/eval_depth --model "$M" --data runs/depth2/phantom_test12.h5 --every 3 --method net --out "$RUN/test12_p96_long"
python3 experiments/depth_pool.py "$RUN/testfile_p96_long/per_frame.csv" "$RUN/test12_p96_long/per_frame.csv" "$RUN/test48_p96_long/per_frame.csv"
# The card's Table II: the same run alone on the machine (time per frame without other processes).
$BIN/eval_depth --model "$M" --data "$D5/phantom_test48.h5" --every 4 --out "$RUN/test48_shipped_quiet"
# Shipped with: scripts/publish_model.py "$M" weights/robodepth_phantom.pt \
#   --eval "$RUN/test48_shipped_quiet/depth_eval.json" --data "..."
