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
. "$(dirname "$0")/lib.sh"  # BIN, VAL48, CFG_NO_TOOL, SEG, train, table2_and_pools
# The CPU profile's schedule: 4 200 steps; lr 3e-4, 1e-4, 3.3e-5 for 7 epochs each.
CFG="$CFG_NO_TOOL --epochs 21 --lr-step-epochs 7"
VAL=$VAL48
mkdir -p "$RUN"

# p96_cont and p192_cont continue the finished 9-epoch runs p96_x1 and p192_x1 (lr / 3 every 3
# epochs) to 21 epochs with the stretched schedule (epochs 10-14 at 1e-4, 15-21 at 3.3e-5), their
# best-epoch record reset since the validation set changed. The logged runs were made with the
# trainer of 8036241: a copy of the run folder, its train_state.json edited, then resumed with
# --epochs 21 --lr-step-epochs 7. Since 9063b58 the trainer keeps one checkpoint (OUT/checkpoint/),
# refuses to resume under a changed --lr-step-epochs and draws a resumed run's pairs on from the
# saved sampler state, so it cannot make these runs. Make them with the trainer of c5c46c4 (the last
# commit with the former resume; experiments/README.md); this script then uses them as they are.
continue_run() {  # source run dir, continued run dir
  [ -f "$2/robodepth.pt" ] && return
  echo "run_robodepth_long.sh: $2 (a continuation of $1) is missing; the trainer since 9063b58 cannot" \
    "resume a finished run under a changed --lr-step-epochs. Make it with the trainer of c5c46c4" \
    "(see experiments/README.md), then rerun this script." >&2
  exit 2
}
continue_run "$D4/p96_x1" "$RUN/p96_cont"
continue_run "$D4/p192_x1" "$RUN/p192_cont"
train "$RUN/p96_long" --data "$D4/phantom_train96.h5"   # from scratch, 21 epochs

# Single models on val48 (the decision) and test48; test-time flip of each, and the flip ensemble
# of the two 96-placement runs (p192_cont left the candidate set: it finished after the decision).
for m in p96_cont p96_long p192_cont; do
  $BIN/robodepth_ensemble --model "$RUN/$m/robodepth.pt" --flip --out "$RUN/${m}_flip.pt"
done
$BIN/robodepth_ensemble --model "$RUN/p96_long/robodepth.pt" "$RUN/p96_cont/robodepth.pt" --flip --out "$RUN/ens2_flip.pt"
for m in p96_cont/robodepth p96_long/robodepth p192_cont/robodepth p96_cont_flip p96_long_flip p192_cont_flip ens2_flip; do
  for s in val48 test48; do
    $BIN/eval_depth --depth-model "$RUN/$m.pt" --data "$D5/phantom_$s.h5" --every 4 --method net --out "$RUN/${s}_${m%/robodepth}"
  done
done

# The model the rule chose (p96_long, by runs/depth6/RULE.txt): Table II on test48 with both methods,
# GT and segmenter masks, and on the two older test sets for the 66-placement pool.
M="$RUN/p96_long/robodepth.pt"
table2_and_pools p96_long "$M" "$RUN"
# The card's Table II: the same run alone on the machine (time per frame without other processes).
$BIN/eval_depth --depth-model "$M" --data "$D5/phantom_test48.h5" --every 4 --out "$RUN/test48_shipped_quiet"
# Shipped with: scripts/publish_model.py "$M" weights/robodepth_phantom.pt \
#   --eval "$RUN/test48_shipped_quiet/depth_eval.json" --data "..."
